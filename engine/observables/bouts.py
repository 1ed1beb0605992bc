"""Bouts of persistent rotation and the tail exponent nu (SI "Calculating the PDF").

theta1 is smoothed by block means of ``window`` (time; default two periods of the degenerate linear
modes, 2 x 2 pi / sqrt(3/2)); a bout ends where the smoothed angular velocity changes sign.  Completed
bout lengths go to a histogram with 4 log bins per octave up to ``max_length``; the first bout (whose
start is not a reversal) and the running last one are censored and counted apart.  The tail
psi(T) ~ T^-(nu+1) is fitted by binned maximum likelihood above a cutoff t_min chosen per group where
the fitted and observed tails are closest (least Kolmogorov-Smirnov distance, Clauset, Shalizi & Newman
2009), or above a fixed ``t_min``; the summary carries the goodness-of-fit p-value and the likelihood
ratio against a log-normal tail, the bouts table the whole scan nu(t_min) (engine.tails).  Kernel part:
engine.kernels.observers.Bouts.
"""
from __future__ import annotations

import functools
import math
from typing import ClassVar

import numpy as np
import pandas as pd
from pydantic import Field

from .. import tails
from .base import MAX_SAMPLES, Observable, Readout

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


def turning_points(theta: np.ndarray, window: int) -> np.ndarray:
    """Indices into ``theta`` (samples 0..n, sample 0 the initial angle) of the bouts' turning points,
    by the kernel's definition (engine.kernels.observers.Bouts): block means m_j of ``window`` samples
    from sample 1 on, velocities m_{j+1} - m_j, a zero velocity keeping the previous sign; a bout ends
    at block j where the sign before and after m_j differ, and its turning point is the centre sample of
    block j (the extremum of the smoothed angle).  Differences of successive indices, divided by
    ``window``, are the completed bout lengths in blocks that the kernel histograms (paper Fig. 3a)."""
    blocks = (len(theta) - 1) // window
    if blocks < 3:
        return np.zeros(0, dtype=int)
    means = np.asarray(theta[1: 1 + blocks * window], float).reshape(blocks, window).mean(axis=1)
    sign = np.sign(np.diff(means))
    known = np.flatnonzero(sign)
    if known.size == 0:
        return np.zeros(0, dtype=int)
    filled = sign[known[np.maximum(np.searchsorted(known, np.arange(sign.size), side="right") - 1, 0)]]
    filled[: known[0]] = 0.0  # no sign before the first non-zero velocity
    j = np.flatnonzero((filled[1:] != filled[:-1]) & (filled[:-1] != 0)) + 1  # sign changes across mean j
    return 1 + j * window + window // 2


class BoutsConfig(Observable):
    """Smoothing ``window`` (time), histogram reach ``max_length`` (time), nu cutoff ``t_min`` (time;
    None: chosen per group by least KS distance among cutoffs of at least ``scan_from`` windows),
    ``gof_samples`` synthetic histograms for the goodness-of-fit p-value (0: none)."""

    name: ClassVar[str] = "bouts"
    window: float = Field(default=2 * MEAN_PERIOD, gt=0)
    max_length: float = Field(default=1e7, gt=0)
    t_min: float | None = Field(default=None, gt=0, description="nu fit cutoff (time); None: KS-chosen per group")
    scan_from: float = Field(default=2.0, ge=1, description="shortest candidate cutoff (smoothing windows)")
    gof_samples: int = Field(default=100, ge=0, le=10_000)

    def resolved(self, sample_dt):
        block = self.window_samples(sample_dt) * sample_dt
        cutoff = (f"fixed at t_min = {self.t_min:g}" if self.t_min is not None else
                  f"chosen per group by least KS distance among bin edges from {self.scan_from * block:g} "
                  f"({self.scan_from:g} smoothing windows) on")
        return super().resolved(sample_dt) | {"smoothing_window": block, "cutoff_rule": cutoff,
                                              "min_tail": tails.MIN_TAIL}

    def check_run(self, duration, sample_dt, observe):
        self.window_samples(sample_dt)
        if 3 * self.window > duration:
            raise ValueError(f"bouts.window = {self.window:g} leaves fewer than three smoothing blocks in the run "
                             f"(integrate.duration = {duration:g}): no bout can end; use a run of at least 3 windows")

    def window_samples(self, sample_dt: float) -> int:
        n = max(1, round(self.window / sample_dt))  # a smoothing width: rounded to samples
        if n > MAX_SAMPLES:
            raise ValueError(f"bouts.window = {self.window:g} is {n:.3g} sample intervals; at most {MAX_SAMPLES} fit the "
                             "device's 32-bit counters")
        return n

    def build(self, sample_dt, params):
        from ..kernels.observers import Bouts

        window = self.window_samples(sample_dt)
        max_blocks = max(2, int(self.max_length / (window * sample_dt)))
        return Bouts(window, max(8, bout_bin(max_blocks) + 1))

    def readout(self, kernel, acc, result, sample_dt):
        o, block = kernel.offset, kernel.window * sample_dt
        return BoutsReadout(edges=bout_bin_edges(kernel.n_bins) * block, hist=acc[:, o + 5: o + kernel.n_columns],
                            first=acc[:, o + 4] * block, running=acc[:, o + 3] * block, t_min=self.t_min,
                            scan_from=self.scan_from * block, gof_samples=self.gof_samples)


class BoutsReadout(Readout):
    """Completed bouts per trajectory: ``hist`` (N, n_bins) over ``edges`` (n_bins + 1, time), and the
    censored first and running last bout lengths (time; 0 if none).  Summary: nu with its 95% interval at
    the chosen (or fixed) cutoff, the KS distance, the goodness-of-fit p-value, the log-normal likelihood
    ratio and the counts.  Group rows (``bouts`` table): the pooled histogram, and per bin the fit with
    the cutoff at the bin's lower edge (the scan nu(t_min); NaN where fewer than tails.MIN_TAIL bouts lie
    above)."""

    table = "bouts"
    summary_in_parts = True  # per slice of groups: the fits and the goodness-of-fit draws

    def __init__(self, edges, hist, first, running, t_min, scan_from, gof_samples):
        self.edges, self.hist, self.first, self.running = edges, hist, first, running
        self.t_min, self.gof_samples = t_min, gof_samples
        self.first_bin = int(np.searchsorted(edges[:-1], scan_from * (1 - 1e-12)))

    @functools.cached_property
    def censored(self) -> np.ndarray:
        """Censored bouts per trajectory (the first and the running last, 0 to 2), once for every part of a
        summary computed in parts."""
        return (self.first > 0).astype(np.int64) + (self.running > 0).astype(np.int64)

    def scan(self, hist) -> tails.NuScan:
        return tails.scan_nu_rows(self.edges, hist, first_bin=self.first_bin)

    def group_summary(self, groups, fit, summary):
        n = len(groups)
        names = ("nu", "nu_err", "nu_t_min", "nu_ks", "nu_gof_p", "nu_lr_lognormal", "nu_lr_p", "n_tail", "n_bouts")
        out = {k: np.full(n, np.nan) for k in names}

        def fit_slice(sel):  # writes only its own groups' entries
            hist = groups.sum(self.hist, sel)
            if self.t_min is None:
                scan = self.scan(hist)
                f = scan.chosen()
                out["nu_gof_p"][sel] = tails.gof_rows(self.edges, hist, scan, self.gof_samples, fit.seed)
            else:
                f = tails.fit_nu_rows(self.edges, hist, self.t_min)
            R, p = tails.lognormal_lr_rows(self.edges, hist, f)
            for k, x in (("nu", f.nu), ("nu_err", f.nu_err), ("nu_t_min", f.t_min), ("nu_ks", f.ks),
                         ("nu_lr_lognormal", R), ("nu_lr_p", p), ("n_tail", f.n_tail), ("n_bouts", hist.sum(axis=1))):
                out[k][sel] = x

        if groups.has_members.any():  # else every trajectory was excluded: the same columns, all NaN
            groups.each_slice(fit_slice)
        censored = groups.sum(self.censored)
        nu, err = out.pop("nu"), out.pop("nu_err")
        cols = {"nu": nu, "nu_lo": nu - 1.96 * err, "nu_hi": nu + 1.96 * err}
        cols.update((k, out[k]) for k in ("nu_t_min", "nu_ks", "nu_gof_p", "nu_lr_lognormal", "nu_lr_p"))
        cols = {k: groups.masked(v) for k, v in cols.items()}
        with np.errstate(invalid="ignore"):  # NaN counts of groups without members are masked right away
            cols.update({"n_bouts_tail": groups.masked(out["n_tail"].astype(np.int64)),
                         "n_bouts": groups.masked(out["n_bouts"].astype(np.int64)),
                         "n_bouts_censored": groups.masked(censored.astype(np.int64))})
        return cols

    def group_rows(self, groups, sel):
        has = groups.has_members[sel]
        if not has.any():
            return None
        ids, n_bins = groups.ids[sel][has], self.hist.shape[1]
        hist = groups.sum(self.hist, sel)[has]
        scan = self.scan(hist)  # refitted, not kept from group_summary: 4 x (groups x bins) floats at 1e6 groups

        return pd.DataFrame({"group": np.repeat(ids.astype(np.int64), n_bins), "t_lo": np.tile(self.edges[:-1], ids.size),
                             "t_hi": np.tile(self.edges[1:], ids.size), "count": hist.reshape(-1),
                             "nu_above": scan.nu.reshape(-1), "nu_above_err": scan.nu_err.reshape(-1),
                             "ks_above": scan.ks.reshape(-1), "n_above": scan.n_tail.reshape(-1)})
