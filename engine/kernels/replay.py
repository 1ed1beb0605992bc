"""Replay a given theta series through the observers: the same ti.funcs the ensemble kernel inlines.

Used to validate the estimators on synthetic processes with known exponents (ballistic, Gaussian
random walk, Levy walk), so that the tests exercise the in-kernel code itself, not a copy of it.
"""
import taichi as ti

from .. import backend

_cache: dict = {}


def build_replay(lanes: int, observers: tuple):
    key = (lanes, tuple(o.key for o in observers), backend.program_key())
    if key in _cache:
        return _cache[key]

    @ti.kernel
    def replay(series: ti.types.ndarray(dtype=ti.f64, ndim=3), acc: ti.types.ndarray(dtype=ti.f64, ndim=3)):
        """series (n_iter, K + 1, lanes) holds theta at samples k = 0..K; k = 0 is the origin."""
        for it in range(series.shape[0]):
            for k in range(1, series.shape[1]):
                th = ti.Vector([series[it, k, l] for l in ti.static(range(lanes))])
                q = ti.Matrix.zero(ti.f64, 6, lanes)  # no positions: replayable observers use theta only
                for obs in ti.static(observers):
                    obs.sample(acc, it, k, th, q)

    _cache[key] = replay
    return replay
