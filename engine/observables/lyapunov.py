"""The largest Lyapunov exponent by Benettin's two-trajectory method (Benettin et al. 1980).

A shadow trajectory starts at phase-space distance ``d0`` from the reference, on its energy shell and
at its L (engine.initial.shadow), and is stepped beside it in the kernel; every ``renorm`` (time) the
distance d is measured, log(d / d0) summed and the deviation scaled back to d0.  lambda = sum / t.
Kernel part: engine.kernels.observers.Lyapunov.  Columns: ``lyapunov`` per trajectory, its mean per group.

With ``running = true`` the kernel also keeps the sum at the renormalisation counts :data:`RUNNING_COUNTS`
(four per decade), and the table ``lyapunov_time`` holds, per group and time t, the distribution over
the group's trajectories of the finite-time exponent lambda(t) = sum(t) / t: its mean, median and 16-84%
quantiles.  It shows the Benettin estimate converging (a chaotic orbit's lambda(t) settles on a plateau
and its spread narrows; a regular orbit's falls as ln(t) / t, the deviation growing linearly) and the
finite-time exponents' spread at every t.  The last row of a group is at the run's end, where its mean
is the summary's ``lyapunov``.
"""
from __future__ import annotations

from typing import ClassVar

import numpy as np
import pandas as pd
from pydantic import Field

from .base import Observable, Readout, nan_reduce, whole_samples


RUNNING_COUNTS = tuple(int(round(10 ** (j / 4))) for j in range(37))
"""Renormalisation counts at which a running estimate is kept: 1, 2, 3, 6, 10, 18, ... 1e9, four per
decade (each a distinct whole number)."""


class LyapunovConfig(Observable):
    name: ClassVar[str] = "lyapunov"
    quiet_defaults: ClassVar[tuple[str, ...]] = ("running",)
    d0: float = Field(default=1e-8, gt=0, lt=1e-2)
    renorm: float = Field(default=1.0, gt=0)
    running: bool = False
    """Keep the running estimate lambda(t) at four times per decade (table ``lyapunov_time``); costs 38 more
    f64 accumulator columns per trajectory."""

    def build(self, sample_dt, params):
        from ..kernels.observers import Lyapunov

        return Lyapunov(self.d0, whole_samples("lyapunov.renorm", self.renorm, sample_dt),
                        RUNNING_COUNTS if self.running else ())

    def check_run(self, duration, sample_dt, observe):
        whole_samples("lyapunov.renorm", self.renorm, sample_dt)
        if self.renorm > duration:
            raise ValueError(f"lyapunov.renorm = {self.renorm:g} is longer than the run (integrate.duration = "
                             f"{duration:g}): no renormalisation, no exponent")

    def readout(self, kernel, acc, result, sample_dt):
        time = result.time
        lam = acc[:, kernel.offset + kernel.LOG_SUM] / time if time > 0 else np.full(acc.shape[0], np.nan)
        if not kernel.snapshots:
            return LyapunovReadout(lam)
        times = np.asarray(kernel.snapshots, float) * kernel.renorm * sample_dt
        first = kernel.offset + kernel.SNAPSHOT
        reached = times < time * (1 - 1e-12)  # the run's end is the last row, with lam itself
        running = acc[:, first: first + len(times)][:, reached] / times[reached]
        return RunningLyapunovReadout(lam, np.append(times[reached], time), np.column_stack([running, lam]))


class LyapunovReadout(Readout):
    summary_in_parts = True  # a mean per group

    def __init__(self, lam: np.ndarray):
        self.lam = lam

    def trajectory_columns(self):
        return {"lyapunov": self.lam}

    def group_summary(self, groups, fit, summary):
        return {"lyapunov": groups.mean(self.lam)}


class RunningLyapunovReadout(LyapunovReadout):
    """lambda per trajectory and, for the table ``lyapunov_time``, lambda(t) at the kept times (N, T)."""

    table = "lyapunov_time"

    def __init__(self, lam: np.ndarray, times: np.ndarray, running: np.ndarray):
        super().__init__(lam)
        self.times, self.running = times, running

    def group_rows(self, groups, sel):
        """Per group with good trajectories and per time: ``n`` (trajectories with a value), the mean,
        median and 16% / 84% quantiles of lambda(t) over them."""
        parts = []
        for where, members in groups.blocks(sel):
            values = self.running[members]  # (g, n, T)
            # a group whose trajectories all lack a value: NaN is the answer
            q = nan_reduce(lambda x: np.nanquantile(x, [0.16, 0.5, 0.84], axis=1), values, 1)  # (3, g, T)
            mean = nan_reduce(lambda x: np.nanmean(x, axis=1), values, 1)
            g, n_t = where.size, self.times.size
            parts.append(pd.DataFrame({
                "group": np.repeat(groups.ids[where].astype(np.int64), n_t), "time": np.tile(self.times, g),
                "n": np.isfinite(values).sum(axis=1).reshape(-1).astype(np.int64), "lyapunov_mean": mean.reshape(-1),
                "lyapunov_median": q[1].reshape(-1), "lyapunov_lo": q[0].reshape(-1), "lyapunov_hi": q[2].reshape(-1)}))
        if not parts:
            return None
        df = pd.concat(parts, ignore_index=True)
        return df.iloc[np.lexsort((df.time.to_numpy(), df.group.to_numpy()))].reset_index(drop=True)

