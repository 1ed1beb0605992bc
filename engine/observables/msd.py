"""The paper's MSD estimator (SI "Calculating the MSD"): non-overlapping segments of length d.

theta1(t) of each trajectory is cut into segments of ``segment`` time units, each treated as a
trajectory from its own origin; at ``n_lags`` log-spaced lags from one sample to ``max_lag`` (default:
the segment less one sample), |theta(t0 + t) - theta(t0)|^q is summed per trajectory for every moment
order q.  The ensemble mean over segments and replicas is S_q(t); q = 2 is the MSD sigma^2(t), fitted to
2 K t^alpha on ``window`` (default [d/20, d/2], engine.analysis.DEFAULT_WINDOW_FRACTION; the paper fits
"when t is big enough" that the oscillations have died out) by engine.analysis.fit_msd.  Kernel part: engine.kernels.observers.SegmentMoments.
"""
from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic import Field, model_validator

from .base import Observable, lags_in_window, whole_samples
from ..analysis import default_window
from .moments import DEFAULT_MOMENTS, Moments, MomentsReadout, check_window, half_integer_orders


def log_lags(max_lag: int, n: int) -> tuple[int, ...]:
    """About n distinct integer lags log-spaced in [1, max_lag]."""
    return tuple(int(x) for x in np.unique(np.round(np.geomspace(1, max_lag, n)).astype(int)))


class MSDConfig(Observable):
    """Segment d = ``segment`` (time; the paper's 5000), ``n_lags`` lags up to ``max_lag`` (time; None:
    d less one sample), moment orders q (must include 2), fit ``window`` [t_min, t_max] (time; None:
    [d/20, d/2], moving with the segment).

    What the run keeps follows what it asks for: ``bilinear`` (the two-piece fit of zeta(q), a scan of
    401 breakpoints per group; only with three or more moments) and ``rows``, the msd table's
    granularity: ``"moments"`` (every S_q and the MSD at every lag), ``"msd"`` (the MSD and its
    standard error only) or ``"none"`` (no rows: the summary's fits only).  A map of alpha per cell asks
    for ``moments = [2.0]``, ``rows = "msd"``: integer orders also spare the kernel its square roots."""

    name: ClassVar[str] = "msd"
    quiet_defaults: ClassVar[tuple[str, ...]] = ("bilinear", "rows")
    segment: float = Field(default=5000.0, gt=0)
    n_lags: int = Field(default=40, ge=2, le=200)
    max_lag: float | None = Field(default=None, gt=0, description="longest lag (time); None: the segment")
    moments: tuple[float, ...] = Field(default=DEFAULT_MOMENTS, min_length=1, max_length=16)
    window: tuple[float, float] | None = Field(default=None, description="fit window (time); None: [d/20, d/2]")
    bilinear: bool = Field(default=True, description="fit zeta(q) by two lines (three or more moments)")
    rows: Literal["moments", "msd", "none"] = Field(default="moments", description="msd table: every S_q, the MSD, or none")

    @model_validator(mode="after")
    def _check(self):
        half_integer_orders(self.moments)
        check_window(self.fit_window)
        if 2.0 not in self.moments:
            raise ValueError("moments must include 2 (the MSD)")
        if self.max_lag is not None and self.max_lag > self.segment:
            raise ValueError(f"max_lag = {self.max_lag:g} exceeds the segment {self.segment:g}")
        return self

    @property
    def fit_window(self) -> tuple[float, float]:
        """The fit window in time: ``window``, or [d/20, d/2] of the segment."""
        return tuple(self.window) if self.window is not None else default_window(self.segment)

    def segment_and_lags(self, sample_dt) -> tuple[int, tuple[int, ...]]:
        """The segment and the lags in sample intervals."""
        seg = whole_samples("msd.segment", self.segment, sample_dt, minimum=4)
        longest = seg - 1 if self.max_lag is None else round(self.max_lag / sample_dt)
        return seg, log_lags(max(1, min(seg - 1, longest)), self.n_lags)

    def check_run(self, duration, sample_dt, observe):
        if self.segment > duration * (1 + 1e-12):
            raise ValueError(f"msd.segment = {self.segment:g} is longer than the run (integrate.duration = {duration:g}): "
                             "no segment would complete; use a segment of at most the duration (the paper: 1 << d << T)")
        lags_in_window("msd.window" if self.window is not None else f"msd.window (default [d/20, d/2] of segment "
                       f"{self.segment:g})", np.array(self.segment_and_lags(sample_dt)[1]) * sample_dt, self.fit_window)

    def resolved(self, sample_dt):
        from ..analysis import systematic_windows

        seg, lags = self.segment_and_lags(sample_dt)
        return super().resolved(sample_dt) | {"segment": seg * sample_dt, "lags": [lag * sample_dt for lag in lags],
                                              "fit_window": list(self.fit_window),
                                              "systematic_windows": [list(w) for w in systematic_windows(self.fit_window)]}

    def build(self, sample_dt, params):
        from ..kernels.observers import SegmentMoments

        seg, lags = self.segment_and_lags(sample_dt)
        return SegmentMoments(seg, lags, half_integer_orders(self.moments))

    def readout(self, kernel, acc, result, sample_dt):
        samples = result.samples
        lags = np.array(kernel.lags)
        sums = acc[:, kernel.offset + 1: kernel.offset + kernel.n_columns].reshape(-1, len(lags), len(kernel.twice))
        counts = np.where(samples >= lags, (samples - lags) // kernel.segment + 1, 0)
        moments = Moments(lags * sample_dt, np.array(kernel.twice) / 2, sums, counts)
        return MomentsReadout(moments, "segments", self.fit_window, bilinear=self.bilinear, rows=self.rows)
