"""Overlapping-origin moments on a multiple-tau lag grid (after Ramirez et al. 2010, J. Chem. Phys. 133,
154103): more origins per lag than the segment estimator, for the same memory.  Level h keeps the last
``p`` values of theta at spacing 2^h; lags are 1..p samples, then p/2 per octave up to p 2^(levels-1).
Kernel part: engine.kernels.observers.MultiTauMoments.  Its rows go to the ``msd`` table with
``estimator = "multitau"``; it is fitted in the summary only when the segment estimator is off, by
default on [250, 2500] (the segment estimator's default window at the paper's d = 5000).
"""
from __future__ import annotations

from typing import ClassVar

import numpy as np
from pydantic import Field, model_validator

from .base import Observable, lags_in_window
from ..analysis import default_window
from .moments import Moments, MomentsReadout, check_window, half_integer_orders


class MultiTauConfig(Observable):
    """Ring length ``p`` (even) per level, ``levels`` octaves, moment orders q, fit ``window`` (time)."""

    name: ClassVar[str] = "multitau"
    p: int = Field(default=16, ge=2, le=64)
    levels: int = Field(default=14, ge=1, le=30)
    moments: tuple[float, ...] = Field(default=(2.0,), min_length=1, max_length=8)
    window: tuple[float, float] = Field(default=default_window(5000.0), description="fit window (time)")

    @model_validator(mode="after")
    def _check(self):
        half_integer_orders(self.moments)
        check_window(self.window)
        if self.p % 2:
            raise ValueError(f"p must be even; got {self.p}")
        return self

    def lag_table(self) -> list[tuple[int, int]]:
        """(lag in samples, level) of every lag column, in column order: 1..p at level 0, then
        p/2 + 1 .. p at spacing 2^h for each level h >= 1."""
        out = [(i, 0) for i in range(1, self.p + 1)]
        for h in range(1, self.levels):
            out += [(i << h, h) for i in range(self.p // 2 + 1, self.p + 1)]
        return out

    def resolved(self, sample_dt):
        from ..analysis import systematic_windows

        return super().resolved(sample_dt) | {"lags": sorted(lag * sample_dt for lag, _ in self.lag_table()),
                                              "fit_window": list(self.window),
                                              "systematic_windows": [list(w) for w in systematic_windows(self.window)]}

    def check_run(self, duration, sample_dt, observe):
        if observe.msd is not None:  # the segment estimator fits the summary; these lags only make rows
            return
        lags = np.array([lag for lag, _ in self.lag_table()]) * sample_dt
        lags_in_window("multitau.window", lags[lags <= duration * (1 + 1e-12)], self.window)

    def build(self, sample_dt, params):
        from ..kernels.observers import MultiTauMoments

        return MultiTauMoments(self.p, self.levels, half_integer_orders(self.moments))

    def readout(self, kernel, acc, result, sample_dt):
        samples = result.samples
        table = self.lag_table()
        lags = np.array([lag for lag, _ in table])
        level = np.array([h for _, h in table])
        nq = len(kernel.twice)
        start = kernel.offset + kernel.levels * kernel.p
        sums = acc[:, start: start + len(lags) * nq].reshape(-1, len(lags), nq)
        counts = np.maximum((samples >> level) - (lags >> level) + 1, 0)
        order = np.argsort(lags, kind="stable")
        moments = Moments(lags[order] * sample_dt, np.array(kernel.twice) / 2, sums[:, order], counts[order])
        return MomentsReadout(moments, "multitau", self.window)
