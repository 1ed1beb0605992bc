"""Paper Fig. 2 (studies/paper_fig2_trajectories): theta(t), its spectra and the long exposures at five
energies; the degenerate line sqrt(3/2), the omega^-2 slope at E = 0.62 and the beat at E = 0.28."""
from __future__ import annotations

import numpy as np
import pandas as pd

from dashboard import figures as plots
from dashboard.figures import decimate
from engine.analysis import line_splitting, local_slopes, spectra, widest_band
from engine.autocorrelation import green_kubo
from engine.paper import OMEGA_DEGENERATE

from .base import NO_DATA, Claim, fmt, register, verdict
from .features import series_with, spectrum_features

STUDIES = ("paper_fig2_trajectories",)
FIGURE_POINTS = 20_000
"""Points of a theta(t) or long-exposure figure at most (every k-th sample)."""


def spectrum_claims(series: pd.DataFrame, source: str = "") -> list[Claim]:
    """Fig. 2 e-h: at E = 0.02 the spectrum peaks at the degenerate frequency sqrt(3/2); at E = 0.62 it
    has an omega^-2 slope (Brownian motion) and still a peak near sqrt(3/2).

    Ours: Welch spectra (engine.analysis.spectra, the longest segments that give 8, so the lowest
    frequencies the run resolves) of the kept series of the E = 0.02 and the E = 0.62 trajectory
    (``series`` needs an ``energy`` column; an ``alpha`` column, the group's MSD exponent on the long
    window, adds the Levy-walk expectation S(omega) ~ omega^-(1 + alpha)).  The peak is the maximum of
    the angular-velocity spectrum over 0.5 < omega < 3; the slope is a least-squares line of log P_theta
    against log omega over the lowest decade resolved (engine.analysis.lowest_decade), shown beside the
    slopes over the next decade and over 0.01 < omega < 0.3 (the band dependence).  Criteria: peak
    within 5% of sqrt(3/2) at E = 0.02 and 10% at 0.62 (the paper's "around"); slope within 0.3 of -2."""
    if series.empty or "energy" not in series:
        return [Claim("spectra", "peak at sqrt(3/2); omega^-2 slope", "no series kept", "", NO_DATA, source)]
    out = []
    by_energy = {e: g.sort_values("time") for e, g in series.groupby(series.energy.round(4))}
    for e_paper, tol in ((0.02, 0.05), (0.62, 0.10)):
        e = min(by_energy, key=lambda x: abs(x - e_paper))
        if abs(e - e_paper) > 0.01:
            out.append(Claim("spectra", f"peak near sqrt(3/2) at E = {e_paper}", f"no series at E = {e_paper}",
                             f"within {tol:.0%}", NO_DATA, source))
            continue
        one = by_energy[e][by_energy[e].trajectory == by_energy[e].trajectory.iloc[0]]
        peak, slope, lo, hi = spectrum_features(one)
        out.append(Claim("spectra", f"E = {e_paper}: spectrum peaks at the degenerate frequency sqrt(3/2) = 1.225",
                         f"peak of the d theta/dt spectrum at omega = {peak:.4g}", f"within {tol:.0%} of sqrt(3/2)",
                         verdict(abs(peak / OMEGA_DEGENERATE - 1) <= tol), source))
        if e_paper == 0.62:
            out.append(brownian_slope_claim(one, slope, lo, hi, source))
    return out


SLOPE_TOLERANCE = 0.3
BROWNIAN_BAND = 1.0
"""Decades a band of local slope -2 +- SLOPE_TOLERANCE must span, below SLOPE_TOP, to count as "a
constant omega^-2 slope"."""
SLOPE_TOP = 0.5
"""The local-slope curve stops below this frequency: above it lies the peak near sqrt(3/2)."""


def slope_curve(one: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """The local slope of one trajectory's theta spectrum (half-decade windows) from twice the spacing of
    its Welch spectrum to SLOPE_TOP."""
    omega, p_theta, _ = spectra(one.theta.to_numpy(), float(np.median(np.diff(one.time.to_numpy()))))
    return local_slopes(omega, p_theta, 2 * (omega[1] - omega[0]) * 10 ** 0.25, SLOPE_TOP / 10 ** 0.25)


def brownian_slope_claim(one: pd.DataFrame, lowest: float, lo: float, hi: float, source: str = "") -> Claim:
    """Fig. 2g: at E = 0.62 "the power spectrum fills up, adopting a constant omega^-2 slope fitting Brownian
    motion yet continues to display a significant peak around the linear frequency sqrt(3/2)".

    The paper's figure is not in the source we have and its caption gives no frequency range, so which band
    it shows is not determined; the sentence says the slope is *constant* at -2 somewhere below the peak.
    Ours (revised, docs/REPRODUCTION.md; the first criterion judged one number, the slope over the lowest
    decade resolved): the local slope as a curve (half-decade windows, engine.analysis.local_slopes) from
    the lowest resolved frequency to SLOPE_TOP, and the widest band over which it stays within
    SLOPE_TOLERANCE of -2.  Criterion: that band spans at least BROWNIAN_BAND decade."""
    paper = "E = 0.62: the theta spectrum has a constant omega^-2 slope (Brownian motion) below the peak"
    crit = (f"the local slope within {SLOPE_TOLERANCE:g} of -2 over a band of >= {BROWNIAN_BAND:g} decade below "
            f"omega = {SLOPE_TOP:g}")
    centres, slopes = slope_curve(one)
    a, b = widest_band(centres, slopes, -2.0, SLOPE_TOLERANCE)
    decades = np.log10(b / a) + 0.5 if np.isfinite(a) else 0.0  # + the window's own half decade
    curve = ", ".join(f"{c:.2g}: {x:.2f}" for c, x in list(zip(centres, slopes))[::3])
    levy = (f"; a Levy walk with this run's alpha = {one.alpha.iloc[0]:.3g} has -(1 + alpha) = {-1 - one.alpha.iloc[0]:.3g}"
            if "alpha" in one and np.isfinite(one.alpha.iloc[0]) else "")
    band = (f"within {SLOPE_TOLERANCE:g} of -2 over {a / 10 ** 0.25:.2g} < omega < {b * 10 ** 0.25:.2g} ({decades:.2g} decades)"
            if np.isfinite(a) else f"never within {SLOPE_TOLERANCE:g} of -2")
    return Claim("spectra", paper, f"local slope {band}; the curve (omega: slope) {curve}; over the lowest decade "
                 f"resolved ({lo:.2g}-{hi:.2g}) {lowest:.3g}{levy}", crit, verdict(decades >= BROWNIAN_BAND), source)


def slope_curve_figure(series: pd.DataFrame):
    """The local slope of each kept trajectory's theta spectrum against omega, with -2 (Brownian motion)
    and its tolerance band."""
    import plotly.graph_objects as go

    if series.empty:
        return plots.empty_figure("no series kept")
    out = go.Figure()
    for key, one in series.groupby("trajectory"):
        centres, slopes = slope_curve(one.sort_values("time"))
        out.add_trace(go.Scatter(x=centres, y=slopes, mode="lines+markers", name=f"E = {one.energy.iloc[0]:.3g}"
                                 if "energy" in one else f"trajectory {key}"))
    out.add_hrect(y0=-2 - SLOPE_TOLERANCE, y1=-2 + SLOPE_TOLERANCE, fillcolor="gray", opacity=0.15, line_width=0)
    out.add_hline(y=-2, line_dash="dash", annotation_text="ω⁻² (Brownian)")
    out.update_layout(xaxis_type="log", xaxis_title=plots.label("omega"), yaxis_title="local slope of log P_θ",
                      template=plots.TEMPLATE)
    return out


BEAT_ENERGY = 0.28
LINE_RATIO = 0.1
"""The weaker of two lines counts as a line when its power is at least this share of the stronger's."""
BEAT_TOLERANCE = 0.2


def beat_claim(series: pd.DataFrame, source: str = "") -> Claim:
    """Fig. 2 b/f: at E = 0.28 "the degenerate frequency sqrt(3/2) splits and a beating phenomenon is
    observed" (the periodic energy transfer between the two degenerate modes).

    Ours (engine.analysis.line_splitting): the two strongest local maxima of the d theta/dt spectrum
    within 25% of sqrt(3/2) (Welch, 4 segments of the kept series), and the period of the slow
    modulation of that band's amplitude (its Hilbert envelope).  Criterion, written before the run: two
    lines, at least 3 resolution bins apart, the weaker with at least LINE_RATIO of the stronger's power,
    and the envelope's period within BEAT_TOLERANCE of 2 pi / (omega_2 - omega_1), the beat the two lines
    imply.  The E = 0.02 trajectory is measured the same way and reported beside it."""
    paper = "E = 0.28: the degenerate line sqrt(3/2) splits in two and theta beats (Fig. 2 b/f)"
    crit = (f"two lines >= 3 bins apart, the weaker >= {LINE_RATIO:g} of the stronger's power; envelope period "
            f"within {BEAT_TOLERANCE:.0%} of 2 pi / splitting")
    if series.empty or "energy" not in series:
        return Claim("beat", paper, "no series kept", crit, NO_DATA, source)
    by_energy = dict(tuple(series.groupby(series.energy.round(4))))

    def lines(e):  # of the first kept trajectory at E
        one = by_energy[e][by_energy[e].trajectory == by_energy[e].trajectory.iloc[0]].sort_values("time")
        return line_splitting(one.theta.to_numpy(), float(np.median(np.diff(one.time.to_numpy()))), OMEGA_DEGENERATE)

    e = min(by_energy, key=lambda x: abs(x - BEAT_ENERGY))
    if abs(e - BEAT_ENERGY) > 0.01:
        return Claim("beat", paper, f"no series at E = {BEAT_ENERGY}", crit, NO_DATA, source)
    r = lines(e)
    two = r.ratio >= LINE_RATIO and r.splitting >= 3 * r.resolution
    beats = two and abs(r.beat_period / r.predicted_beat - 1) <= BEAT_TOLERANCE
    low = min(by_energy, key=lambda x: abs(x - 0.02))
    lo = r if low == e else lines(low)
    ours = (f"lines at omega = {r.omega_1:.4f} and {r.omega_2:.4f} (splitting {r.splitting:.3g} = "
            f"{r.splitting / r.resolution:.0f} bins, power ratio {r.ratio:.2f}); envelope period {r.beat_period:.4g} "
            f"against 2 pi / splitting = {r.predicted_beat:.4g}; at E = {low:g}: splitting {lo.splitting:.3g} "
            f"({lo.splitting / lo.resolution:.0f} bins), ratio {lo.ratio:.2f}")
    return Claim("beat", paper, ours, crit, verdict(beats), source)


GREEN_KUBO_DIFFUSIVE = 0.1
"""|alpha - 1| at most this (where the MSD's D is stored, engine.analysis) for the Green-Kubo comparison."""


def green_kubo_rows(series: pd.DataFrame, summary: pd.DataFrame, window) -> pd.DataFrame:
    """Per kept trajectory (``series`` with ``energy``): D_GK over the fit ``window`` with its block interval
    (engine.autocorrelation.green_kubo) beside its group's alpha and the MSD's D with their intervals."""
    summary = summary.set_index("group") if "group" in summary else summary
    rows = []
    for (g, trajectory), one in series.groupby(["group", "trajectory"]):
        one = one.sort_values("time")
        gk = green_kubo(one.theta.to_numpy(), float(np.median(np.diff(one.time.to_numpy()))), window)
        row = summary.loc[g] if g in summary.index else pd.Series(dtype=float)
        rows.append({"group": g, "trajectory": trajectory, "energy": float(one.energy.iloc[0]),
                     **{k: gk[k] for k in ("D_gk", "D_gk_lo", "D_gk_hi")},
                     **{c: float(row.get(c, np.nan)) for c in ("alpha", "D", "D_lo", "D_hi")}})
    return pd.DataFrame(rows)


def green_kubo_claim(rows: pd.DataFrame, window, source: str = "") -> Claim:
    """Beyond the paper: where the rotation diffuses, the Green-Kubo integral of the angular velocity's
    autocorrelation is the MSD's diffusion coefficient, D = int_0^inf <theta'(0) theta'(t)> dt.

    Ours (criterion written before the run): for each kept series of a group with |alpha - 1| <=
    GREEN_KUBO_DIFFUSIVE (where D is stored), D_GK, the running integral's mean over the MSD's fit window
    (engine.autocorrelation), and the group's D from the MSD; they agree when their 95% intervals (blocks
    of the one series; bootstrap over the group's replicas) overlap, at every such energy."""
    paper = "(beyond the paper) where alpha = 1, Green-Kubo: D = int <theta'(0) theta'(t)> dt equals the MSD's D"
    crit = f"|alpha - 1| <= {GREEN_KUBO_DIFFUSIVE:g}: the 95% intervals of D_GK (one series) and D (MSD) overlap"
    if rows.empty:
        return Claim("Green-Kubo", paper, "no series kept", crit, NO_DATA, source)
    near = rows[(rows.alpha - 1).abs() <= GREEN_KUBO_DIFFUSIVE].dropna(subset=["D", "D_gk"])
    others = ", ".join(f"E = {r.energy:g} (alpha {r.alpha:.3g}): I(t) over the window {r.D_gk:.3g}"
                       for r in rows.itertuples() if r.Index not in near.index)
    if near.empty:
        return Claim("Green-Kubo", paper, f"no kept series where alpha is within {GREEN_KUBO_DIFFUSIVE:g} of 1; "
                     + others, crit, NO_DATA, source)
    overlap = (near.D_gk_lo <= near.D_hi) & (near.D_lo <= near.D_gk_hi)
    ours = "; ".join(f"E = {r.energy:g} (alpha {r.alpha:.3g}): D_GK = {fmt(r.D_gk, r.D_gk_lo, r.D_gk_hi)}, MSD's D = "
                     f"{fmt(r.D, r.D_lo, r.D_hi)} (ratio {r.D_gk / r.D:.3g})" for r in near.itertuples())
    ours += f"; window {window[0]:g}-{window[1]:g}" + (f"; elsewhere (no plateau expected) {others}" if others else "")
    return Claim("Green-Kubo", paper, ours, crit, verdict(bool(overlap.all())), source)


def _series(runs):
    run = runs.latest("paper_fig2_trajectories")
    return run, (runs.memo("fig2 series", lambda: series_with(run, "energy", "alpha")) if run else pd.DataFrame())


def claims(runs) -> list[Claim]:
    run, series = _series(runs)
    if run is None:
        return [Claim("spectra", "Fig. 2 spectra", "no paper_fig2_trajectories run", "", NO_DATA)]
    window = run.manifest.fit_window
    gk = (runs.memo("fig2 green-kubo", lambda: green_kubo_rows(series, run.table("summary"), window))
          if window and not series.empty else pd.DataFrame())
    return [*spectrum_claims(series, run.ref), beat_claim(series, run.ref), green_kubo_claim(gk, window, run.ref)]


def line_splitting_figure(series: pd.DataFrame, centre: float = OMEGA_DEGENERATE, half_width: float = 0.25):
    """The d theta/dt spectrum of each kept trajectory around ``centre`` (Welch, 4 segments; log power),
    with its two strongest lines marked (engine.analysis.line_splitting; paper Fig. 2 b/f)."""
    import plotly.graph_objects as go

    if series.empty:
        return plots.empty_figure("no series kept")
    out = go.Figure()
    for key, one in series.groupby("trajectory"):
        one = one.sort_values("time")
        r = line_splitting(one.theta.to_numpy(), float(np.median(np.diff(one.time.to_numpy()))), centre, half_width)
        name = f"E = {one.energy.iloc[0]:.3g}" if "energy" in one else f"trajectory {key}"
        out.add_trace(go.Scatter(x=r.omega, y=r.power, mode="lines", name=f"{name}: lines {r.omega_1:.4f}, {r.omega_2:.4f}"))
    out.add_vline(x=centre, line_dash="dash", line_color="red", annotation_text="√(3/2)")
    out.update_layout(yaxis_type="log", xaxis_title=plots.label("omega"), yaxis_title="power of dθ₁/dt",
                      template=plots.TEMPLATE)
    return out


def figures(runs) -> list:
    run, series = _series(runs)
    if run is None or series.empty:
        return []
    low = series[series.energy.round(4).isin([0.02, 0.28])]
    out = [("Fig. 2 b/f: the d theta/dt spectrum near sqrt(3/2) at E = 0.02 (one line) and 0.28 (split)",
            line_splitting_figure(low)),
           ("Fig. 2 e-h: the local slope of the theta spectrum against omega (half-decade windows), -2 dashed",
            slope_curve_figure(series))]
    if run.manifest.fit_window:
        out.append(("Beyond the paper: the angular velocity's autocorrelation and its Green-Kubo integral, with D "
                    "from the MSD (dashed) where alpha is 1; the fit window shaded",
                    plots.velocity_autocorrelation_figure(series, run.manifest.fit_window, run.table("summary"))))
    for e, one in series.groupby(series.energy.round(4)):
        out += [(f"Fig. 2, E = {e:g}: theta(t)", plots.theta_figure(decimate(one, FIGURE_POINTS))),
                (f"Fig. 2, E = {e:g}: power spectra", plots.spectrum_figure(one)),
                (f"Fig. 2, E = {e:g}: long exposure", plots.long_exposure_figure(decimate(one, FIGURE_POINTS)))]
    return out


register(__name__, STUDIES, claims, figures)
