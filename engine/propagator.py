"""The shape of the propagator P(dtheta, t), read from the stored increment histograms (table
``propagator`` of engine.observables.ergodicity; docs/statistics.md, "The propagator's collapse").

A Levy walk's propagator (Zaburdaev, Denisov & Klafter, Rev. Mod. Phys. 87, 483 (2015), sec. IV) has a
Levy-stable centre whose width grows like t^(1/mu), mu = nu = 3 - alpha, and ballistic fronts at
|dtheta| = v t.  From one group's histograms at several lags:

* :func:`lags_in_window` -- the lags a fit window holds (the collapse is read there);
* :func:`width` -- the half-width w_q(t) of the central share q of the increments: P(|dtheta| <= w_q) = q,
  the histogram taken uniform within each bin (so w is exact up to the bin's resolution, 13% relative
  in speed beyond u0 for the default binning, linear inside the bin);
* :func:`width_exponent` -- gamma, the least-squares slope of log w_q against log t: the collapse
  t^(1/mu) P(dtheta / t^(1/mu)) holds for the centre when gamma = 1/mu;
* :func:`side_peak` -- the outermost local maximum of the folded density P(|u|) in speed u = dtheta / t
  beyond the median |dtheta| (outside the centre), and its contrast over the lowest density between it and the centre: a
  ballistic front at speed v puts one at |u| = v at every lag.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

CENTRAL_SHARE = 0.5
"""The share q of increments whose half-width measures the centre (the median |dtheta|): well inside
the centre for a Levy walk, whose fronts hold a share (t0 / t)^(nu - 1) / nu, under 10% past t = 10 t0."""
FRONT_CONTRAST = 1.2
"""A side maximum counts as a front when its density is at least this many times the lowest density
between it and the centre (a 20% bump, well above the bin-to-bin scatter of a pooled histogram)."""
FRONT_COUNT = 100
"""Increments (both signs together) a front's bin needs: fewer are the sparse outer bins' noise."""


def _one_lag(rows: pd.DataFrame) -> tuple[np.ndarray, np.ndarray, float]:
    """(speed edges, counts per bin, all increments at this lag, the outside ones included)."""
    rows = rows.sort_values("u_lo")
    edges = np.append(rows.u_lo.to_numpy(), rows.u_hi.to_numpy()[-1])
    counts = rows["count"].to_numpy(dtype=float)
    return edges, counts, float(counts.sum() + rows.n_outside.iloc[0])


def lags_in_window(rows: pd.DataFrame, window) -> np.ndarray:
    """One group's (or a table's) propagator lags inside the fit ``window`` (time), increasing; all of them
    if ``window`` is None; none without rows."""
    lags = np.sort(rows.lag.unique()) if rows is not None and not rows.empty and "lag" in rows else np.zeros(0)
    return lags[(lags >= window[0]) & (lags <= window[1])] if window else lags


def width(rows: pd.DataFrame, q: float = CENTRAL_SHARE) -> float:
    """w_q (rad) at one lag (``rows``: one group's propagator rows at that lag): the increment magnitude
    below which a share q of all increments lie, outside ones counted; NaN if that share reaches past the
    histogram's range.  The counts are taken uniform within each bin, so the cumulative share F(u) is
    piecewise linear in u, and so is G(w) = F(w) - F(-w) between the knots |edges|."""
    edges, counts, total = _one_lag(rows)
    if total <= 0:
        return np.nan
    below = (total - counts.sum()) / 2  # the outside increments, half below the range (a symmetric walk)
    cumulative = below + np.concatenate(([0.0], np.cumsum(counts)))
    knots = np.unique(np.abs(edges))
    share = (np.interp(knots, edges, cumulative) - np.interp(-knots, edges, cumulative)) / total
    if q > share[-1]:
        return np.nan
    return float(np.interp(q, share, knots) * rows.lag.iloc[0])


def width_exponent(rows: pd.DataFrame, lags=None, q: float = CENTRAL_SHARE) -> tuple[float, pd.Series]:
    """gamma = d log w_q / d log t over ``lags`` (all of one group's lags if None), least squares, with the
    widths by lag; NaN with fewer than two finite widths."""
    widths = pd.Series({lag: width(df, q) for lag, df in rows.groupby("lag")
                        if lags is None or np.isclose(lag, lags).any()}, dtype=float)
    ok = widths[np.isfinite(widths) & (widths > 0)]
    if ok.size < 2:
        return np.nan, widths
    return float(np.polyfit(np.log(ok.index.to_numpy(dtype=float)), np.log(ok.to_numpy()), 1)[0]), widths


def side_peak(rows: pd.DataFrame, contrast: float = FRONT_CONTRAST) -> tuple[float, float]:
    """(|u| of the front, its contrast) at one lag: the outermost bin of the folded density P(|u|) =
    (P(u) + P(-u)) / 2 that is a local maximum of it beyond the median |dtheta| (a front lies outside the centre) and stands ``contrast`` times
    above the lowest density between it and the centre, with at least FRONT_COUNT increments; (NaN, the largest contrast found) without one."""
    edges, counts, total = _one_lag(rows)
    density = counts / np.diff(edges) / max(total, 1.0)
    n = density.size
    folded = 0.5 * (density + density[::-1])[n // 2:]  # bins mirror about 0 (the edges are symmetric)
    pairs = (counts + counts[::-1])[n // 2:]
    centre = 0.5 * (edges[:-1] + edges[1:])[n // 2:]
    outside_centre = centre * rows.lag.iloc[0] > width(rows)  # a front lies beyond the median |dtheta|
    best, found = 0.0, np.nan
    for i in range(1, folded.size - 1):
        if outside_centre[i] and pairs[i] >= FRONT_COUNT and folded[i] >= folded[i - 1] and folded[i] > folded[i + 1]:
            trough = folded[:i].min()
            ratio = folded[i] / trough if trough > 0 else np.inf
            best = max(best, ratio)
            if ratio >= contrast:
                found = float(abs(centre[i]))
    return found, best
