"""The paper's MSD estimator (SI "Calculating the MSD"): non-overlapping segments of length d.

theta1(t) of each trajectory is cut into segments of ``segment`` time units, each treated as a
trajectory from its own origin; at ``n_lags`` log-spaced lags from one sample to ``max_lag_fraction``
of the segment, |theta(t0 + t) - theta(t0)|^q is summed per trajectory for every moment order q.
The ensemble mean over segments and replicas is S_q(t); q = 2 is the MSD sigma^2(t), fitted to
2 D t^alpha on ``window`` (engine.analysis.fit_msd).  Kernel part: engine.kernels.observers.SegmentMoments.
"""
from __future__ import annotations

from typing import ClassVar

import numpy as np
from pydantic import Field, model_validator

from .base import Observable, whole_samples
from ..analysis import DEFAULT_WINDOW
from .moments import DEFAULT_MOMENTS, Moments, MomentsReadout, check_window, half_integer_orders


def log_lags(max_lag: int, n: int) -> tuple[int, ...]:
    """About n distinct integer lags log-spaced in [1, max_lag]."""
    return tuple(int(x) for x in np.unique(np.round(np.geomspace(1, max_lag, n)).astype(int)))


class MSDConfig(Observable):
    """Segment d = ``segment`` (time; the paper's 5000), ``n_lags`` lags up to ``max_lag_fraction`` d,
    moment orders q (must include 2), fit ``window`` [t_min, t_max] (time)."""

    name: ClassVar[str] = "msd"
    segment: float = Field(default=5000.0, gt=0)
    n_lags: int = Field(default=40, ge=2, le=200)
    max_lag_fraction: float = Field(default=0.5, gt=0, le=1)
    moments: tuple[float, ...] = Field(default=DEFAULT_MOMENTS, min_length=1, max_length=16)
    window: tuple[float, float] = Field(default=DEFAULT_WINDOW, description="fit window (time)")

    @model_validator(mode="after")
    def _check(self):
        half_integer_orders(self.moments)
        check_window(self.window)
        if 2.0 not in self.moments:
            raise ValueError("moments must include 2 (the MSD)")
        return self

    def build(self, sample_dt, params):
        from ..kernels.observers import SegmentMoments

        seg = whole_samples("msd.segment", self.segment, sample_dt, minimum=4)
        max_lag = max(1, min(seg - 1, int(seg * self.max_lag_fraction)))
        return SegmentMoments(seg, log_lags(max_lag, self.n_lags), half_integer_orders(self.moments))

    def readout(self, kernel, acc, result, sample_dt):
        samples = result.samples
        lags = np.array(kernel.lags)
        sums = acc[:, kernel.offset + 1: kernel.offset + kernel.n_columns].reshape(-1, len(lags), len(kernel.twice))
        counts = np.where(samples >= lags, (samples - lags) // kernel.segment + 1, 0)
        moments = Moments(lags * sample_dt, np.array(kernel.twice) / 2, sums, counts)
        return MomentsReadout(moments, "segments", self.window)
