"""The paper's claims, each set beside our numbers from stored tables (the reproduction report).

Every function here is pure: stored tables (pandas) in, :class:`Claim` rows out.  A claim carries the
paper's statement and number, ours with an interval, the criterion used to call it agreeing (stated, so a
reader can disagree with it), and the verdict.  The criteria were written before the CPU-size runs;
the few revised after the first run are listed, with the reason and the first outcome, in
docs/REPRODUCTION.md.  A second revision came with the long-window estimators (relative fit window,
window systematic, D where alpha ~ 1, KS-chosen nu cutoff): written down here before the studies were
rerun, and listed there too.

Sources of the claims: main text (regimes, D slope, alpha = 3 - nu, Fig. 2 spectra, eq. constVel),
SI "Calculating the MSD" (alpha = 1.85), SI "Poincare sections" (fixed points), SI Methods (robustness).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from engine import comparison
from engine.analysis import held_where, line_splitting, lowest_decade, series_alpha, spectra, spectral_slope
from engine.regimes import BALLISTIC_FROM, DIFFUSIVE_WITHIN, non_rotating
from engine.tails import MIN_TAIL
from engine.store import Manifest

AGREES, DISAGREES, NO_DATA = "agrees", "disagrees", "no data"

REGIME_LOW, REGIME_HIGH = 0.35, 0.7
"""The paper's regime boundaries: alpha ~ 2 below 0.35, 1 < alpha < 2 up to 0.7, alpha ~ 1 above."""
D_SLOPE = 0.32
ALPHA_MSD_EXAMPLE = 1.85
OMEGA_DEGENERATE = np.sqrt(1.5)
CONSTVEL = np.sqrt(1.5) / 16
"""eq. constVel: theta1_bar' = (1/16) sqrt(3/2) A1 A2 sin(phi1 - phi2) in the shape modes."""


@dataclass
class Claim:
    topic: str
    paper: str
    ours: str
    criterion: str
    verdict: str
    source: str = ""


def _verdict(ok) -> str:
    return AGREES if ok else DISAGREES


def _median_ci(values: np.ndarray, n_boot: int = 2000, seed: int = 0) -> tuple[float, float, float]:
    """Median and its 95% bootstrap interval (resampling the values, i.e. the initial conditions)."""
    values = np.asarray(values, float)
    values = values[np.isfinite(values)]
    if values.size == 0:
        return np.nan, np.nan, np.nan
    rng = np.random.default_rng(seed)
    boot = np.median(rng.choice(values, (n_boot, values.size)), axis=1)
    return float(np.median(values)), float(np.percentile(boot, 2.5)), float(np.percentile(boot, 97.5))


def _fmt(x: float, lo: float | None = None, hi: float | None = None, digits: int = 3) -> str:
    if not np.isfinite(x):
        return "n/a"
    s = f"{x:.{digits}g}"
    if lo is not None and hi is not None and np.isfinite(lo) and np.isfinite(hi):
        s += f" [{lo:.{digits}g}, {hi:.{digits}g}]"
    return s


# ----------------------------------------------------------------------------- motion classes
# engine.regimes defines them once (alpha >= 1.9 ballistic, |alpha - 1| <= 0.1 diffusive, non-rotating
# orbits apart), for these claims, the atlas and the dashboard.


def combined(lo: float, hi: float, sys: float) -> tuple[float, float]:
    """A 95% interval widened by a systematic on each side (linear addition: conservative)."""
    sys = sys if np.isfinite(sys) else 0.0
    return lo - sys, hi + sys


# ----------------------------------------------------------------------------- alpha(E) and D(E)

def regime_claims(summary: pd.DataFrame, source: str = "") -> list[Claim]:
    """alpha ~ 2 below E = 0.35, 1 < alpha < 2 for 0.35 < E < 0.7, alpha ~ 1 above (main text, Fig. alpha&D).

    Ours: the median alpha over the rotating initial conditions in each regime (non-rotating orbits,
    :func:`non_rotating`, counted apart), with a 95% bootstrap interval over initial conditions widened
    by the median window systematic alpha_sys (:func:`combined`).  Criteria: that interval meets the
    regime's range: [1.9, 2.1] for "~ 2", (1.1, 1.9) for "between", [0.9, 1.1] for "~ 1" (the 0.1 of
    the motion classes)."""
    out = []
    bands = ((None, REGIME_LOW, "alpha ~ 2 (ballistic) for E < 0.35", (BALLISTIC_FROM, 2.1)),
             (REGIME_LOW, REGIME_HIGH, "1 < alpha < 2 (Levy walk) for 0.35 < E < 0.7", (1 + DIFFUSIVE_WITHIN, BALLISTIC_FROM)),
             (REGIME_HIGH, None, "alpha ~ 1 (diffusion) for E > 0.7", (1 - DIFFUSIVE_WITHIN, 1 + DIFFUSIVE_WITHIN)))
    for lo, hi, paper, (a, b) in bands:
        criterion = f"median's interval (+- alpha_sys) meets [{a:g}, {b:g}]"
        sel = summary
        if lo is not None:
            sel = sel[sel.energy > lo]
        if hi is not None:
            sel = sel[sel.energy < hi]
        if sel.empty or "alpha" not in sel:
            out.append(Claim("regimes", paper, "no initial conditions in this range", criterion, NO_DATA, source))
            continue
        still = non_rotating(sel)
        rot = sel[~still]
        med, mlo, mhi = _median_ci(rot.alpha)
        sys = float(np.nanmedian(rot.alpha_sys)) if "alpha_sys" in rot and rot.alpha_sys.notna().any() else np.nan
        clo, chi = combined(mlo, mhi, sys)
        q16, q84 = np.nanpercentile(rot.alpha, [16, 84])
        out.append(Claim("regimes", paper, f"median {_fmt(med, mlo, mhi)}, alpha_sys {sys:.2g}, over {len(rot)} rotating "
                         f"initial conditions (16-84%: {q16:.3g}-{q84:.3g}); {int(still.sum())} non-rotating apart",
                         criterion, _verdict(clo <= b and chi >= a), source))
    out.extend(boundary_claims(summary, source))
    return out


def boundary_claims(summary: pd.DataFrame, source: str = "") -> list[Claim]:
    """Where the regimes begin (paper: "at around E = 0.35 trajectories begin to change from ballistic
    angular motion to anomalous diffusion ... at around E = 0.7 trajectories begin to change to regular
    diffusion").

    Ours: the onset from the median alpha over the rotating initial conditions of each energy: the
    lowest energy from which, at every higher energy of the grid, the median is below 1.9 (no longer
    ballistic), respectively below 1.1 (diffusive); each family's onset beside it when the summary has a
    ``run`` column (one label per initial-condition family).  Criterion: the pooled onset within 0.1 of
    the paper's value (the paper reads its boundaries off a plot)."""
    if summary.empty or "alpha" not in summary:
        return []
    rot = summary[~non_rotating(summary)]
    median = rot.groupby(rot.energy.round(6)).alpha.median().sort_index()
    spacing = float(np.median(np.diff(median.index))) if len(median) > 1 else np.nan
    out = []
    for level, paper, e_paper in ((BALLISTIC_FROM, "ballistic motion begins to end around E = 0.35", REGIME_LOW),
                                  (1 + DIFFUSIVE_WITHIN, "regular diffusion (alpha = 1) begins around E = 0.7", REGIME_HIGH)):
        onset = _onset(median, level)
        ours = (f"median alpha below {level:g} from E = {onset:.3g} on; grid spacing {spacing:.2g}"
                if np.isfinite(onset) else f"the median never stays below {level:g}")
        if "run" in rot and rot.run.nunique() > 1:  # one series per initial-condition family
            per = {k: _onset(g.groupby(g.energy.round(6)).alpha.median().sort_index(), level) for k, g in rot.groupby("run")}
            ours += "; by family: " + ", ".join(f"{k}: {v:.3g}" for k, v in per.items())
        out.append(Claim("regimes", paper, ours, "onset within 0.1 of the paper's value",
                         _verdict(np.isfinite(onset) and abs(onset - e_paper) <= 0.1), source))
    return out


def _onset(values: pd.Series, level: float) -> float:
    """The lowest index from which every value (in index order) is below ``level``; NaN if none."""
    below = (values < level).to_numpy()[::-1]
    run = np.cumprod(below)[::-1].astype(bool)  # True where this and every later value is below
    return float(values.index[np.argmax(run)]) if run.any() else np.nan


D_RANGES = ((0.7, 1.5), (0.9, 1.5), (1.1, 1.5), (0.7, 1.1))
"""Energy ranges of the D(E) slope: the first is the claim's, the others show its range dependence."""


def line_slope(x: np.ndarray, y: np.ndarray, n_boot: int = 2000, seed: int = 0) -> tuple[float, float, float]:
    """Unweighted least-squares slope of y on x, with a 95% bootstrap interval over the points."""
    if np.unique(x).size < 3:
        return np.nan, np.nan, np.nan
    slope = float(np.polyfit(x, y, 1)[0])
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, x.size, (n_boot, x.size))
    xb, yb = x[idx], y[idx]
    xm, ym = xb.mean(axis=1, keepdims=True), yb.mean(axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        boot = ((xb - xm) * (yb - ym)).sum(axis=1) / ((xb - xm) ** 2).sum(axis=1)
    lo, hi = np.nanpercentile(boot, [2.5, 97.5])
    return slope, float(lo), float(hi)


def d_slope_claim(summary: pd.DataFrame, source: str = "") -> Claim:
    """D grows linearly with E with slope 0.32 where alpha = 1 (main text, Fig. alpha&D).

    Ours: D = MSD / (2 t) over the fit window, stored only where |alpha - 1| <= 0.1 (a diffusion
    coefficient only there); an unweighted least-squares line D = a + b E through those initial
    conditions with 0.7 <= E <= 1.5, b with a 95% bootstrap interval over initial conditions; the same
    slope over the other D_RANGES, half their spread the range systematic.  Criterion: 0.32 inside the
    interval widened by the range systematic and by 0.005 (the paper's rounding)."""
    paper = "D linear in E with slope 0.32 in the alpha = 1 regime"
    crit = "0.32 inside our 95% interval +- range systematic (+- 0.005 rounding)"
    if summary.empty or "D" not in summary:
        return Claim("D(E)", paper, "no D in the runs", crit, NO_DATA, source)
    ok = summary.dropna(subset=["D"])
    slopes = {}
    for lo, hi in D_RANGES:
        sel = ok[(ok.energy >= lo - 1e-9) & (ok.energy <= hi + 1e-9)]
        slopes[(lo, hi)] = (line_slope(sel.energy.to_numpy(), sel.D.to_numpy()), len(sel))
    (slope, lo, hi), n = slopes[D_RANGES[0]]
    if not np.isfinite(slope):
        return Claim("D(E)", paper, f"only {n} diffusive initial conditions with 0.7 <= E <= 1.5", crit, NO_DATA, source)
    others = [v[0][0] for v in slopes.values() if np.isfinite(v[0][0])]
    sys = (max(others) - min(others)) / 2
    clo, chi = combined(lo, hi, sys)
    by_range = ", ".join(f"{a:g}-{b:g}: {v[0][0]:.3g} ({v[1]})" for (a, b), v in slopes.items())
    return Claim("D(E)", paper, f"slope {_fmt(slope, lo, hi)} from {n} diffusive initial conditions, range "
                 f"systematic {sys:.2g}; by energy range (initial conditions): {by_range}; "
                 f"{len(summary[summary.energy >= 0.7]) - len(ok[ok.energy >= 0.7])} with E >= 0.7 not diffusive",
                 crit, _verdict(clo - 0.005 <= D_SLOPE <= chi + 0.005), source)


# ----------------------------------------------------------------------------- the MSD example

def levy_zeta_shape(row, nu: float) -> tuple[bool, str]:
    """zeta(q) of a Levy walk with 1 < nu < 2 (Rebenshtok et al. 2014): slope 1/nu below q = nu, 1 above.
    Judged: high-q slope within 0.15 of 1, a kink (low-q slope at least 0.1 below it) and, with nu
    known, low-q slope within 0.15 of 1/nu and the break within 0.5 of nu."""
    high, low, qc = row.zeta_slope_high, row.zeta_slope_low, row.zeta_q_c
    ok = abs(high - 1) <= 0.15 and high - low >= 0.1
    text = f"zeta slopes {low:.3g} below q = {qc:.3g}, {high:.3g} above"
    if np.isfinite(nu) and 1 < nu < 2:
        ok = ok and abs(low - 1 / nu) <= 0.15 and abs(qc - nu) <= 0.5
        text += f"; a Levy walk with this run's nu = {nu:.3g} has {1 / nu:.3g} below q = {nu:.3g}, 1 above"
    elif np.isfinite(nu):
        text += f"; this run's nu = {nu:.3g} is outside (1, 2)"
    return bool(ok), text


def msd_example_claims(summary: pd.DataFrame, source: str = "") -> list[Claim]:
    """SI "Calculating the MSD": alpha = 1.85 at A = 1.3, phi2 = pi/8, and a bilinear zeta(q).

    Criteria: 1.85 inside our 95% bootstrap interval widened by alpha_sys (the window systematic) and by
    0.005 (rounding); zeta(q) of the Levy-walk shape (:func:`levy_zeta_shape`)."""
    out = []
    crit = "1.85 inside our 95% interval +- alpha_sys (+- 0.005 rounding)"
    if summary.empty or "alpha" not in summary:
        return [Claim("MSD example", "alpha = 1.85", "no summary", crit, NO_DATA, source)]
    row = summary.iloc[0]
    sys = float(row.get("alpha_sys", 0.0))
    lo, hi = combined(row.alpha_lo, row.alpha_hi, sys)
    windows = (f"; shorter window {row.alpha_shorter:.3g}, longer {row.alpha_longer:.3g}"
               if "alpha_shorter" in row else "")
    collapsed = "; the bootstrap interval has collapsed (replicas never separated)" if row.get("alpha_ci_collapsed", False) else ""
    out.append(Claim("MSD example", "alpha = 1.85 (10 replicas, d = 5000, T = 1e7)",
                     f"alpha = {_fmt(row.alpha, row.alpha_lo, row.alpha_hi)} +- {sys:.2g} (window){windows}{collapsed}",
                     crit, _verdict(lo - 0.005 <= ALPHA_MSD_EXAMPLE <= hi + 0.005), source))
    if "zeta_slope_low" in summary:
        ok, text = levy_zeta_shape(row, float(row.get("nu", np.nan)))
        out.append(Claim("MSD example", "the fractional moments' exponents zeta(q) are bilinear (Levy walk)", text,
                         "high-q slope within 0.15 of 1, low-q slope >= 0.1 below it; with 1 < nu < 2: low-q slope "
                         "within 0.15 of 1/nu, break within 0.5 of nu", _verdict(ok), source))
    return out


# ----------------------------------------------------------------------------- Levy walks

GOF_REJECT = 0.1
"""Goodness-of-fit p below this: the power-law tail is ruled out (Clauset et al. 2009)."""


def levy_claim(summary: pd.DataFrame, source: str = "") -> list[Claim]:
    """Main text, Fig. Levy: near the loss of integrability nu is close to 1 and alpha = 3 - nu holds well;
    at higher energy nu grows and alpha departs from 3 - nu.

    Ours: the residual alpha - (3 - nu), alpha on the default (long) window and nu above each group's
    KS-chosen cutoff, over initial conditions with 0.4 <= E <= 0.67, a fitted nu in the relation's domain
    1 < nu < 2 and a power-law tail not ruled out (goodness-of-fit p >= 0.1); median with 95% bootstrap
    interval, in the lower half of that range (0.4 <= E < 0.5, "near the loss of integrability") and in
    all of it.  Criterion for the lower half: |median residual| <= 0.15."""
    paper = "alpha = 3 - nu (1 < nu < 2) near the loss of integrability (0.4 < E < 0.5 here)"
    crit = "|median of alpha - (3 - nu)| <= 0.15"
    if summary.empty or "nu" not in summary:
        return [Claim("Levy walk", paper, "no bout exponents in the runs", crit, NO_DATA, source)]
    energy = summary.energy.round(6)
    inside = summary[(energy >= 0.4) & (energy <= 0.67)].dropna(subset=["nu", "alpha"])
    plausible = inside.nu_gof_p >= GOF_REJECT if "nu_gof_p" in inside else pd.Series(True, index=inside.index)
    sel = inside[plausible & (inside.nu > 1) & (inside.nu < 2)]
    tails_note = (f"; of {len(inside)} fitted tails {int((~plausible).sum())} ruled out (p < {GOF_REJECT:g}), "
                  f"{int(((inside.nu <= 1) | (inside.nu >= 2))[plausible].sum())} with nu outside (1, 2); median cutoff "
                  f"t_min {np.nanmedian(inside.nu_t_min):.3g}" if "nu_t_min" in inside else "")
    if "nu_lr_lognormal" in inside:
        favour = inside[inside.nu_lr_p < 0.1]
        tails_note += (f"; log-normal preferred (R < 0, p < 0.1) for {int((favour.nu_lr_lognormal < 0).sum())}, "
                       f"power law for {int((favour.nu_lr_lognormal > 0).sum())}")
    resid = sel.alpha - (3 - sel.nu)
    low = resid[sel.energy < 0.5]
    med, lo, hi = _median_ci(low)
    out = [Claim("Levy walk", paper, (f"median residual {_fmt(med, lo, hi)} over {len(low)} initial conditions; "
                 f"median nu there {np.median(sel.nu[sel.energy < 0.5]):.3g}" if len(low) else "none in range") + tails_note,
                 crit, _verdict(np.isfinite(med) and abs(med) <= 0.15) if len(low) else NO_DATA, source)]
    m_all, lo_all, hi_all = _median_ci(resid)
    upper = sel[sel.energy >= 0.5]
    nu_trend = np.corrcoef(sel.energy, sel.nu)[0, 1] if len(sel) > 2 else np.nan
    departs = np.corrcoef(sel.energy, resid.abs())[0, 1] if len(sel) > 2 else np.nan
    out.append(Claim("Levy walk", "as E grows nu increases away from 1 and alpha departs from 3 - nu",
                     f"residual over 0.4-0.67: median {_fmt(m_all, lo_all, hi_all)} ({len(sel)} initial conditions); "
                     f"median nu {np.median(sel.nu[sel.energy < 0.5]) if len(low) else np.nan:.3g} (E < 0.5) -> "
                     f"{np.median(upper.nu) if len(upper) else np.nan:.3g} (E >= 0.5); corr(E, nu) = {nu_trend:.2f}, "
                     f"corr(E, |residual|) = {departs:.2f}", "corr(E, nu) > 0 and corr(E, |residual|) > 0",
                     _verdict(np.isfinite(nu_trend) and nu_trend > 0 and departs > 0), source))
    return out


# ----------------------------------------------------------------------------- spectra (Fig. 2)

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
                         _verdict(abs(peak / OMEGA_DEGENERATE - 1) <= tol), source))
        if e_paper == 0.62:
            omega, p_theta, _ = spectra(one.theta.to_numpy(), float(np.median(np.diff(one.time.to_numpy()))))
            bands = f"; next decade {spectral_slope(omega, p_theta, hi, 10 * hi):.3g}, 0.01-0.3: " \
                    f"{spectral_slope(omega, p_theta, 0.01, 0.3):.3g}"
            levy = (f"; a Levy walk with this run's alpha = {one.alpha.iloc[0]:.3g} has -(1 + alpha) = "
                    f"{-1 - one.alpha.iloc[0]:.3g}" if "alpha" in one and np.isfinite(one.alpha.iloc[0]) else "")
            out.append(Claim("spectra", "E = 0.62: the theta spectrum has an omega^-2 slope (Brownian motion)",
                             f"slope {slope:.3g} over the lowest decade resolved, {lo:.2g} < omega < {hi:.2g}{bands}{levy}",
                             "within 0.3 of -2", _verdict(abs(slope + 2) <= 0.3), source))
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
    return Claim("beat", paper, ours, crit, _verdict(beats), source)


# ----------------------------------------------------------------------------- moments at alpha = 1 (SI)

ZETA_ENERGIES = (0.9, 1.3)
ZETA_DEPARTS = 0.1
"""A slope of zeta(q) departs from the uncorrelated walk's 1/2 when it differs by more than this: twice
the window systematic of alpha (= zeta(2)) in the diffusive regime."""


def diffusive_moments_claim(summary: pd.DataFrame, source: str = "") -> Claim:
    """SI (fractional moments) and main text: even where alpha = 1 "the deviation of higher order moments
    of the angular displacement from the expected linear relation of an uncorrelated random walk"
    remains: zeta(q) is not q/2 at high q.

    Ours: the bilinear fit of zeta(q) (slope below and above its break q_c) of every diffusive group
    (|alpha - 1| <= 0.1) at E = 0.9 and E = 1.3.  Criterion, written before the run: at both energies at
    least 2 diffusive groups, every one with its high-q slope above 1/2 + ZETA_DEPARTS (strong anomalous
    diffusion: the large displacements grow faster than the walk's), and their median low-q slope within
    ZETA_DEPARTS of 1/2 (the walk's scaling for the typical displacement)."""
    paper = "alpha = 1 yet zeta(q) departs from q/2 at high q (SI fractional moments)"
    crit = (f"at E = {ZETA_ENERGIES[0]} and {ZETA_ENERGIES[1]}: >= 2 diffusive groups, each with high-q slope > "
            f"{0.5 + ZETA_DEPARTS:g}, median low-q slope within {ZETA_DEPARTS:g} of 0.5")
    need = {"energy", "alpha", "zeta_slope_low", "zeta_slope_high", "zeta_q_c"}
    if summary.empty or not need <= set(summary.columns):
        return Claim("moments at alpha = 1", paper, "no fractional moments", crit, NO_DATA, source)
    key = summary["energy_target"] if "energy_target" in summary else summary["energy"]
    parts, ok = [], True
    for e in ZETA_ENERGIES:
        at = summary[np.isclose(key, e, atol=0.026) & ((summary.alpha - 1).abs() <= DIFFUSIVE_WITHIN)]
        if len(at) < 2:
            parts.append(f"E = {e}: {len(at)} diffusive group(s)")
            ok = False
            continue
        high, low = at.zeta_slope_high.to_numpy(), at.zeta_slope_low.to_numpy()
        ok &= bool(np.all(high > 0.5 + ZETA_DEPARTS) and abs(np.median(low) - 0.5) <= ZETA_DEPARTS)
        parts.append(f"E = {e}: {len(at)} diffusive groups, high-q slopes {', '.join(f'{x:.2f}' for x in np.sort(high))} "
                     f"(zeta(6) = {', '.join(f'{x:.2f}' for x in np.sort(at['zeta_6']))} against 3), median low-q slope "
                     f"{np.median(low):.2f}, median q_c {np.median(at.zeta_q_c):.2f}")
    return Claim("moments at alpha = 1", paper, "; ".join(parts), crit, _verdict(ok), source)


# ----------------------------------------------------------------------------- the sections' named features (SI)

STICK_BELOW, STICK_NEAR, STICK_SHARE = 0.1, 0.05, 0.9
TRAP_BOX = (0.15, 0.35, np.pi - 0.5, np.pi + 0.5)
"""(J1/J2 low, high, psi1 low, high) around the fixed point (0.25, pi)."""
TRAP_SHARE, TRAP_DENSITY = 0.5, 2.0


def _share_below(points: pd.DataFrame, below: float) -> pd.Series:
    return points.assign(low=points.J1_over_J2 < below).groupby("trajectory").low.mean()


def section_feature_claims(points: pd.DataFrame, source: str = "") -> list[Claim]:
    """SI Poincare caption: (a) at E = 0.0075 "the trajectory sticks to J1/J2 = 0"; (b) at E = 0.2193 "the
    J1/J2 = 0 line no longer traps trajectories"; (d) at E = 0.5605 "the J1/J2 = 0.25, psi1 = pi fixed
    point still traps trajectories".

    Ours, on the crossings of the random energy-shell states of paper_poincare (criteria written before the
    run): sticking = some trajectory that comes within STICK_NEAR of J1/J2 = 0 keeps at least STICK_SHARE of
    its crossings below STICK_BELOW; released = no trajectory does; trapped = some trajectory keeps at least
    TRAP_SHARE of its crossings in TRAP_BOX and the crossing density there is at least TRAP_DENSITY times
    the section's mean (over J1/J2 in [0, 1], psi1 in [0, 2 pi])."""
    out = []
    def at(e):
        if points.empty:
            return None
        es = points.energy.round(4).unique()
        near = min(es, key=lambda x: abs(x - e))
        return points[points.energy.round(4) == near] if abs(near - e) < 1e-3 else None

    for e, sticks in ((0.0075, True), (0.2193, False)):
        crit = (f"{'some' if sticks else 'no'} trajectory reaching J1/J2 < {STICK_NEAR:g} keeps >= {STICK_SHARE:.0%} "
                f"of its crossings below {STICK_BELOW:g}")
        paper = (f"E = {e}: " + ("the trajectory sticks to J1/J2 = 0" if sticks else "the J1/J2 = 0 line no longer traps"))
        pts = at(e)
        if pts is None or pts.empty:
            out.append(Claim("section features", paper, f"no crossings at E = {e}", crit, NO_DATA, source))
            continue
        near = pts.groupby("trajectory").J1_over_J2.min() < STICK_NEAR
        share = _share_below(pts, STICK_BELOW)[near]
        stuck = int((share >= STICK_SHARE).sum())
        out.append(Claim("section features", paper,
                         f"{int(near.sum())} of {pts.trajectory.nunique()} trajectories reach J1/J2 < {STICK_NEAR:g}; {stuck} "
                         f"keep >= {STICK_SHARE:.0%} of their crossings below {STICK_BELOW:g} (shares "
                         f"{', '.join(f'{x:.2f}' for x in np.sort(share.to_numpy())[::-1][:5])}"
                         f"{', ...' if len(share) > 5 else ''})", crit, _verdict((stuck > 0) == sticks), source))
    crit = (f"a trajectory with >= {TRAP_SHARE:.0%} of its crossings in J1/J2 in [{TRAP_BOX[0]}, {TRAP_BOX[1]}], "
            f"psi1 in pi -+ 0.5, and a crossing density there >= {TRAP_DENSITY:g} x the mean")
    paper = "E = 0.5605: the fixed point (J1/J2, psi1) = (0.25, pi) still traps trajectories"
    pts = at(0.5605)
    if pts is None or pts.empty:
        out.append(Claim("section features", paper, "no crossings at E = 0.5605", crit, NO_DATA, source))
        return out
    inside = ((pts.J1_over_J2 >= TRAP_BOX[0]) & (pts.J1_over_J2 <= TRAP_BOX[1]) & (pts.psi1 >= TRAP_BOX[2])
              & (pts.psi1 <= TRAP_BOX[3]))
    share = inside.groupby(pts.trajectory).mean()
    area = (TRAP_BOX[1] - TRAP_BOX[0]) * (TRAP_BOX[3] - TRAP_BOX[2]) / (2 * np.pi)
    density = float(inside.mean() / area)
    trapped = int((share >= TRAP_SHARE).sum())
    out.append(Claim("section features", paper,
                     f"{trapped} of {len(share)} trajectories keep >= {TRAP_SHARE:.0%} of their crossings in the box "
                     f"(largest share {share.max():.2f}); crossing density in the box {density:.2f} x the mean",
                     crit, _verdict(trapped > 0 and density >= TRAP_DENSITY), source))
    return out


def _setting(m: Manifest) -> tuple[str, float, str]:
    """(integrator, dt, precision) of a run."""
    return m.integrator, float(m.dt if m.dt is not None else np.nan), m.precision


REFERENCE_SETTING = ("euler", 0.01, "f64")
"""The paper's integration settings: the reference of the robustness claims."""


def reference_and_variants(runs: list, nonempty: bool = False) -> tuple[list, list]:
    """The runs (tuples whose second item is the Manifest and third a table) with the paper's settings,
    and the others; with ``nonempty`` only those whose table has rows."""
    runs = [r for r in runs if len(r[2])] if nonempty else runs
    return ([r for r in runs if _setting(r[1]) == REFERENCE_SETTING],
            [r for r in runs if _setting(r[1]) != REFERENCE_SETTING])


PEAK_AGREE, SLOPE_AGREE, SPEED_AGREE = 0.02, 0.3, 0.1
"""Tolerances of the robustness claims beyond alpha: the velocity peak within 2% (relative), the
lowest-decade slope within 0.3 (the spectral-slope claim's tolerance), the median bout speed within 10%
(relative), each for the replica means of a group, unless their 95% intervals overlap."""
MIN_SPEED_BOUTS = 5
"""Completed bouts a kept series needs for its median bout speed to count."""
MIN_REPLICAS = 3
"""Kept replicas a group needs in both runs for its features to be compared."""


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


def _features_agree(pairs: pd.DataFrame, tolerance: float, relative: bool) -> pd.Series:
    """Per paired group (engine.comparison.paired on replica_features): the 95% intervals overlap, or the
    means differ by at most ``tolerance`` (relative to the reference's where ``relative``)."""
    scale = pairs.alpha_a.abs() if relative else 1.0
    return pairs.overlap | (pairs.d_alpha.abs() <= tolerance * scale)


def feature_robustness_claims(runs: list[tuple[str, Manifest, pd.DataFrame]]) -> list[Claim]:
    """SI Methods: the spectra and the bout speeds do not depend on dt, integrator or precision.

    ``runs``: (reference, manifest, replica_features) of paper_robustness runs, each keeping the series
    of several replicas per group.  Ours: each run's features paired group by group with the reference
    run's (euler, dt 0.01, f64).  Criteria (revised
    before this rerun, docs/REPRODUCTION.md; the first compared one trajectory per group): for every
    variant and every group with MIN_REPLICAS replicas in both, (spectra) the mean velocity peak within
    PEAK_AGREE (relative) and the mean lowest-decade slope within SLOPE_AGREE, each unless the 95%
    intervals overlap; (bout speeds) the mean of the replicas' median bout speeds within SPEED_AGREE
    (relative) unless the intervals overlap."""
    spectra_paper = "the spectra do not depend on dt, integrator or precision (SI Methods)"
    speed_paper = "the bout speeds do not depend on dt, integrator or precision (SI Methods)"
    crit_s = (f"every group (>= {MIN_REPLICAS} replicas): replica-mean velocity peak within {PEAK_AGREE:.0%} and "
              f"lowest-decade slope within {SLOPE_AGREE:g} of the reference, or their 95% intervals overlap")
    crit_b = (f"every group (>= {MIN_REPLICAS} replicas with >= {MIN_SPEED_BOUTS} bouts): replica-mean median bout "
              f"speed within {SPEED_AGREE:.0%} of the reference, or the 95% intervals overlap")
    ref, variants = reference_and_variants(runs, nonempty=True)
    if not ref or not variants:
        return [Claim("robustness of spectra", spectra_paper, f"{len(runs)} run(s) with series", crit_s, NO_DATA),
                Claim("robustness of bout speeds", speed_paper, f"{len(runs)} run(s) with series", crit_b, NO_DATA)]
    base = ref[-1][2]
    spectra_parts, speed_parts, spectra_ok, speed_ok, n_spectra, n_speed = [], [], True, True, 0, 0
    for _, manifest, mine in variants:
        integrator, dt, precision = _setting(manifest)
        name = f"{integrator} dt={dt:g} {precision}"
        peak, slope, speed = (comparison.paired(base, mine, c).dropna(subset=["lo_a", "lo_b"])
                              for c in ("peak", "slope", "speed"))
        ok_peak, ok_slope = _features_agree(peak, PEAK_AGREE, True), _features_agree(slope, SLOPE_AGREE, False)
        ok_speed = _features_agree(speed, SPEED_AGREE, True)
        spectra_ok &= bool(ok_peak.all() and ok_slope.all())
        speed_ok &= bool(ok_speed.all())
        n_spectra, n_speed = n_spectra + len(peak), n_speed + len(speed)
        largest = lambda p: (p.d_alpha / p.alpha_a).abs().max() if len(p) else np.nan  # noqa: E731
        spectra_parts.append(f"{name}: {int(ok_peak.sum())}/{len(peak)} peaks agree (max shift {largest(peak):.1%}), "
                             f"{int(ok_slope.sum())}/{len(slope)} slopes (max change "
                             f"{slope.d_alpha.abs().max() if len(slope) else np.nan:.3g})")
        speed_parts.append(f"{name}: {int(ok_speed.sum())}/{len(speed)} groups agree (max change {largest(speed):.1%})")
    source = ", ".join([ref[-1][0]] + [v[0] for v in variants])
    return [Claim("robustness of spectra", spectra_paper, "; ".join(spectra_parts), crit_s,
                  _verdict(spectra_ok) if n_spectra else NO_DATA, source),
            Claim("robustness of bout speeds", speed_paper, "; ".join(speed_parts), crit_b,
                  _verdict(speed_ok) if n_speed else NO_DATA, source)]


# ----------------------------------------------------------------------------- islands among random states (main text)

ISLAND_ENERGY, ISLAND_WITHIN = 0.7, 0.05
SPREAD, SPREAD_SHARE = 0.15, 0.5
"""Energy predicts alpha "for most initial conditions" when more than SPREAD_SHARE of the rotating samples
at an energy lie within SPREAD of that energy's median alpha (SPREAD: the tolerance of the Levy-walk
claim)."""


def random_island_claims(table: pd.DataFrame, source: str = "") -> list[Claim]:
    """Main text (Fig. alpha&D): "a random initial condition at E = 0.7 ... alpha = 2", the outliers of the
    figure sit in regular islands, yet "for most initial conditions the energy suffices" to predict alpha.

    Ours, on the atlas (engine.atlas.classified microcanonical samples; criteria written before the
    report evaluated them): (a) at least one sample within ISLAND_WITHIN of E = 0.7 whose ballistic class
    is resolved (its interval widened by alpha_sys stays above 1.9); (b) at every atlas energy more than
    SPREAD_SHARE of the rotating samples lie within SPREAD of the energy's median alpha."""
    out = []
    paper = "a random initial condition near E = 0.7 has alpha = 2 (a regular island)"
    crit = f"a sample with |E - {ISLAND_ENERGY}| <= {ISLAND_WITHIN} resolved ballistic (alpha - alpha_sys interval above 1.9)"
    if table.empty or "regime" not in table:
        return [Claim("islands", paper, "no atlas run", crit, NO_DATA, source),
                Claim("islands", "for most initial conditions the energy suffices to predict alpha", "no atlas run", "",
                      NO_DATA, source)]
    near = table[(table.shell_energy - ISLAND_ENERGY).abs() <= ISLAND_WITHIN + 1e-9]  # 0.75 - 0.7 is 0.05 + 1e-17
    hits = near[(near.regime == "ballistic") & near.resolved]
    regular = int(hits.regular.sum()) if "regular" in hits else 0
    out.append(Claim("islands", paper, f"{len(hits)} of {len(near)} samples at E = {', '.join(f'{e:g}' for e in sorted(near.shell_energy.unique()))} "
                     f"are resolved ballistic ({regular} of them regular by lambda)"
                     + (f"; their alpha: {', '.join(f'{a:.3f}' for a in np.sort(hits.alpha.to_numpy())[:6])}" if len(hits) else
                        f"; the largest alpha there: {near.alpha.max():.3f}"), crit, _verdict(len(hits) > 0), source))
    rotating = table[(table.regime != "non-rotating") & table.alpha.notna()]
    share = rotating.groupby("shell_energy").alpha.apply(lambda a: float(((a - a.median()).abs() <= SPREAD).mean()))
    worst = share.idxmin() if len(share) else np.nan
    out.append(Claim("islands", "for most initial conditions the energy suffices to predict alpha (main text)",
                     f"share of samples within {SPREAD:g} of their energy's median alpha: lowest {share.min():.2f} at "
                     f"E = {worst:g}, median over energies {share.median():.2f}; below {SPREAD_SHARE:g} at "
                     f"{', '.join(f'{e:g}' for e in share[share <= SPREAD_SHARE].index) or 'no energy'}",
                     f"at every energy more than {SPREAD_SHARE:.0%} of the rotating samples within {SPREAD:g} of the median",
                     _verdict(len(share) > 0 and bool((share > SPREAD_SHARE).all())), source))
    return out


# ----------------------------------------------------------------------------- robustness beyond alpha (SI Methods)

def with_tail(summary: pd.DataFrame) -> pd.DataFrame:
    """The groups whose nu was fitted on at least MIN_TAIL bouts above the cutoff."""
    return summary[summary.n_bouts_tail >= MIN_TAIL] if "n_bouts_tail" in summary else summary.iloc[:0]


def nu_robustness_claim(runs: list[tuple[str, Manifest, pd.DataFrame]]) -> Claim:
    """SI Methods: "the PDF of bout durations ... do(es) not depend on dt, integrator or precision".

    Ours: the tail exponent nu of every group that has at least MIN_TAIL bouts above its cutoff in both the
    reference run (euler, dt 0.01, f64) and a variant, compared as alpha is (engine.comparison.paired on
    nu and its 95% interval).  Criterion, written before the run: every such group's intervals overlap, or
    |d nu| <= 0.02; at least 3 groups compared."""
    paper = "the bout PDF (nu) does not depend on dt, integrator or precision (SI Methods)"
    crit = f"every group with >= {MIN_TAIL} tail bouts in both: the 95% nu intervals overlap (or |d nu| <= 0.02); >= 3 groups"

    ref, variants = reference_and_variants(runs)
    if not ref or not variants or "nu" not in ref[-1][2]:
        return Claim("robustness of nu", paper, f"{len(runs)} run(s) with bouts", crit, NO_DATA)

    parts, ok, total = [], True, 0
    for name, manifest, summary in variants:
        if "nu" not in summary:
            parts.append(f"{name}: no bouts")
            continue
        pairs = comparison.paired(with_tail(ref[-1][2]), with_tail(summary), "nu")
        total += len(pairs)
        ok &= bool(pairs.consistent.all())
        integrator, dt, precision = _setting(manifest)
        parts.append(f"{integrator} dt={dt:g} {precision}: {int(pairs.consistent.sum())}/{len(pairs)} agree, max |d nu| "
                     f"{np.nanmax(pairs.d_alpha.abs()) if len(pairs) else np.nan:.3g}")
    return Claim("robustness of nu", paper, "; ".join(parts), crit, _verdict(ok and total >= 3),
                 ", ".join([ref[-1][0]] + [v[0] for v in variants]))


# ----------------------------------------------------------------------------- low energy

def constvel_table(summary: pd.DataFrame, trajectories: pd.DataFrame, duration: float) -> pd.DataFrame:
    """Per group: the measured mean rotation rate theta1(T)/T (mean over replicas) beside eq. constVel,
    (1/16) sqrt(3/2) A1 A2 sin(phi1 - phi2) with the shape-mode amplitudes and phases of the group.
    ``error`` is (measured - predicted) / ((1/16) sqrt(3/2) A1 A2), the error relative to the rate scale."""
    ok = trajectories[trajectories.status == 0]
    rate = (ok.groupby("group").theta_final.mean() / duration).rename("measured")
    df = summary.set_index("group").join(rate)
    scale = CONSTVEL * df.amplitude_1 * df.amplitude_2
    df["predicted"] = scale * np.sin(df.phase_1 - df.phase_2)
    df["error"] = (df.measured - df.predicted) / scale
    return df.reset_index()


def constvel_claim(table: pd.DataFrame, source: str = "") -> Claim:
    """eq. constVel holds at low energy.  Criterion: every group's error within 5% of the rate scale
    (1/16) sqrt(3/2) A1 A2 (the next order in the amplitudes is a few per cent at A ~ 0.1)."""
    paper = "theta1 turns at (1/16) sqrt(3/2) A1 A2 sin(phi1 - phi2) (eq. constVel)"
    if table.empty:
        return Claim("low energy", paper, "no low-energy run", "", NO_DATA, source)
    worst = table.loc[table.error.abs().idxmax()]
    by_ratio = table.error.abs().groupby((table.amplitude_2 / table.amplitude_1).round(3)).max()
    return Claim("low energy", paper,
                 f"{len(table)} initial conditions: rms error {np.sqrt(np.mean(table.error**2)):.2%}, largest "
                 f"{worst.error:+.2%} at A2/A1 = {worst.amplitude_2 / worst.amplitude_1:.3g}, "
                 f"phi1 - phi2 = {np.mod(worst.phase_1 - worst.phase_2, 2 * np.pi):.3g}; largest |error| by A2/A1: "
                 + ", ".join(f"{r:g}: {e:.1%}" for r, e in by_ratio.items()),
                 "every |error| <= 5% of (1/16) sqrt(3/2) A1 A2", _verdict(table.error.abs().max() <= 0.05), source)


FIXED_POINTS = ((1.0, np.pi / 2, 0.5, np.pi / 2), (1.0, 3 * np.pi / 2, 0.5, 3 * np.pi / 2),
                (np.sqrt(3), np.pi, 0.25, np.pi), (0.1, np.pi, 1.0, np.pi))
"""(A2/A1, phi1 - phi2) of the initial condition, and the predicted fixed point (J1/J2, psi1)."""


def fixed_point_claims(summary: pd.DataFrame, poincare: pd.DataFrame, source: str = "") -> list[Claim]:
    """SI: fixed points of the sections at J1/J2 = 0.5, psi1 = pi/2 or 3 pi/2 (steady rotation) and at
    psi1 = pi with J1/J2 = 1 or 0.25 (no mean rotation).

    Ours: initial conditions placed on each predicted point (shape modes with A2/A1 = 1, sqrt 3 or 0.1
    and the matching phase difference, studies/paper_low_energy.toml); the largest distance of their
    crossings from it.  Criterion: J1/J2 within 0.05 and psi1 within 0.2 rad for every crossing.  At
    J1/J2 -> 1 the angle psi1 is undefined (the second degenerate action vanishes), so that point is
    judged on J1/J2 alone."""
    out = []
    crit = "every crossing within 0.05 in J1/J2 and 0.2 rad in psi1"
    for ratio, phase, j_pred, psi_pred in FIXED_POINTS:
        paper = f"fixed point J1/J2 = {j_pred:g}, psi1 = {psi_pred / np.pi:g} pi"
        if summary.empty or poincare.empty or "amplitude_ratio" not in summary:
            out.append(Claim("sections", paper, "no section run with these initial conditions", crit, NO_DATA, source))
            continue
        dphase = np.angle(np.exp(1j * (summary.phase_1 - summary.phase_2 - phase)))
        groups = summary.group[np.isclose(summary.amplitude_ratio, ratio, rtol=1e-3) & (np.abs(dphase) < 1e-6)]
        pts = poincare[poincare.group.isin(groups)]
        if pts.empty:
            out.append(Claim("sections", paper, "no crossings for this initial condition", crit, NO_DATA, source))
            continue
        dj = float((pts.J1_over_J2 - j_pred).abs().max())
        dpsi = float(np.abs(np.angle(np.exp(1j * (pts.psi1 - psi_pred)))).max())
        judged_on_psi = j_pred < 1
        ok = dj <= 0.05 and (dpsi <= 0.2 or not judged_on_psi)
        ours = f"{len(pts)} crossings: max |d(J1/J2)| = {dj:.3g}" + \
               (f", max |d psi1| = {dpsi:.3g} rad" if judged_on_psi else " (psi1 undefined at J1/J2 = 1)")
        out.append(Claim("sections", paper, ours, crit, _verdict(ok), source))
    return out


def section_order_claim(poincare: pd.DataFrame, source: str = "") -> Claim:
    """SI sections: regular (invariant curves, one rotation sense) at E = 0.0075, chaotic at E = 1.

    Ours: per energy, the fraction of trajectories whose crossings all keep one rotation sense (psi1 in
    (0, pi) or in (pi, 2 pi)).  Criterion: >= 0.9 at the lowest energy, <= 0.3 at the highest."""
    paper = "sections regular at E = 0.0075, chaotic by E = 1 (islands shrink fast with E)"
    crit = "one-sense fraction >= 0.9 at the lowest E and <= 0.3 at the highest"
    if poincare.empty:
        return Claim("sections", paper, "no poincare table", crit, NO_DATA, source)
    upper = (poincare.psi1 > np.pi).groupby(poincare.trajectory)
    one_sense = (upper.all() | ~upper.any()).rename("one_sense")
    energy = poincare.groupby("trajectory").energy.first()
    frac = one_sense.groupby(energy.round(4)).mean().sort_index()
    ours = ", ".join(f"E = {e:g}: {f:.2f}" for e, f in frac.items())
    return Claim("sections", paper, "one-sense fraction " + ours, crit,
                 _verdict(frac.iloc[0] >= 0.9 and frac.iloc[-1] <= 0.3), source)


# ----------------------------------------------------------------------------- robustness

def robustness_claim(runs: list[tuple[str, Manifest, pd.DataFrame]]) -> Claim:
    """SI Methods: the MSD is invariant to the time step, the integrator and the precision.

    ``runs``: (reference, manifest, summary) of runs of one study that differ only in [integrate].  The
    reference is the run with the paper's settings (euler, dt = 0.01, f64).  Ours: for every other run and
    group, the alpha difference to the reference and whether their 95% intervals, each widened by its
    alpha_sys (:func:`combined`), overlap.  Criterion: for every group the two widened intervals overlap,
    or |d alpha| <= 0.02 (the paper quotes alpha to two decimals; a regular orbit's replicas are nearly
    identical, so its bootstrap interval is far narrower than that)."""
    paper = "alpha and D do not depend on dt, integrator or precision (SI Methods)"
    crit = f"every group: the 95% alpha intervals +- alpha_sys overlap, or |d alpha| <= {comparison.TIE:g}"

    ref, variants = reference_and_variants(runs)
    if not ref or not variants:
        return Claim("robustness", paper, f"{len(runs)} run(s): need the reference (euler, dt 0.01, f64) and at "
                     "least one variant (threebody run ... --set integrate.dt=0.005 etc.)", crit, NO_DATA)
    parts, ok = [], True
    for name, manifest, summary in variants:
        pairs = comparison.paired(ref[-1][2], summary)
        ok &= bool(pairs.consistent.all()) and len(pairs) == len(ref[-1][2]) == len(summary)
        integrator, dt, precision = _setting(manifest)
        parts.append(f"{integrator} dt={dt:g} {precision}: max |d alpha| {np.nanmax(pairs.d_alpha.abs()):.3g}, "
                     f"{int(pairs.overlap.sum())}/{len(pairs)} overlap")
    return Claim("robustness", paper, "; ".join(parts), crit, _verdict(ok),
                 ", ".join([ref[-1][0]] + [v[0] for v in variants]))


REFERENCE_SEGMENT = 5000.0


def segment(m: Manifest) -> float:
    """The MSD segment length d a run used (NaN without the segment estimator)."""
    return float(((m.study or {}).get("observe", {}).get("msd") or {}).get("segment", np.nan))


def segment_claim(runs: list[tuple[str, Manifest, pd.DataFrame]]) -> Claim:
    """SI (Calculating the MSD): the MSD exponent is robust to the segment length d for 1 << d << T.

    ``runs``: (reference, manifest, summary) of runs of paper_segment_scan that differ in
    observe.msd.segment only (the fit window follows d: [d/20, d/2]).  Ours: every group's alpha at each d
    against the d = 5000 run, as the robustness claim compares integrators (engine.comparison.paired).
    Criterion, written before the run: every group at every d agrees with d = 5000 (widened intervals
    overlap, or |d alpha| <= 0.02)."""
    paper = "alpha is robust to the segment length d for 1 << d << T (SI)"
    crit = f"every group at every d: the 95% alpha intervals +- alpha_sys overlap those at d = {REFERENCE_SEGMENT:g}"
    ref = [r for r in runs if segment(r[1]) == REFERENCE_SEGMENT]
    variants = sorted((r for r in runs if segment(r[1]) != REFERENCE_SEGMENT), key=lambda r: segment(r[1]))
    if not ref or not variants:
        return Claim("segment length", paper, f"{len(runs)} run(s): need d = {REFERENCE_SEGMENT:g} and another d", crit,
                     NO_DATA)
    parts, ok = [], True
    for name, manifest, summary in variants:
        pairs = comparison.paired(ref[-1][2], summary)
        ok &= bool(pairs.consistent.all()) and len(pairs) == len(ref[-1][2])
        worst = pairs.loc[pairs.d_alpha.abs().idxmax()]
        parts.append(f"d = {segment(manifest):g}: {int(pairs.consistent.sum())}/{len(pairs)} agree, max |d alpha| "
                     f"{abs(worst.d_alpha):.3g} at E = {worst.energy:.3g}")
    return Claim("segment length", paper, "; ".join(parts), crit, _verdict(ok),
                 ", ".join([ref[-1][0]] + [v[0] for v in variants]))


# ----------------------------------------------------------------------------- zero rest length (main text)

def zero_rest_length_claim(summary: pd.DataFrame, trajectories: pd.DataFrame, duration: float,
                           source: str = "") -> Claim:
    """Main text: the harmonic system is contrasted with springs of zero rest length, which is integrable
    and has no random walk.  There each mass-weighted Jacobi vector is an isotropic oscillator keeping
    its own angular momentum, so theta1 turns steadily: alpha = 2 at every energy (docs/physics.md).

    Ours: per energy of paper_zero_rest_length, the fitted samples' alpha and Lyapunov exponent.
    Criterion (written after a first look at the run's alphas, which were all 2.000): at every energy
    every fitted sample is ballistic (alpha >= 1.9) and at least 90% are regular (lambda below
    engine.regimes.regular_bound); trajectories excluded as undersampled (r12 passing so near 0 that
    theta1 turns by more than pi/2 between samples) are counted beside it."""
    from engine.regimes import regular_bound

    paper = "zero rest length is integrable: no random walk (alpha = 2, no chaos) at any energy (main text)"
    crit = "every energy: all fitted samples alpha >= 1.9, >= 90% regular by lambda"
    if summary.empty or "alpha" not in summary:
        return Claim("zero rest length", paper, "no paper_zero_rest_length run", crit, NO_DATA, source)
    bound = regular_bound(duration)
    parts, ok = [], True
    excluded = trajectories[trajectories.status != 0].groupby(trajectories.energy.round(6)).size() if len(trajectories) else {}
    for e, g in summary.groupby(summary.energy.round(6)):
        fitted = g.dropna(subset=["alpha"])
        regular = (fitted.lyapunov < bound).mean() if "lyapunov" in fitted and len(fitted) else np.nan
        ok &= len(fitted) > 0 and bool((fitted.alpha >= BALLISTIC_FROM).all()) and regular >= 0.9
        parts.append(f"E = {e:g}: {len(fitted)} fitted, alpha {fitted.alpha.min():.3f}-{fitted.alpha.max():.3f}, "
                     f"{regular:.0%} regular, {int(excluded.get(e, 0))} undersampled")
    return Claim("zero rest length", paper, "; ".join(parts), crit, _verdict(ok), source)


STROBE_AGREE = 0.1
"""Two alphas of one trajectory agree within the diffusive band's half-width."""


def strobed_alphas(series: pd.DataFrame, params=None, window=(250.0, 2500.0)) -> pd.DataFrame:
    """Per kept trajectory: alpha of the whole theta1 series, alpha of theta1 held at its last value in the
    unreflected orientation (w3 > 0, from the stored positions), and the share of strobes unreflected
    (engine.analysis.series_alpha over ``window``, the default fit window of d = 5000)."""
    from engine import model

    rows = []
    params = params or model.Parameters()
    for traj, one in series.groupby("trajectory"):
        one = one.sort_values("time")
        q = one[["x1", "y1", "x2", "y2", "x3", "y3"]].to_numpy().reshape(-1, 3, 2)
        w3 = model.shape_coordinates(params, q)[:, 2]
        dt = float(np.median(np.diff(one.time.to_numpy())))
        theta = one.theta.to_numpy()
        held = held_where(theta, w3 > 0)
        held = held[np.isfinite(held)]
        rows.append({"trajectory": traj, "group": int(one.group.iloc[0]), "energy": float(one.energy.iloc[0])
                     if "energy" in one else np.nan, "alpha": series_alpha(theta, dt, window),
                     "alpha_strobed": series_alpha(held, dt, window), "unreflected": float((w3 > 0).mean())})
    return pd.DataFrame(rows)


def strobe_claim(table: pd.DataFrame, source: str = "") -> Claim:
    """Main text: strobing theta1 only when the triangle is near its unreflected orientation gives the same
    MSD exponent (so reflections do not make the random walk).  Ours: strobed_alphas on the kept series of
    paper_reflection_strobe (E = 1.0 and 1.5, where reflections are frequent).  Criterion, written before
    the run: for every trajectory the two alphas differ by at most STROBE_AGREE, and the trajectories do
    reflect (the unreflected share is below 0.9)."""
    paper = "strobing theta1 only near the unreflected orientation gives the same MSD exponent (main text)"
    crit = f"every trajectory: |alpha(strobed) - alpha(all)| <= {STROBE_AGREE:g}, and unreflected share < 0.9"
    if table.empty:
        return Claim("reflections", paper, "no paper_reflection_strobe series", crit, NO_DATA, source)
    d = (table.alpha_strobed - table.alpha).abs()
    ok = bool((d <= STROBE_AGREE).all() and (table.unreflected < 0.9).all())
    return Claim("reflections", paper, "; ".join(
        f"E = {e:g}: alpha {r.alpha:.3f} -> {r.alpha_strobed:.3f} strobed ({r.unreflected:.0%} of the time unreflected)"
        for e, r in zip(table.energy, table.itertuples())), crit, _verdict(ok), source)


# ----------------------------------------------------------------------------- high energy (beyond the paper)

MIN_FITTED = 5
"""Fitted samples an energy needs before its median alpha is judged."""


def reversal_rates(summary: pd.DataFrame, duration: float) -> pd.Series:
    """Per energy: completed bouts (reversals of theta1's direction) per unit time per trajectory, from
    the bouts observer's counts (summary ``n_bouts`` over ``n_trajectories`` x ``duration``)."""
    if "n_bouts" not in summary or not duration:
        return pd.Series(dtype=float)
    by = summary.groupby(summary.energy.round(6))
    return by.n_bouts.sum() / (by.n_trajectories.sum() * duration)


def high_energy_claims(summary: pd.DataFrame, trajectories: pd.DataFrame, source: str = "",
                       duration: float | None = None) -> list[Claim]:
    """Beyond the paper: it expects the system to approach the zero-rest-length (integrable) behaviour at
    "extremely high energy" without exploring it.  Ours, per energy of studies/high_energy.toml (1.5 to 1e4,
    collisions allowed).  Criteria, written before the run: at the highest energy (a) the median Lyapunov
    exponent is at most a third of the scan's largest median, and (b) the median alpha is at least 1.9
    (zero rest length: 2).  Revisions after the first outcome (docs/REPRODUCTION.md): lambda is read from
    every trajectory (the trajectories table), not only the fitted ones, since the exclusions are of theta1
    near collisions and do not touch lambda; alpha is judged only with at least MIN_FITTED fitted samples
    at the highest energy.  With ``duration`` and a bouts observer, the text adds how often theta1 reverses
    (reversal_rates) and its power law above E = 10: what keeps alpha from 2."""
    paper = "at extremely high energy the system approaches the zero-rest-length, integrable behaviour (expected, not explored)"
    crit_l = "highest E: median lambda (every trajectory) <= 1/3 of the scan's largest"
    crit_a = f"highest E: median alpha >= 1.9 over >= {MIN_FITTED} fitted samples"
    if summary.empty or trajectories.empty or "lyapunov" not in trajectories:
        return [Claim("high energy", paper + ": lambda", "no high_energy run", crit_l, NO_DATA, source),
                Claim("high energy", paper + ": alpha", "no high_energy run", crit_a, NO_DATA, source)]
    lam = trajectories.groupby(trajectories.energy.round(6)).lyapunov.median()
    energies = lam.index.to_numpy()
    big = energies >= 10
    power = lambda y: float(np.polyfit(np.log(energies[big]), np.log(y[big]), 1)[0]) if big.sum() >= 2 else np.nan  # noqa: E731
    lam_ok = bool(lam.iloc[-1] <= lam.max() / 3)
    rows = summary.dropna(subset=["alpha"])
    fitted = rows.groupby(rows.energy.round(6).to_numpy()).alpha
    n_fit, med = fitted.size(), fitted.median()
    excluded = (trajectories.status != 0).groupby(trajectories.energy.round(6)).sum()
    top = energies[-1]
    lam_text = (", ".join(f"{e:g}: {v:.3g}" for e, v in lam.items()) +
                f"; lambda ~ E^{power(lam.to_numpy()):.2f} for E >= 10 (the perturbation L / r falls like E^-1/2)")
    alpha_text = "; ".join(f"E = {e:g}: {int(n_fit.get(e, 0))} fitted, {int(excluded.get(e, 0))} excluded, median alpha "
                           f"{med.get(e, np.nan):.3f}" for e in energies)
    rates = reversal_rates(summary, duration).reindex(energies)
    if rates.notna().all() and (rates > 0).all():
        alpha_text += ("; theta1 reverses " + ", ".join(f"{r:.3g}" for r in rates) + " times per unit time, "
                       f"~ E^{power(rates.to_numpy()):.2f} for E >= 10")
    judged = int(n_fit.get(top, 0)) >= MIN_FITTED
    return [Claim("high energy", paper + ": lambda", "median lambda by E: " + lam_text, crit_l, _verdict(lam_ok), source),
            Claim("high energy", paper + ": alpha", alpha_text, crit_a,
                  _verdict(med.get(top, np.nan) >= BALLISTIC_FROM) if judged else NO_DATA, source)]


# ----------------------------------------------------------------------------- reflections (main text)

COLLINEAR_ENERGY = 2 / 3
"""Paper parameters: the least energy of a collinear triangle, below which no reflection can happen."""
RARE_RATE = 1e-5
"""Reflections per unit time that are "rare" just above 2/3: 100 in a run of 1e7 (the paper: "a few")."""


def reflection_rates(points: pd.DataFrame, summary: pd.DataFrame, duration: float) -> pd.DataFrame:
    """Per energy: reflections per unit time per trajectory (twice the upward crossings of w3 = 0, the
    collinear shapes; a reflection there and back is two), and the share of trajectories with any."""
    n = summary.groupby(summary.energy.round(6)).n_trajectories.sum()
    ups = points.groupby(points.energy.round(6)).size() if len(points) else pd.Series(dtype=float)
    anyone = points.groupby(points.energy.round(6)).trajectory.nunique() if len(points) else pd.Series(dtype=float)
    out = pd.DataFrame({"energy": n.index, "trajectories": n.to_numpy()})
    out["rate"] = 2 * out.energy.map(ups).fillna(0).to_numpy() / (out.trajectories * duration)
    out["share_reflecting"] = out.energy.map(anyone).fillna(0).to_numpy() / out.trajectories
    return out


def reflection_claims(points: pd.DataFrame, summary: pd.DataFrame, duration: float, source: str = "") -> list[Claim]:
    """Main text: the triangle reflects (passes through a collinear shape) only above E_t = 2/3; "just
    above" it does so rarely, "a few times during a run of 1e7", and ever more often as E grows.

    Ours: reflection_rates on the w3 = 0 crossings of paper_reflections.  Criteria, written before the
    run: (a) no reflection at the energies below 2/3, and the rate increases with E above it (Spearman
    correlation of rate and E above 0.9); (b) at the lowest energy above 2/3 the rate is below RARE_RATE."""
    from scipy.stats import spearmanr

    grows = "no reflection below E = 2/3; reflections more frequent as E grows (main text)"
    rare = "just above 2/3 reflections are rare: a few times in a run of 1e7 (main text)"
    if summary.empty:
        return [Claim("reflections", grows, "no paper_reflections run", "", NO_DATA, source),
                Claim("reflections", rare, "no paper_reflections run", "", NO_DATA, source)]
    rates = reflection_rates(points, summary, duration)
    below, above = rates[rates.energy < COLLINEAR_ENERGY], rates[rates.energy > COLLINEAR_ENERGY]
    rho = spearmanr(above.energy, above.rate).statistic if len(above) > 2 else np.nan
    text = "; ".join(f"E = {e:g}: {r:.3g} per unit time ({s:.0%} of trajectories)"
                     for e, r, s in zip(rates.energy, rates.rate, rates.share_reflecting))
    ok = bool((below.rate == 0).all()) and np.isfinite(rho) and rho > 0.9
    lowest = above.iloc[0] if len(above) else None
    return [Claim("reflections", grows, f"{text}; Spearman(E, rate) above 2/3 = {rho:.2f}",
                  "none below 2/3; Spearman(E, rate) > 0.9 above", _verdict(ok), source),
            Claim("reflections", rare, (f"E = {lowest.energy:g}: {lowest.rate:.3g} per unit time, {lowest.rate * 1e7:.3g} in "
                                        f"1e7; {lowest.share_reflecting:.0%} of the trajectories reflect") if lowest is not None
                  else "no energy above 2/3", f"rate below {RARE_RATE:g} (100 in 1e7) at the lowest energy above 2/3",
                  _verdict(lowest is not None and lowest.rate < RARE_RATE), source)]


# ----------------------------------------------------------------------------- unequal masses (main text)

UNEQUAL_SHARE = 0.1
"""An unequal-mass run "does not rotate" when its fastest mean rotation is below this share of the
equal-mass run's fastest, for the same initial modes."""


def masses(m: Manifest) -> tuple[float, float, float]:
    """The masses a run used (the paper's when its study has no [model])."""
    return tuple(float(x) for x in (m.model or {}).get("masses", (1.0, 1.0, 1.0)))


def rotation_rates(summary: pd.DataFrame, trajectories: pd.DataFrame, duration: float) -> pd.DataFrame:
    """Per group: the mean rotation rate theta1(T) / T, averaged over the replicas."""
    rate = trajectories.assign(rate=trajectories.theta_final / duration).groupby("group").rate.mean()
    return summary[["group", "energy", *[c for c in ("phase_1", "phase_2") if c in summary]]].assign(
        rate=summary.group.map(rate).to_numpy())


def unequal_mass_claim(runs: list[tuple[str, Manifest, pd.DataFrame, pd.DataFrame]]) -> Claim:
    """Main text after eq. constVel: with one mass changed "this degeneracy is lifted and no cumulative
    angular motion is observed".

    ``runs``: (reference, manifest, summary, trajectories) of runs of paper_unequal_masses that differ in
    [model] masses only.  Ours: each group's mean rotation rate theta1(T)/T; the equal-mass run (the
    constVel regime, checked against eq. constVel by the low-energy claim) is the control.  Criterion,
    written before the run: the control turns (its fastest group makes at least one full turn,
    |rate| > 2 pi / T, which a bounded oscillation of theta1 cannot fake), and every unequal-mass run's
    fastest |rate| is below UNEQUAL_SHARE of the control's."""
    paper = "with one mass changed the degeneracy is lifted and there is no cumulative rotation (main text)"
    crit = f"equal masses turn (max |rate| > 2 pi / T); each unequal-mass run: max |rate| < {UNEQUAL_SHARE:g} x equal's"
    control = [r for r in runs if len(set(masses(r[1]))) == 1]
    others = [r for r in runs if len(set(masses(r[1]))) > 1]
    if not control or not others:
        return Claim("unequal masses", paper, f"{len(runs)} run(s): need the equal-mass run and at least one with a "
                     "mass changed (--set model.masses=[1.0,1.0,1.5])", crit, NO_DATA)
    ref, m, summary, traj = control[-1]
    duration = float(m.duration)
    fastest = float(rotation_rates(summary, traj, duration).rate.abs().max())
    ok = fastest > 2 * np.pi / duration
    parts = [f"equal masses: max |rate| {fastest:.3g} (2 pi / T = {2 * np.pi / duration:.2g})"]
    for name, mo, s, t in others:
        rates = rotation_rates(s, t, float(mo.duration)).rate.abs()
        top = float(rates.max())
        ok &= top < UNEQUAL_SHARE * fastest
        turning = int((rates >= UNEQUAL_SHARE * fastest).sum())
        parts.append(f"masses {list(masses(mo))}: max |rate| {top:.3g} ({top / fastest:.1%} of equal), {turning} of "
                     f"{len(rates)} groups still turning")
    return Claim("unequal masses", paper, "; ".join(parts), crit, _verdict(ok),
                 ", ".join([ref] + [o[0] for o in others]))


# ----------------------------------------------------------------------------- the atlas (SI "Mapping the phase space")

ETA2_MAIN = 0.5
"""The energy is "the main parameter controlling alpha" if it explains more than half of alpha's variance."""
MIN_OUTLIERS = 5


def atlas_claims(table: pd.DataFrame, source: str = "") -> list[Claim]:
    """Two sentences of the SI's "Mapping the phase space" judged on microcanonical samples
    (engine.atlas.classified: ``shell_energy``, ``regime``, ``regular``).

    * "the energy is the main parameter controlling the value of alpha": the correlation ratio eta^2 of
      alpha on the energy over the rotating samples (engine.atlas.energy_explains); criterion: its 95%
      bootstrap interval lies above ETA2_MAIN = 0.5.
    * "outliers ... within periodic islands": the outliers are ballistic samples at energies where most
      samples are Levy-like or diffusive; criterion: the share of them that is regular (lambda below
      engine.regimes.regular_bound) has a 95% Clopper-Pearson interval above 0.5 (at least MIN_OUTLIERS
      outliers, else no data).
    """
    from engine.atlas import clopper_pearson, energy_explains, outliers

    if table.empty or "alpha" not in table:
        return [Claim("atlas", "the energy is the main parameter controlling alpha", "no atlas run", "", NO_DATA, source),
                Claim("atlas", "outliers lie within periodic islands", "no atlas run", "", NO_DATA, source)]
    eta2, lo, hi, n = energy_explains(table)
    out = [Claim("atlas", "the energy is the main parameter controlling the value of alpha (SI, Mapping the phase space)",
                 f"eta^2 = {_fmt(eta2, lo, hi)} of alpha's variance explained by E, over {n} rotating microcanonical "
                 f"samples at {table.shell_energy.nunique()} energies",
                 f"eta^2's 95% interval above {ETA2_MAIN:g}", _verdict(lo > ETA2_MAIN) if np.isfinite(lo) else NO_DATA,
                 source)]
    odd = outliers(table)
    fast = odd[(odd.regime.astype(str) == "ballistic") & odd.modal.isin(["Levy-like", "diffusive"])]
    criterion = "the regular share's 95% interval above 0.5"
    if len(fast) < MIN_OUTLIERS or "lyapunov" not in table:
        out.append(Claim("atlas", "outliers lie within periodic islands (SI, Mapping the phase space)",
                         f"{len(fast)} ballistic outliers (fewer than {MIN_OUTLIERS}) or no Lyapunov exponents",
                         criterion, NO_DATA, source))
        return out
    k = int(fast.regular.sum())
    plo, phi = clopper_pearson(k, len(fast))
    rest = table[table.shell_energy.isin(fast.shell_energy) & ~table.index.isin(fast.index)]
    sure = fast[fast.resolved] if "resolved" in fast else fast.iloc[:0]
    out.append(Claim("atlas", "outliers lie within periodic islands (SI, Mapping the phase space)",
                     f"{k} of {len(fast)} ballistic outliers (at energies where most samples are Levy-like or diffusive) "
                     f"are regular: {_fmt(k / len(fast), float(plo), float(phi))}; of the {len(sure)} whose ballistic "
                     f"class is resolved (interval with alpha_sys above 1.9), {int(sure.regular.sum())}; {int(rest.regular.sum())} "
                     f"of {len(rest)} other samples at those energies; {len(odd) - len(fast)} other outliers",
                     criterion, _verdict(plo > 0.5), source))
    return out
