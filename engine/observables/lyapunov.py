"""The largest Lyapunov exponent by Benettin's two-trajectory method (Benettin et al. 1980).

A shadow trajectory starts at phase-space distance ``d0`` from the reference, on its energy shell and
at L = 0 (engine.initial.shadow), and is stepped beside it in the kernel; every ``renorm`` (time) the
distance d is measured, log(d / d0) summed and the deviation scaled back to d0.  lambda = sum / t.
Kernel part: engine.kernels.observers.Lyapunov.  Columns: ``lyapunov`` per trajectory, its mean per group.
"""
from __future__ import annotations

from typing import ClassVar

import numpy as np
from pydantic import Field

from .base import Observable, Readout, whole_samples


class LyapunovConfig(Observable):
    name: ClassVar[str] = "lyapunov"
    d0: float = Field(default=1e-8, gt=0, lt=1e-2)
    renorm: float = Field(default=1.0, gt=0)

    def build(self, sample_dt, params):
        from ..kernels.observers import Lyapunov

        return Lyapunov(self.d0, whole_samples("lyapunov.renorm", self.renorm, sample_dt))

    def check_run(self, duration, sample_dt, observe):
        whole_samples("lyapunov.renorm", self.renorm, sample_dt)
        if self.renorm > duration:
            raise ValueError(f"lyapunov.renorm = {self.renorm:g} is longer than the run (integrate.duration = "
                             f"{duration:g}): no renormalisation, no exponent")

    def readout(self, kernel, acc, result, sample_dt):
        time = result.time
        lam = acc[:, kernel.offset + kernel.LOG_SUM] / time if time > 0 else np.full(acc.shape[0], np.nan)
        return LyapunovReadout(lam)


class LyapunovReadout(Readout):
    def __init__(self, lam: np.ndarray):
        self.lam = lam

    def trajectory_columns(self):
        return {"lyapunov": self.lam}

    def group_summary(self, groups, fit, summary):
        return {"lyapunov": groups.mean(self.lam)}
