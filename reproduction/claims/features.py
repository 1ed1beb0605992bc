"""Features of kept series that more than one claim reads: the spectrum's peak and slope, the bouts'
speeds, their means over the replicas of a group, and a run's series joined to its summary; and the
claims more than one study answers: time against ensemble averages, the propagator's collapse and fronts."""
from __future__ import annotations

import numpy as np
import pandas as pd
import plotly.graph_objects as go

from dashboard import figures as plots
from engine import comparison, propagator
from engine.analysis import lowest_decade, spectra, spectral_slope
from engine.regimes import BALLISTIC_FROM

from .base import NO_DATA, Claim, fmt, median_ci, verdict

MIN_SPEED_BOUTS = 5
"""Completed bouts a kept series needs for its median bout speed to count."""
MIN_REPLICAS = 3
"""Kept replicas a group needs in both runs for its features to be compared."""


def series_with(run, *columns: str) -> pd.DataFrame:
    """The run's kept series with the named summary columns of each trajectory's group (NaN if absent)."""
    series, summary = run.table("series"), run.table("summary")
    summary = summary.set_index("group") if "group" in summary else summary
    for c in columns if len(series) else ():
        series[c] = series.group.map(summary[c]) if c in summary else np.nan
    return series


def spectrum_features(one: pd.DataFrame) -> tuple[float, float, float, float]:
    """Of one trajectory's series: the peak of the d theta/dt spectrum over 0.5 < omega < 3, the theta
    spectrum's slope over the lowest decade resolved, and that decade (lo, hi)."""
    one = one.sort_values("time")
    omega, p_theta, p_vel = spectra(one.theta.to_numpy(), float(np.median(np.diff(one.time.to_numpy()))))
    band = (omega > 0.5) & (omega < 3)
    lo, hi = lowest_decade(omega)
    return float(omega[band][np.argmax(p_vel[band])]), spectral_slope(omega, p_theta, lo, hi), lo, hi


def bout_speeds(one: pd.DataFrame, window: float, longer_than: float = 0.0) -> np.ndarray:
    """The angular speed of each completed bout of one kept series longer than ``longer_than`` (time):
    |theta change| / duration between successive turning points (engine.observables.bouts.turning_points,
    smoothing ``window`` in time).  The turning points are resolved at the window, so a bout of length T
    reads slow by up to window / T: a bias common to the runs compared."""
    from engine.observables.bouts import turning_points

    one = one.sort_values("time")
    t, theta = one.time.to_numpy(), one.theta.to_numpy()
    turns = turning_points(theta, max(1, round(window / float(np.median(np.diff(t))))))
    if turns.size < 2:
        return np.zeros(0)
    length = np.diff(t[turns])
    return (np.abs(np.diff(theta[turns])) / length)[length > longer_than]


def replica_features(series: pd.DataFrame, window: float) -> pd.DataFrame:
    """Per group of kept series (observe.series.replicas of them): the replicas' mean velocity peak,
    lowest-decade slope and median bout speed (``peak``, ``slope``, ``speed``), each with a 95% interval
    mean +- Z95 s / sqrt(n) over its n replicas (``_lo``, ``_hi``; NaN below MIN_REPLICAS), ``n`` and
    ``energy`` where the series has it.  A bout speed counts only from a series with MIN_SPEED_BOUTS
    completed bouts.  One chaotic trajectory's features scatter from replica to replica, so a change of
    integrator (a different trajectory) is judged against that scatter."""
    rows = []
    for (g, trajectory), one in series.groupby(["group", "trajectory"]):
        peak, slope, _, _ = spectrum_features(one)
        speeds = bout_speeds(one, window)
        rows.append({"group": g, "peak": peak, "slope": slope,
                     "speed": float(np.median(speeds)) if speeds.size >= MIN_SPEED_BOUTS else np.nan,
                     "energy": one.energy.iloc[0] if "energy" in one else np.nan})
    per = pd.DataFrame(rows, columns=["group", "peak", "slope", "speed", "energy"])
    out = per.groupby("group").agg(energy=("energy", "first"), n=("peak", "size"))
    for c in ("peak", "slope", "speed"):
        grouped = per.groupby("group")[c]
        mean, sem, n = grouped.mean(), grouped.sem(), grouped.count()
        half = np.where(n >= MIN_REPLICAS, comparison.Z95 * sem, np.nan)
        out[c], out[f"{c}_lo"], out[f"{c}_hi"] = mean, mean - half, mean + half
    return out.reset_index()


def nu_at(scan: pd.DataFrame, t_min: float) -> tuple[float, float, int]:
    """(nu, its 95% half-width, tail count) of one group's tail scan (its rows of a bouts table: nu above
    each bin edge t_lo) at the edge nearest ``t_min`` in log; NaN and 0 where there is no scan."""
    if scan is None or scan.empty or "nu_above" not in scan or not np.isfinite(t_min) or t_min <= 0:
        return np.nan, np.nan, 0
    row = scan.iloc[int(np.argmin(np.abs(np.log(scan.t_lo.to_numpy()) - np.log(t_min))))]
    return float(row.nu_above), float(1.96 * row.get("nu_above_err", np.nan)), int(row.get("n_above", 0))


ERGODIC_RATIO_SHARE = 0.8
"""Share of groups whose TAMSD / EAMSD interval must hold 1 for time and ensemble averages to agree."""
ERGODIC_EB = 0.5
"""EB a group's median may reach at the window's end and still count as self-averaging (of order 1:
single trajectories do not self-average)."""
ALPHA_TA_TOLERANCE = 0.1
"""|median over groups of alpha_ta - alpha| allowed for one trajectory's exponent to be the ensemble's."""


def ergodicity_claims(summary: pd.DataFrame, topic: str, source: str = "") -> list:
    """Beyond the paper, from the ergodicity observable (engine.observables.ergodicity): do time and
    ensemble averages agree, and is one trajectory's exponent the ensemble's?  Written before the runs
    that answer them.

    1. At the lag nearest the fit window's end: the 95% bootstrap interval of TAMSD / EAMSD holds 1 in
       at least ERGODIC_RATIO_SHARE of the groups, and the median EB is below ERGODIC_EB.
    2. The median over groups of alpha_ta (each group's median single-trajectory exponent) minus alpha
       (the segment estimator's ensemble fit) is within ALPHA_TA_TOLERANCE; the text gives the spread
       of single-trajectory exponents (median 16-84% width)."""
    paper_1 = "(beyond the paper) time and ensemble averages agree: TAMSD = EAMSD, EB small (no weak ergodicity breaking)"
    crit_1 = (f"at the window's end: TAMSD/EAMSD's 95% interval holds 1 in >= {ERGODIC_RATIO_SHARE:.0%} of the groups "
              f"and median EB < {ERGODIC_EB:g}")
    paper_2 = "(beyond the paper) one trajectory's own exponent (its TAMSD) is the ensemble's alpha"
    crit_2 = f"|median over groups of alpha_ta - alpha| <= {ALPHA_TA_TOLERANCE:g}"
    if summary.empty or "eb_window" not in summary:
        return [Claim(topic, paper_1, "no ergodicity observable in the run", crit_1, NO_DATA, source),
                Claim(topic, paper_2, "no ergodicity observable in the run", crit_2, NO_DATA, source)]
    s = summary.dropna(subset=["eb_window", "ta_ea_ratio"])
    holds = (s.ta_ea_ratio_lo <= 1) & (s.ta_ea_ratio_hi >= 1)
    eb, eb_lo, eb_hi = median_ci(s.eb_window.to_numpy())
    ratio = median_ci(s.ta_ea_ratio.to_numpy())
    ballistic = s.alpha >= BALLISTIC_FROM if "alpha" in s else pd.Series(False, index=s.index)
    parts = [f"{holds[m].mean():.0%} of the {int(m.sum())} {what}" for m, what in
             ((~ballistic, f"with alpha < {BALLISTIC_FROM:g}"), (ballistic, "ballistic, whose replicas mostly never separate"))
             if m.any()]
    ours_1 = (f"{len(s)} groups: TAMSD/EAMSD median {fmt(*ratio)}, its interval holds 1 in {holds.mean():.0%} "
              f"({'; '.join(parts)}); EB median {fmt(eb, eb_lo, eb_hi)}, largest {s.eb_window.max():.3g}")
    ok_1 = len(s) > 0 and holds.mean() >= ERGODIC_RATIO_SHARE and eb < ERGODIC_EB
    d = (s.alpha_ta - s.alpha).dropna()
    diff = median_ci(d.to_numpy())
    spread = float(np.nanmedian(s.alpha_ta_q84 - s.alpha_ta_q16))
    ours_2 = (f"alpha_ta - alpha: median {fmt(*diff)} over {d.size} groups; single-trajectory exponents spread "
              f"{spread:.3g} (median 16-84% width within a group)")
    return [Claim(topic, paper_1, ours_1, crit_1, verdict(ok_1), source),
            Claim(topic, paper_2, ours_2, crit_2, verdict(d.size > 0 and abs(diff[0]) <= ALPHA_TA_TOLERANCE) if d.size
                  else NO_DATA, source)]


COLLAPSE_TOLERANCE = 0.05
"""|median over groups of gamma - 1/(3 - alpha)| allowed for the propagator's centre to collapse: the
synthetic Levy walk's gamma lies 0.02 above 1/nu at these lags (finite-lag corrections), and alpha's
95% interval (about +-0.05) moves 1/(3 - alpha) by +-0.03 at alpha = 1.8."""
FRONT_SHARE = 0.5
"""Share of the groups whose propagator must show a side peak for the walk to have ballistic fronts."""
FRONT_SPEED_FACTOR = 1.5
"""How far (a factor either way) the fronts' median speed may lie from the median bout speed."""


def propagator_claims(summary: pd.DataFrame, rows: pd.DataFrame, window, topic: str, source: str = "",
                      series: pd.DataFrame | None = None, bout_window: float | None = None) -> list:
    """Beyond the paper, from the increment histograms (engine.propagator; table ``propagator``): does the
    propagator collapse under the scaling the exponents predict, and has it ballistic fronts?  Written
    before the runs that answer them, over the groups with 1 < alpha < BALLISTIC_FROM (a walk with
    reversals) and the propagator's lags inside the fit ``window``.

    1. Collapse of the centre: gamma, the slope of log median |dtheta| against log t over those lags;
       the centre collapses under t^(1/mu), mu = 3 - alpha (a Levy walk's Levy-stable centre), when
       |median over groups of gamma - 1/(3 - alpha)| <= COLLAPSE_TOLERANCE.  The text gives gamma - alpha/2
       beside it (a self-similar walk, whose every moment scales with one exponent, has gamma = alpha/2).
    2. Fronts: at the longest of those lags, a side peak (engine.propagator.side_peak) in at least
       FRONT_SHARE of the groups; with kept ``series`` (and the bouts' smoothing ``bout_window``), the
       peaks' median speed within a factor FRONT_SPEED_FACTOR of the median speed of the series' bouts
       longer than that lag, the bouts a front at that lag is made of (revised, docs/REPRODUCTION.md: the
       first criterion compared with the median speed of all bouts, which the many short, slow bouts set)."""
    paper_1 = "(beyond the paper) the propagator's centre collapses under t^(1/mu), mu = 3 - alpha (Levy walk)"
    crit_1 = f"1 < alpha < {BALLISTIC_FROM:g}: |median of gamma - 1/(3 - alpha)| <= {COLLAPSE_TOLERANCE:g}"
    paper_2 = "(beyond the paper) the propagator has ballistic fronts (side peaks at |dtheta| = v t) at the bout speed"
    lags = propagator.lags_in_window(rows, None)
    inside = propagator.lags_in_window(rows, window) if window else np.zeros(0)
    bout_speed, n_bouts = median_bout_speed(series, bout_window, inside[-1] if inside.size else 0.0)
    all_speed, n_all = median_bout_speed(series, bout_window)
    crit_2 = (f">= {FRONT_SHARE:.0%} of those groups have a side peak at the longest lag in the window"
              + (f"; its median speed within x{FRONT_SPEED_FACTOR:g} of the median speed of the kept bouts longer "
                 "than that lag" if series is not None and not series.empty else ""))
    walks = summary[(summary.alpha > 1) & (summary.alpha < BALLISTIC_FROM)] if "alpha" in summary else summary.iloc[:0]
    if inside.size < 2 or walks.empty:
        why = ("no propagator table" if not lags.size else f"fewer than two propagator lags in the window {window}"
               if inside.size < 2 else f"no group with 1 < alpha < {BALLISTIC_FROM:g}")
        return [Claim(topic, paper_1, why, crit_1, NO_DATA, source), Claim(topic, paper_2, why, crit_2, NO_DATA, source)]
    shapes = propagator_shapes(walks, rows, inside)
    a, gamma, speed, contrast = (shapes[c].to_numpy(dtype=float) for c in ("alpha", "gamma", "speed", "contrast"))
    d = median_ci(gamma - 1 / (3 - a))
    self_similar = median_ci(gamma - a / 2)
    lag_text = ", ".join(f"{x:g}" for x in inside)
    ours_1 = (f"{a.size} groups, lags {lag_text}: gamma median {np.nanmedian(gamma):.3g}; gamma - 1/(3 - alpha) = "
              f"{fmt(*d)}; gamma - alpha/2 = {fmt(*self_similar)}")
    peaks = np.isfinite(speed)
    ours_2 = (f"side peak at t = {inside[-1]:g} in {peaks.mean():.0%} of {a.size} groups"
              + (f", median speed {np.median(speed[peaks]):.3g} rad/t" if peaks.any() else
                 f" (largest contrast over its trough {np.nanmax(contrast):.3g}, {propagator.FRONT_CONTRAST:g} needed)")
              + (f"; median speed of the {n_bouts} kept bouts longer than t: {bout_speed:.3g} (of all "
                 f"{n_all}: {all_speed:.3g})" if np.isfinite(bout_speed) else ""))
    speed_ok = (not np.isfinite(bout_speed) or
                (peaks.any() and 1 / FRONT_SPEED_FACTOR <= np.median(speed[peaks]) / bout_speed <= FRONT_SPEED_FACTOR))
    return [Claim(topic, paper_1, ours_1, crit_1, verdict(np.isfinite(d[0]) and abs(d[0]) <= COLLAPSE_TOLERANCE), source),
            Claim(topic, paper_2, ours_2, crit_2, verdict(peaks.mean() >= FRONT_SHARE and speed_ok), source)]


def propagator_shapes(summary: pd.DataFrame, rows: pd.DataFrame, lags: np.ndarray) -> pd.DataFrame:
    """Per group of ``summary`` with propagator rows: its alpha, the width exponent gamma over ``lags`` and
    the side peak (``speed``, ``contrast``) at the longest of them (engine.propagator)."""
    by_group = dict(tuple(rows.groupby("group")))
    out = []
    for r in summary.itertuples():
        mine = by_group.get(r.group)
        if mine is not None:
            speed, contrast = propagator.side_peak(mine[np.isclose(mine.lag, lags[-1])])
            out.append({"group": r.group, "alpha": r.alpha, "gamma": propagator.width_exponent(mine, lags)[0],
                        "speed": speed, "contrast": contrast})
    return pd.DataFrame(out, columns=["group", "alpha", "gamma", "speed", "contrast"])


def collapse_figure(summary: pd.DataFrame, rows: pd.DataFrame, window):
    """The propagator's width exponent gamma of each group against its alpha, beside the Levy walk's
    1/(3 - alpha) and the self-similar alpha/2: the collapse claim at a glance; groups with a front filled."""
    inside = propagator.lags_in_window(rows, window) if window else np.zeros(0)
    if inside.size < 2 or "alpha" not in summary:
        return plots.empty_figure("no propagator lags in the fit window")
    shapes = propagator_shapes(summary.dropna(subset=["alpha"]), rows, inside)
    a = np.linspace(1.0, 2.0, 101)
    front = np.isfinite(shapes.speed)
    fig = go.Figure([
        go.Scatter(x=a, y=1 / (3 - a), mode="lines", name="Levy walk: 1/(3 − α)", line=dict(color="#b2182b")),
        go.Scatter(x=a, y=a / 2, mode="lines", name="self-similar: α/2", line=dict(color="#2166ac", dash="dash")),
        *[go.Scatter(x=shapes.alpha[m], y=shapes.gamma[m], mode="markers", name=name,
                     marker=dict(color="black", symbol=symbol, size=8)) for m, name, symbol in
          ((front, "groups with a front", "circle"), (~front, "groups without", "circle-open")) if m.any()]])
    fig.update_layout(xaxis_title="α (MSD)", yaxis_title=f"γ: median |Δθ| ~ t^γ over t = {', '.join(f'{x:g}' for x in inside)}",
                      template=plots.TEMPLATE)
    return fig


def median_bout_speed(series: pd.DataFrame, window: float | None, longer_than: float = 0.0) -> tuple[float, int]:
    """(median speed, count) over every kept series' completed bouts longer than ``longer_than``
    (:func:`bout_speeds`); (NaN, 0) without a series, a bout window or such bouts."""
    if series is None or series.empty or not window:
        return np.nan, 0
    speeds = np.concatenate([bout_speeds(one, window, longer_than) for _, one in series.groupby("trajectory")])
    return (float(np.median(speeds)) if speeds.size else np.nan), int(speeds.size)


AGED_AGREES = (0.8, 1.25)
"""TAMSD / EAMSD(t_a) within this range at the largest age counts as time and ensemble averages agreeing."""


def ageing_claim(ergodicity: pd.DataFrame, ageing: pd.DataFrame, window, topic: str, source: str = "",
                 summary: pd.DataFrame | None = None) -> Claim:
    """Beyond the paper, from the ergodicity observable's ``ages`` (table ``ageing``): where time and
    ensemble averages disagree, is it ageing -- replicas started together, out of equilibrium -- rather
    than ergodicity breaking?  Criterion, written before the runs that answer it: over the groups whose
    TAMSD / EAMSD interval at the lag nearest the window's end excludes 1, the median of TAMSD /
    EAMSD(t_a) at the largest age lies within AGED_AGREES and the median |log| of it is below that of
    TAMSD / EAMSD from t = 0 (the MSD from a later start has moved towards the time average).  With the
    ``summary``, the text gives the same medians over the non-ballistic groups alone (alpha <
    BALLISTIC_FROM), whose replicas separate."""
    paper = "(beyond the paper) where TAMSD and EAMSD disagree, the walk ages: the MSD from a later start t_a is the TAMSD"
    crit = (f"groups whose ratio interval excludes 1: median TAMSD / EAMSD(t_a) at the largest age within "
            f"[{AGED_AGREES[0]:g}, {AGED_AGREES[1]:g}] and closer to 1 (in log) than from t = 0")
    if ageing.empty or ergodicity.empty or not window:
        return Claim(topic, paper, "no ageing table (ergodicity.ages) in the run", crit, NO_DATA, source)
    lag = ergodicity.lag.unique()[np.argmin(np.abs(np.log(ergodicity.lag.unique() / window[1])))]
    at = ergodicity[ergodicity.lag == lag].set_index("group")
    age = ageing.age.max()
    aged = ageing[(ageing.age == age) & (ageing.lag == lag)].set_index("group")
    off = at[(at.ratio_lo > 1) | (at.ratio_hi < 1)].index.intersection(aged.index)
    if off.empty:
        return Claim(topic, paper, f"at t = {lag:g} every group's TAMSD / EAMSD interval holds 1 (or the run did not "
                     f"reach t_a + t = {age + lag:g}): nothing to explain", crit, NO_DATA, source)
    def spread(ratio) -> float:  # how far from 1, in log: the median |log ratio|
        return float(np.median(np.abs(np.log(ratio))))

    from_0 = at.ratio[off].to_numpy()
    from_age = (aged.tamsd[off] / aged.eamsd[off]).to_numpy()
    m0, ma = median_ci(from_0), median_ci(from_age)
    closer = spread(from_age) < spread(from_0)
    ours = (f"{off.size} of {len(at)} groups disagree at t = {lag:g}: TAMSD / EAMSD from t = 0 median {fmt(*m0)} "
            f"(median |log| {spread(from_0):.3g}), "
            f"from t_a = {age:g} {fmt(*ma)} (median |log| {spread(from_age):.3g}); the ages run: " + ", ".join(
                f"t_a = {a:g}: {np.median((d.tamsd / d.eamsd).to_numpy()):.3g}" for a, d in
                ageing[(ageing.lag == lag) & ageing.group.isin(off)].groupby("age")))
    if summary is not None and "alpha" in summary:
        walks = off.intersection(summary.set_index("group").query(f"alpha < {BALLISTIC_FROM}").index)
        if len(walks):
            walk_0, walk_age = at.ratio[walks].to_numpy(), (aged.tamsd[walks] / aged.eamsd[walks]).to_numpy()
            ours += (f"; the {len(walks)} of them with alpha < {BALLISTIC_FROM:g}: from t = 0 {fmt(*median_ci(walk_0))}, "
                     f"from t_a = {age:g} {fmt(*median_ci(walk_age))}, median |log| {spread(walk_0):.3g} -> "
                     f"{spread(walk_age):.3g}")
    ok = closer and AGED_AGREES[0] <= ma[0] <= AGED_AGREES[1]
    return Claim(topic, paper, ours, crit, verdict(ok), source)
