"""Read-back shared by the two moment estimators (:mod:`.msd`, :mod:`.multitau`): per-trajectory sums
of |theta(t0 + t) - theta(t0)|^q, their ensemble mean S_q(t), and the fits of alpha, D and zeta(q).

Moment orders are half-integers q = n/2 (|x|^q = sqrt(|x|)^n needs only sqrt and products, which every
arch has in f64; SPIR-V has no 64-bit pow), carried to the kernel as ``twice`` = 2q.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from .. import analysis
from ..analysis import DEFAULT_WINDOW  # noqa: F401 (the fits' default window, re-exported)
from .base import Readout

DEFAULT_MOMENTS = (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0)
"""Orders q of the fractional moments recorded by default (q = 2 is the MSD)."""



def half_integer_orders(moments) -> tuple[int, ...]:
    """2q for each q; raises unless every q is a distinct positive multiple of 1/2."""
    twice = []
    for q in moments:
        n = round(2 * float(q))
        if n < 1 or abs(2 * float(q) - n) > 1e-12:
            raise ValueError(f"moments must be positive multiples of 0.5; got {q!r}")
        twice.append(n)
    if len(set(twice)) != len(twice):
        raise ValueError(f"moments must be distinct; got {list(moments)}")
    return tuple(twice)


def check_window(window) -> None:
    if not 0 < window[0] < window[1]:
        raise ValueError("window must be [t_min, t_max] with 0 < t_min < t_max")


def moment_column(q: float) -> str:
    return f"S_{q:g}"


@dataclass
class Moments:
    """Sums of |dtheta|^q per trajectory: ``sums`` (N, n_lags, n_q), with ``counts`` (n_lags,) terms each
    (the same for every trajectory), at ``lags`` (time units)."""

    lags: np.ndarray
    moments: np.ndarray
    sums: np.ndarray
    counts: np.ndarray

    def mean(self, mask=None) -> np.ndarray:
        """Ensemble estimate S_q(lag) over the trajectories in mask: (n_lags, n_q)."""
        sums = self.sums if mask is None else self.sums[mask]
        with np.errstate(invalid="ignore", divide="ignore"):
            return sums.sum(axis=0) / (self.counts[:, None] * sums.shape[0])


class MomentsReadout(Readout):
    """Group rows of the ``msd`` table (one per lag: count, S_q, msd) and the summary fits: alpha and D
    with bootstrap intervals and the window-halves check (analysis.fit_msd), zeta(q) and its bilinear
    fit.  A secondary estimator (``summarise=False`` when another already fitted) adds rows only."""

    table = "msd"

    def __init__(self, moments: Moments, estimator: str, window):
        self.m, self.estimator, self.window = moments, estimator, tuple(window)

    def group_rows(self, members, group):
        m = self.m
        mean = m.mean(members)
        df = pd.DataFrame({"group": int(group), "estimator": self.estimator, "lag": m.lags,
                           "count": m.counts * members.sum()})
        for j, q in enumerate(m.moments):
            df[moment_column(q)] = mean[:, j]
        if 2.0 in m.moments:
            df["msd"] = df[moment_column(2.0)]
        return df

    def group_summary(self, members, fit, summary):
        if "alpha" in summary:  # the other moment estimator already fitted this group
            return {}
        m, out = self.m, {}
        if 2.0 in m.moments:
            j = list(m.moments).index(2.0)
            f = analysis.fit_msd(m.lags, m.sums[members][:, :, j], m.counts, self.window, fit.n_boot, fit.seed)
            out.update(alpha=f.alpha, alpha_lo=f.alpha_lo, alpha_hi=f.alpha_hi, D=f.D, D_lo=f.D_lo, D_hi=f.D_hi,
                       alpha_first_half=f.alpha_first_half, alpha_second_half=f.alpha_second_half,
                       halves_agree=f.halves_agree)
        z = analysis.zeta(m.lags, m.mean(members), self.window)
        for q, zq in zip(m.moments, z):
            out[f"zeta_{q:g}"] = zq
        if len(m.moments) >= 3 and np.all(np.isfinite(z)):
            b = analysis.bilinear_zeta(m.moments, z)
            out.update(zeta_slope_low=b.slope_low, zeta_slope_high=b.slope_high, zeta_q_c=b.q_c)
        return out
