"""Features of kept series that more than one claim reads: the spectrum's peak and slope, the bouts'
speeds, their means over the replicas of a group, and a run's series joined to its summary."""
from __future__ import annotations

import numpy as np
import pandas as pd

from engine import comparison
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


def bout_speeds(one: pd.DataFrame, window: float) -> np.ndarray:
    """The angular speed of each completed bout of one kept series: |theta change| / duration between
    successive turning points (engine.observables.bouts.turning_points, smoothing ``window`` in time).
    The turning points are resolved at the window, so a bout of length T reads slow by up to window / T:
    a bias common to the runs compared."""
    from engine.observables.bouts import turning_points

    one = one.sort_values("time")
    t, theta = one.time.to_numpy(), one.theta.to_numpy()
    turns = turning_points(theta, max(1, round(window / float(np.median(np.diff(t))))))
    return np.abs(np.diff(theta[turns])) / np.diff(t[turns]) if turns.size > 1 else np.zeros(0)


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
