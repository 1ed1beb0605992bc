"""Feed given theta series through the in-kernel observers, without integrating (estimator validation).

The same ti.funcs the ensemble kernel inlines (engine.kernels.replay), so tests of the estimators on
synthetic processes with known exponents (ballistic, Gaussian random walk, Levy walk) exercise the
kernel code itself, not a copy of it.
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from .observables import ObserveConfig, assign_offsets
from .results import LaneLayout

REPLAYABLE = ("msd", "multitau", "bouts", "ergodicity")


def replay(cfg: ObserveConfig, theta: np.ndarray, sample_dt: float, lanes: int = 8):
    """Feed theta series (N, K + 1) -- theta at samples k = 0..K -- through the kernel parts of cfg.
    Returns (Observers, acc (N, columns), EnsembleResult-like object with ``samples`` and ``time``) for
    the observables' ``readout``."""
    import taichi as ti

    from . import backend
    from .kernels.replay import build_replay

    unsupported = [c.name for c in cfg if c.name not in REPLAYABLE]
    if unsupported:
        raise ValueError(f"replay supports the {', '.join(REPLAYABLE)} observables only; got {', '.join(unsupported)}")
    backend.ensure("cpu", "f64")
    theta = np.asarray(theta, dtype=float)
    n, k1 = theta.shape
    observers = cfg.build(sample_dt, None)
    kernels = assign_offsets(observers.all(), lanes)
    layout = LaneLayout(n, lanes)
    padded = layout.pad(theta)
    start = SimpleNamespace(theta0=padded[:, 0])
    acc0 = np.zeros((padded.shape[0], max(1, observers.n_columns)))
    for k in kernels:
        for c, values in k.initial_columns(start).items():
            acc0[:, k.offset + c] = values
    series = ti.ndarray(ti.f64, shape=(layout.n_iter, k1, lanes))
    series.from_numpy(layout.to_lanes(padded))
    acc = ti.ndarray(ti.f64, shape=(layout.n_iter, acc0.shape[1], lanes))
    acc.from_numpy(layout.to_lanes(acc0))
    build_replay(lanes, kernels)(series, acc)
    samples = k1 - 1
    return observers, layout.from_lanes(acc.to_numpy()), SimpleNamespace(samples=samples, time=samples * sample_dt)
