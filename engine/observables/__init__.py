"""What the kernel records while it integrates: one module per observable, and the set a run asks for.

=============  ==========================================================  ==================
observable     records                                                     stored in
=============  ==========================================================  ==================
``msd``        segment moments S_q(t), the paper's estimator; alpha, D,    summary, msd
               zeta(q)
``multitau``   overlapping-origin moments on a multiple-tau lag grid       msd (summary)
``bouts``      bout-length histogram; nu                                   summary, bouts
``series``     strobed theta1 and positions of chosen trajectories         series
``lyapunov``   largest Lyapunov exponent (Benettin)                        trajectories, summary
``poincare``   section crossings in Birkhoff coordinates                   poincare
``rotation``   theta_g = theta1 - L int dt / I (L != 0): its MSD fit; the  trajectories, summary
               rotation and drift rates
``ergodicity`` each trajectory's TAMSD and displacement from the start:    ergodicity, summary,
               EAMSD, TAMSD/EAMSD, EB, kurtosis, alpha_ta                  trajectories
``swim``       on the sphere: the swimmer's geodesic displacement moments;  swim, summary
               swim_alpha, swim_D, the swimming speed
=============  ==========================================================  ==================

>>> from engine import observables as ob
>>> cfg = ob.ObserveConfig(msd=ob.MSDConfig(segment=500.0, window=(5.0, 200.0)), bouts=ob.BoutsConfig())
>>> [c.name for c in cfg]
['msd', 'bouts']
>>> cfg.replace(msd=None).msd is None
True

Importing this package does not load Taichi: each observable's kernel part is imported when it is built.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..results import DIAG_COLUMNS, STATE_COLUMNS
from .base import REGISTRY, Observable, Readout, assign_offsets, whole_samples
from .msd import MSDConfig
from .multitau import MultiTauConfig
from .bouts import BoutsConfig
from .series import SeriesConfig
from .lyapunov import LyapunovConfig
from .poincare import PoincareConfig
from .rotation import RotationConfig
from .ergodicity import ErgodicityConfig
from .swim import SwimConfig
from .moments import DEFAULT_MOMENTS, Moments, moment_column

__all__ = ["REGISTRY", "Observable", "Readout", "ObserveConfig", "Observers", "MSDConfig", "MultiTauConfig",
           "BoutsConfig", "SeriesConfig", "LyapunovConfig", "PoincareConfig", "RotationConfig", "ErgodicityConfig", "SwimConfig", "DEFAULT_MOMENTS",
           "Moments", "moment_column", "assign_offsets", "whole_samples"]


class ObserveConfig:
    """The observables of one run, by name (see :data:`REGISTRY`): ``ObserveConfig(msd=MSDConfig(),
    bouts=BoutsConfig())``.  The MSD is on unless ``msd=None``; every other observable is off unless
    given.  Iterating yields the configs that are on, in column order."""

    def __init__(self, **configs):
        configs.setdefault("msd", MSDConfig())
        unknown = sorted(set(configs) - set(REGISTRY))
        if unknown:
            raise ValueError(f"unknown observable(s) {', '.join(unknown)}; known: {', '.join(REGISTRY)}")
        for name, cfg in configs.items():
            if cfg is not None and not isinstance(cfg, REGISTRY[name]):
                raise TypeError(f"{name} must be a {REGISTRY[name].__name__} or None; got {type(cfg).__name__}")
        self._on = {name: configs[name] for name in REGISTRY if configs.get(name) is not None}

    def __getattr__(self, name):
        if not name.startswith("_") and name in REGISTRY:
            return self._on.get(name)
        raise AttributeError(f"{type(self).__name__!s} has no attribute {name!r}")

    def __iter__(self):
        return iter(self._on.values())

    def __eq__(self, other):
        return isinstance(other, ObserveConfig) and self._on == other._on

    def __repr__(self):
        return f"ObserveConfig({', '.join(f'{n}={c!r}' for n, c in self._on.items()) or 'msd=None'})"

    def replace(self, **changes) -> "ObserveConfig":
        """A copy with some observables set (a config) or switched off (None)."""
        return ObserveConfig(**({name: self._on.get(name) for name in REGISTRY} | changes))

    def standard(self) -> "ObserveConfig":
        """The same observables without those that drain (their columns are buffers, not statistics): the
        accumulator layout every chunk of a run shares."""
        return self.replace(**{c.name: None for c in self if c.drains})

    def check_run(self, duration: float, sample_dt: float) -> None:
        """Every observable's :meth:`Observable.check_run`: ValueError before anything is integrated."""
        for cfg in self:
            cfg.check_run(duration, sample_dt, self)

    def resolved(self, sample_dt: float) -> dict:
        """Every observable's settings as a run uses them (:meth:`Observable.resolved`), by name."""
        return {cfg.name: cfg.resolved(sample_dt) for cfg in self}

    def build(self, sample_dt: float, params, sphere: bool = False) -> "Observers":
        """The kernel parts for sample interval ``sample_dt`` (= dt * sample_stride), columns assigned; on
        the ``sphere`` the series keeps the nine position components (its one layout difference)."""
        kernels = {c.name: c.build(sample_dt, params) for c in self}
        if sphere and "series" in kernels:
            kernels["series"] = kernels["series"].on_sphere()
        assign_offsets(kernels.values(), 1)
        return Observers(self, kernels, sample_dt)


@dataclass
class Observers:
    """The kernel parts built from one :class:`ObserveConfig`, in column order, for ``sample_dt``."""

    config: ObserveConfig
    kernels: dict
    sample_dt: float

    def __getitem__(self, name: str):
        """The kernel part of an observable, or None if it is off."""
        return self.kernels.get(name)

    def all(self) -> tuple:
        return tuple(self.kernels.values())

    @property
    def n_columns(self) -> int:
        return sum(k.n_columns for k in self.kernels.values())

    def bytes_per_trajectory(self) -> int:
        """Device memory per trajectory: state, theta, diagnostics, status and accumulators."""
        return 8 * (STATE_COLUMNS + 1 + len(DIAG_COLUMNS) + self.n_columns) + 4

    def readout(self, name: str, acc: np.ndarray, result) -> Readout:
        """One observable's read-back of ``acc`` (N, columns) at the end of ``result``."""
        return getattr(self.config, name).readout(self.kernels[name], acc, result, self.sample_dt)

    def readouts(self, acc: np.ndarray, result) -> list[Readout]:
        """Every observable's read-back, in column order."""
        return [self.readout(name, acc, result) for name in self.kernels]

    def standard_columns(self) -> np.ndarray:
        """Indices of the accumulator columns of the observables that do not drain to the host (all
        but the series buffer): the layout of the same config without them."""
        return np.concatenate([np.arange(k.offset, k.offset + k.n_columns) for k in self.kernels.values()
                               if not k.needs_drain] + [np.zeros(0, int)]).astype(int)
