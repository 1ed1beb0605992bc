"""threebody engine: massively parallel ensembles of zero-angular-momentum harmonic triangles.

Katz-Saporta & Efrati, "Rotational random walk of the harmonic three body system", PRL 122, 024102.

The names below are imported on first use (PEP 562), so reading the store (``engine.store``, the
dashboard, ``threebody list`` and ``report``) never starts Taichi.
"""
from importlib import import_module

__version__ = "0.1.0"

_LAZY = {"Ensemble": "ensemble", "EnsembleResult": "results", "Parameters": "model", "measure": "api",
         "measure_sphere": "api", "simulate": "api", "FitConfig": "analysis", "Tables": "tables",
         "ObserveConfig": "observables", "SphereEnsemble": "sphere_ensemble"}
_MODULES = ("analysis", "atlas", "initial", "microcanonical", "model", "observables", "regimes", "results", "sphere",
            "tails")
__all__ = sorted(_LAZY) + list(_MODULES) + ["__version__"]


def __getattr__(name):
    if name in _MODULES:
        value = import_module(f".{name}", __name__)
    elif name in _LAZY:
        value = getattr(import_module(f".{_LAZY[name]}", __name__), name)
    else:
        raise AttributeError(f"module 'engine' has no attribute {name!r}")
    globals()[name] = value  # later look-ups skip this function
    return value
