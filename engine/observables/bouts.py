"""Bouts of persistent rotation and the tail exponent nu (SI "Calculating the PDF").

theta1 is smoothed by block means of ``window`` (time; default two periods of the degenerate linear
modes, 2 x 2 pi / sqrt(3/2)); a bout ends where the smoothed angular velocity changes sign.  Completed
bout lengths go to a histogram with 4 log bins per octave up to ``max_length``; the first bout (whose
start is not a reversal) and the running last one are censored and counted apart.  The tail
psi(T) ~ T^-(nu+1) above ``t_min`` (default 5 windows) is fitted by binned maximum likelihood
(engine.analysis.fit_nu).  Kernel part: engine.kernels.observers.Bouts.
"""
from __future__ import annotations

import math
from typing import ClassVar

import numpy as np
import pandas as pd
from pydantic import Field

from .. import analysis
from .base import Observable, Readout

MEAN_PERIOD = 2 * math.pi / math.sqrt(1.5)
"""Period of the degenerate linear modes, 2 pi / sqrt(3/2) ~ 5.13 (the paper's "oscillation period")."""


def bout_bin(n: int) -> int:
    """Histogram bin of a bout of n >= 1 blocks: 4 bins per octave, b = 4 e + m with e = floor(log2 n)
    and m the two bits after the leading one (integer arithmetic only, identical on every arch; the
    kernel computes the same in engine.kernels.observers.Bouts)."""
    e = n.bit_length() - 1
    return 4 * e + (((n << 2) >> e) & 3)


def bout_bin_edges(n_bins: int) -> np.ndarray:
    """Lower edges (in blocks) of bins 0..n_bins-1 and the upper edge of the last: 2^e (1 + m/4)."""
    b = np.arange(n_bins + 1)
    return (2.0 ** (b // 4)) * (1 + (b % 4) / 4)


class BoutsConfig(Observable):
    """Smoothing ``window`` (time), histogram reach ``max_length`` (time), nu cutoff ``t_min`` (time;
    None = 5 windows)."""

    name: ClassVar[str] = "bouts"
    window: float = Field(default=2 * MEAN_PERIOD, gt=0)
    max_length: float = Field(default=1e7, gt=0)
    t_min: float | None = Field(default=None, gt=0, description="nu fit cutoff (time); default 5 windows")

    def window_samples(self, sample_dt: float) -> int:
        return max(1, round(self.window / sample_dt))  # a smoothing width: rounded to samples

    def build(self, sample_dt, params):
        from ..kernels.observers import Bouts

        window = self.window_samples(sample_dt)
        max_blocks = max(2, int(self.max_length / (window * sample_dt)))
        return Bouts(window, max(8, bout_bin(max_blocks) + 1))

    def readout(self, kernel, acc, result, sample_dt):
        o, block = kernel.offset, kernel.window * sample_dt
        t_min = self.t_min if self.t_min is not None else 5 * kernel.window * sample_dt
        return BoutsReadout(edges=bout_bin_edges(kernel.n_bins) * block, hist=acc[:, o + 5: o + kernel.n_columns],
                            first=acc[:, o + 4] * block, running=acc[:, o + 3] * block, t_min=t_min)


class BoutsReadout(Readout):
    """Completed bouts per trajectory: ``hist`` (N, n_bins) over ``edges`` (n_bins + 1, time), and the
    censored first and running last bout lengths (time; 0 if none).  Group rows: the pooled histogram
    (``bouts`` table); summary: nu with its 95% interval, the cutoff and the counts."""

    table = "bouts"

    def __init__(self, edges, hist, first, running, t_min):
        self.edges, self.hist, self.first, self.running, self.t_min = edges, hist, first, running, t_min

    def group_summary(self, groups, fit, summary):
        if not groups.has_members.any():
            return {}
        n = len(groups)
        nu, err, n_tail, n_bouts = (np.full(n, np.nan) for _ in range(4))

        def fit_slice(sel):  # writes only its own groups' entries
            hist = groups.sum(self.hist, sel)
            f = analysis.fit_nu_rows(self.edges, hist, self.t_min)
            nu[sel], err[sel], n_tail[sel], n_bouts[sel] = f.nu, f.nu_err, f.n_tail, hist.sum(axis=1)
            return f.t_min

        t0 = groups.each_slice(fit_slice)[-1]
        censored = groups.sum((self.first > 0).astype(np.int64) + (self.running > 0).astype(np.int64))
        return {"nu": groups.masked(nu), "nu_lo": groups.masked(nu - 1.96 * err), "nu_hi": groups.masked(nu + 1.96 * err),
                "nu_t_min": groups.masked(np.full(n, t0)), "n_bouts_tail": groups.masked(n_tail.astype(np.int64)),
                "n_bouts": groups.masked(n_bouts.astype(np.int64)),
                "n_bouts_censored": groups.masked(censored.astype(np.int64))}

    def group_rows(self, groups, sel):
        has = groups.has_members[sel]
        if not has.any():
            return None
        ids, n_bins = groups.ids[sel][has], self.hist.shape[1]
        return pd.DataFrame({"group": np.repeat(ids.astype(np.int64), n_bins), "t_lo": np.tile(self.edges[:-1], ids.size),
                             "t_hi": np.tile(self.edges[1:], ids.size),
                             "count": groups.sum(self.hist, sel)[has].reshape(-1)})
