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
from .base import Readout

DEFAULT_MOMENTS = (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0)
"""Orders q of the fractional moments recorded by default (q = 2 is the MSD)."""

ESTIMATORS = ("segments", "multitau")
"""Values of the msd table's ``estimator`` column (a categorical with these categories)."""


MAX_ORDER = 16.0
"""Largest moment order q: the kernel forms |x|^q from sqrt(|x|) by 2q - 1 unrolled products, and S_q
beyond q ~ 10 is dominated by a handful of samples anyway."""


def half_integer_orders(moments) -> tuple[int, ...]:
    """2q for each q; raises unless every q is a distinct multiple of 1/2 in (0, MAX_ORDER]."""
    twice = []
    for q in moments:
        if not 0 < float(q) <= MAX_ORDER:
            raise ValueError(f"moments must lie in (0, {MAX_ORDER:g}]; got {q!r}")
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


def zeta_column(q: float) -> str:
    """The summary column of zeta(q); its 95% bootstrap interval is ``<column>_lo``, ``<column>_hi``."""
    return f"zeta_{q:g}"


def zeta_columns(columns) -> list[tuple[float, str]]:
    """(q, column) of every zeta(q) among ``columns`` (not their intervals nor the bilinear fit), by q."""
    found = []
    for c in columns:
        head, _, order = str(c).partition("_")
        if head == "zeta" and order.replace(".", "", 1).isdigit():
            found.append((float(order), c))
    return sorted(found)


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


SUMMARY_FITS = {"alpha": "alpha", "alpha_lo": "alpha_lo", "alpha_hi": "alpha_hi", "alpha_sys": "alpha_sys",
                "alpha_shorter": "alpha_shorter", "alpha_longer": "alpha_longer",
                "alpha_ci_collapsed": "alpha_ci_collapsed", "K_alpha": "K", "K_alpha_lo": "K_lo", "K_alpha_hi": "K_hi",
                "D": "D", "D_lo": "D_lo", "D_hi": "D_hi", "diffusive": "diffusive", "rms_turn": "rms_turn"}
"""Summary column -> field of analysis.PowerLawFit."""
FLAGS = ("alpha_ci_collapsed", "diffusive")


class MomentsReadout(Readout):
    """Group rows of the ``msd`` table (one per lag: count, S_q, msd, and msd_se, the MSD's standard error
    over the replicas, in a run that has them) and the summary fits (analysis.fit_msd_groups): alpha with
    its bootstrap interval, the window systematic and the collapsed-interval flag, the generalised
    coefficient K_alpha, D where the motion is diffusive, and zeta(q) with its bootstrap interval
    (analysis.zeta_intervals) and its bilinear fit.  A second moment estimator adds rows only (the first one fitted the summary).
    Work goes slice by slice of groups (engine.groups), so memory stays bounded."""

    table = "msd"
    summary_in_parts = True  # per slice of groups: the fits and the bootstrap's draws (its warning is one line)

    def __init__(self, moments: Moments, estimator: str, window, bilinear: bool = True, rows: str = "moments"):
        self.m, self.estimator, self.window = moments, estimator, tuple(window)
        self.bilinear, self.rows = bilinear, rows  # engine.observables.msd.MSDConfig says what they ask for
        self._warnings: list[str] = []

    def warnings(self):
        return list(self._warnings)

    def means(self, groups, sel: slice) -> np.ndarray:
        """Per-group S_q(lag) of the groups in ``sel``, (g, n_lags, n_q): sums over the good
        trajectories / (counts x their number)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return groups.sum(self.m.sums, sel) / (self.m.counts[None, :, None] * groups.n_ok[sel, None, None])

    def group_rows(self, groups, sel):
        has = groups.has_members[sel]
        if self.rows == "none" or not has.any():
            return None
        m, n_lags = self.m, len(self.m.lags)
        ids, n_ok = groups.ids[sel][has], groups.n_ok[sel][has]
        mean = self.means(groups, sel)[has]
        rows = ids.size * n_lags
        columns = {"group": np.repeat(ids.astype(np.int64), n_lags),
                   "estimator": pd.Categorical.from_codes(np.full(rows, ESTIMATORS.index(self.estimator), np.int8),
                                                          ESTIMATORS),
                   "lag": np.tile(m.lags, ids.size), "count": (n_ok[:, None] * m.counts[None, :]).reshape(-1)}
        for j, q in enumerate(m.moments if self.rows == "moments" else ()):
            columns[moment_column(q)] = mean[:, :, j].reshape(-1)
        if 2.0 in m.moments:
            msd = mean[:, :, list(m.moments).index(2.0)].reshape(-1)
            columns["msd"] = msd.copy() if moment_column(2.0) in columns else msd  # no two columns on one buffer
            if groups.replicated:  # a run with replicas: the MSD's standard error over them (NaN below 2 good ones)
                columns["msd_se"] = self.standard_errors(groups, sel, list(m.moments).index(2.0))[has].reshape(-1)
        return pd.DataFrame(columns, copy=False)  # the columns as they are: no copy into 2-D blocks

    def standard_errors(self, groups, sel: slice, j: int) -> np.ndarray:
        """Standard error of S_q(lag) (q = moments[j]) over each group's good trajectories, (g, n_lags):
        the sample standard deviation of the per-trajectory means over sqrt(n); NaN for n < 2.  The
        trajectories are independent, so this is the error of the group's mean; the segments within one
        trajectory are not, and are averaged first."""
        first, last, _ = sel.indices(len(groups))
        out = np.full((last - first, len(self.m.lags)), np.nan)
        with np.errstate(invalid="ignore", divide="ignore"):
            for where, members in groups.blocks(sel):
                n = members.shape[1]
                if n >= 2:
                    per_trajectory = self.m.sums[members, :, j] / self.m.counts  # (g, n, n_lags)
                    out[where - first] = per_trajectory.std(axis=1, ddof=1) / np.sqrt(n)
        return out

    def group_summary(self, groups, fit, summary):
        if "alpha" in summary:  # the other moment estimator already fitted these groups
            return {}
        m, n = self.m, len(groups)
        fits = SUMMARY_FITS if 2.0 in m.moments else ()
        zetas = [zeta_column(q) for q in m.moments]
        bounds = [z + end for z in zetas for end in ("_lo", "_hi")]
        bilinear = ("zeta_slope_low", "zeta_slope_high", "zeta_q_c") if self.bilinear and len(m.moments) >= 3 else ()
        out = {c: np.full(n, np.nan) for c in (*fits, *zetas, *bounds, *bilinear)}
        lo, hi = self.window
        fitted = int(((m.lags >= lo) & (m.lags <= hi) & (m.counts > 0)).sum())
        if fitted < 2:  # only where the run was not checked first (engine.observables.Observable.check_run)
            self._warnings.append(f"{self.estimator}: the fit window [{lo:g}, {hi:g}] holds {fitted} lags with data: "
                                  "alpha, K_alpha, D and zeta are NaN (the msd rows are stored); widen the window "
                                  "or run longer")
            return out
        msd = m.sums[:, :, list(m.moments).index(2.0)] if fits else None
        inside = np.flatnonzero((m.lags >= lo) & (m.lags <= hi) & (m.counts > 0))
        resampled = np.array([j for j, q in enumerate(m.moments) if msd is None or q != 2.0], dtype=np.int64)
        # zeta(2) is alpha's fit of the same mean: for one trajectory per group, with data at every lag of the
        # window, the same numbers in the same order (an n = 1 mean is the sums / counts), so the same bits
        alpha_is_zeta = msd is not None and tuple(m.moments) == (2.0,) and fitted == int(((m.lags >= lo) & (m.lags <= hi)).sum())

        def fit_slice(sel):  # writes only its own groups' entries of out
            zeta_from_alpha = alpha_is_zeta and np.all(groups.n_ok[sel] <= 1)  # set once alpha is fitted, below
            if not zeta_from_alpha:
                z = analysis.zeta(m.lags, self.means(groups, sel), self.window)  # (g, n_q)
                for k, name in enumerate(zetas):
                    out[name][sel] = z[:, k]
                finite = np.flatnonzero(np.isfinite(z).all(axis=1))
                if bilinear and finite.size:
                    b = analysis.bilinear_zeta_rows(m.moments, z[finite])
                    at = sel.start + finite
                    out["zeta_slope_low"][at], out["zeta_slope_high"][at], out["zeta_q_c"][at] = b.slope_low, b.slope_high, b.q_c
            for where, members in groups.blocks(sel):
                if msd is not None:
                    f = analysis.fit_msd_groups(m.lags, msd[members], m.counts, self.window, fit.n_boot, fit.seed)
                    for c, field in fits.items():
                        out[c][where] = getattr(f, field)
                if members.shape[1] < 2 or fit.n_boot <= 0:
                    continue  # nothing to resample: the intervals stay NaN
                if msd is not None:  # zeta(2) is alpha: the same resamples and the same fit give its interval
                    out[zeta_column(2.0) + "_lo"][where] = out["alpha_lo"][where]
                    out[zeta_column(2.0) + "_hi"][where] = out["alpha_hi"][where]
                if resampled.size:  # only the window's lags and the other orders are gathered
                    sums = m.sums[members[:, :, None, None], inside[None, None, :, None], resampled[None, None, None, :]]
                    z_lo, z_hi = analysis.zeta_intervals(m.lags[inside], sums, m.counts[inside], self.window,
                                                         fit.n_boot, fit.seed)
                    for k, j in enumerate(resampled):
                        out[zetas[j] + "_lo"][where], out[zetas[j] + "_hi"][where] = z_lo[:, k], z_hi[:, k]
            if zeta_from_alpha:
                out[zetas[0]][sel] = out["alpha"][sel]

        groups.each_slice(fit_slice)
        if msd is not None and groups.all_have_members:
            for c in FLAGS:
                out[c] = out[c].astype(bool)
        return out
