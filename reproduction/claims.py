"""The paper's claims, each set beside our numbers from stored tables (the reproduction report).

Every function here is pure: stored tables (pandas) in, :class:`Claim` rows out.  A claim carries the
paper's statement and number, ours with an interval, the criterion used to call it agreeing (stated, so a
reader can disagree with it), and the verdict.  The criteria were written before the CPU-size runs;
the few revised after the first run are listed, with the reason and the first outcome, in
docs/REPRODUCTION.md.

Sources of the claims: main text (regimes, D slope, alpha = 3 - nu, Fig. 2 spectra, eq. constVel),
SI "Calculating the MSD" (alpha = 1.85), SI "Poincare sections" (fixed points), SI Methods (robustness).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from engine.analysis import spectra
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


# ----------------------------------------------------------------------------- alpha(E) and D(E)

def regime_claims(summary: pd.DataFrame, source: str = "") -> list[Claim]:
    """alpha ~ 2 below E = 0.35, 1 < alpha < 2 for 0.35 < E < 0.7, alpha ~ 1 above (main text, Fig. alpha&D).

    Ours: the median alpha over the initial conditions in each regime, with a 95% bootstrap interval over
    initial conditions.  Criteria: "~ 2" is a median in [1.8, 2.1] (ballistic up to the short-time
    oscillations left in the fit window), "between" is a median in (1, 2), "~ 1" a median in [0.85, 1.15].
    """
    out = []
    bands = ((None, REGIME_LOW, "alpha ~ 2 (ballistic) for E < 0.35", (1.8, 2.1), "median in [1.8, 2.1]"),
             (REGIME_LOW, REGIME_HIGH, "1 < alpha < 2 (Levy walk) for 0.35 < E < 0.7", (1.0, 2.0),
              "median strictly inside (1, 2)"),
             (REGIME_HIGH, None, "alpha ~ 1 (diffusion) for E > 0.7", (0.85, 1.15), "median in [0.85, 1.15]"))
    for lo, hi, paper, (a, b), criterion in bands:
        sel = summary
        if lo is not None:
            sel = sel[sel.energy > lo]
        if hi is not None:
            sel = sel[sel.energy < hi]
        med, mlo, mhi = _median_ci(sel.get("alpha", pd.Series(dtype=float)))
        if not np.isfinite(med):
            out.append(Claim("regimes", paper, "no initial conditions in this range", criterion, NO_DATA, source))
            continue
        strict = a < med < b if criterion.startswith("median strictly") else a <= med <= b
        q16, q84 = np.nanpercentile(sel.alpha, [16, 84])
        out.append(Claim("regimes", paper, f"median {_fmt(med, mlo, mhi)} over {len(sel)} initial conditions "
                         f"(16-84%: {q16:.3g}-{q84:.3g})", criterion, _verdict(strict), source))
    out.extend(boundary_claims(summary, source))
    return out


def boundary_claims(summary: pd.DataFrame, source: str = "") -> list[Claim]:
    """Where the regimes begin (paper: "at around E = 0.35 trajectories begin to change from ballistic
    angular motion to anomalous diffusion ... at around E = 0.7 trajectories begin to change to regular
    diffusion").

    Ours: the onset, i.e. the lowest energy from which, at every higher energy of the grid, at least one
    initial condition has alpha below 1.9 (leaving ballistic motion), respectively below 1.15 (diffusion).
    The energies where the *median* over initial conditions crosses the same levels are shown beside it,
    and, when the summary has a ``run`` column (one label per initial-condition family), each family's onset.
    Criterion: the onset within 0.1 of the paper's value (the paper reads its boundaries off a plot)."""
    if summary.empty or "alpha" not in summary:
        return []
    by_energy = summary.groupby(summary.energy.round(6)).alpha
    lowest, median = by_energy.min().sort_index(), by_energy.median().sort_index()
    spacing = float(np.median(np.diff(lowest.index))) if len(lowest) > 1 else np.nan
    out = []
    for level, paper, e_paper in ((1.9, "ballistic motion begins to end around E = 0.35", REGIME_LOW),
                                  (1.15, "regular diffusion (alpha = 1) begins around E = 0.7", REGIME_HIGH)):
        onset, crossing = _onset(lowest, level), _onset(median, level)
        ours = (f"onset E = {onset:.3g} (some alpha < {level:g} at every E above); median below {level:g} from "
                f"E = {crossing:.3g}; grid spacing {spacing:.2g}") if np.isfinite(onset) else "not reached"
        if "run" in summary and summary.run.nunique() > 1:  # one series per initial-condition family
            per = {k: _onset(g.groupby(g.energy.round(6)).alpha.min().sort_index(), level)
                   for k, g in summary.groupby("run")}
            ours += "; onset by family: " + ", ".join(f"{k}: {v:.3g}" for k, v in per.items())
        out.append(Claim("regimes", paper, ours, "onset within 0.1 of the paper's value",
                         _verdict(np.isfinite(onset) and abs(onset - e_paper) <= 0.1), source))
    return out


def _onset(values: pd.Series, level: float) -> float:
    """The lowest index from which every value (in index order) is below ``level``; NaN if none."""
    below = (values < level).to_numpy()[::-1]
    run = np.cumprod(below)[::-1].astype(bool)  # True where this and every later value is below
    return float(values.index[np.argmax(run)]) if run.any() else np.nan


def d_slope_claim(summary: pd.DataFrame, source: str = "") -> Claim:
    """D grows linearly with E with slope 0.32 where alpha = 1 (main text, Fig. alpha&D).

    Ours: a weighted least-squares line D = a + b E through the initial conditions with E > 0.7 and
    |alpha - 1| < 0.15 (where D has the units of a diffusion coefficient), weights from the bootstrap
    intervals of D; b with its 95% interval (1.96 standard errors, scaled by the fit's reduced chi^2 when
    that exceeds 1).  Criterion: 0.32 inside the interval widened by 0.005 (the paper's rounding)."""
    paper = "D linear in E with slope 0.32 in the alpha = 1 regime"
    crit = "0.32 inside our 95% interval (+- 0.005 rounding)"
    if summary.empty or "D" not in summary:
        return Claim("D(E)", paper, "no D in the runs", crit, NO_DATA, source)
    sel = summary[(summary.energy > REGIME_HIGH) & ((summary.alpha - 1).abs() < 0.15)].dropna(subset=["D"])
    if len(sel) < 3:
        return Claim("D(E)", paper, f"only {len(sel)} initial conditions with E > 0.7 and alpha ~ 1", crit,
                     NO_DATA, source)
    slope, err, _ = weighted_line(sel.energy.to_numpy(), sel.D.to_numpy(),
                                  ((sel.D_hi - sel.D_lo) / (2 * 1.96)).to_numpy())
    lo, hi = slope - 1.96 * err, slope + 1.96 * err
    upper = sel[sel.energy >= 1.0]
    local = (f"; unweighted slope over E >= 1: {np.polyfit(upper.energy, upper.D, 1)[0]:.3g}"
             if upper.energy.nunique() >= 3 else "")
    return Claim("D(E)", paper, f"slope {_fmt(slope, lo, hi)} from {len(sel)} initial conditions, "
                 f"E = {sel.energy.min():.2g}-{sel.energy.max():.2g}{local}", crit,
                 _verdict(lo - 0.005 <= D_SLOPE <= hi + 0.005), source)


def weighted_line(x: np.ndarray, y: np.ndarray, sigma: np.ndarray) -> tuple[float, float, float]:
    """Weighted least squares y = a + b x; returns (b, standard error of b, a).  The standard error is
    scaled by sqrt(reduced chi^2) when that exceeds 1 (scatter beyond the stated errors)."""
    sigma = np.where(np.isfinite(sigma) & (sigma > 0), sigma, np.nanmedian(sigma[sigma > 0]) if (sigma > 0).any() else 1.0)
    w = 1 / sigma**2
    A = np.column_stack([np.ones_like(x), x])
    cov = np.linalg.inv(A.T @ (A * w[:, None]))
    coef = cov @ (A.T @ (w * y))
    dof = max(1, len(x) - 2)
    chi2 = float(np.sum(w * (y - A @ coef) ** 2)) / dof
    return float(coef[1]), float(np.sqrt(cov[1, 1] * max(1.0, chi2))), float(coef[0])


# ----------------------------------------------------------------------------- the MSD example

def msd_example_claims(summary: pd.DataFrame, source: str = "") -> list[Claim]:
    """SI "Calculating the MSD": alpha = 1.85 at A = 1.3, phi2 = pi/8, and a bilinear zeta(q).

    Criteria: 1.85 inside our 95% bootstrap interval widened by 0.005 (rounding); bilinear means the
    fitted high-q slope of zeta(q) exceeds the low-q slope by at least 0.2 (a clear kink)."""
    out = []
    crit = "1.85 inside our 95% interval (+- 0.005 rounding)"
    if summary.empty or "alpha" not in summary:
        return [Claim("MSD example", "alpha = 1.85", "no summary", crit, NO_DATA, source)]
    row = summary.iloc[0]
    out.append(Claim("MSD example", "alpha = 1.85 (10 replicas, d = 5000, T = 1e7)",
                     f"alpha = {_fmt(row.alpha, row.alpha_lo, row.alpha_hi)}", crit,
                     _verdict(row.alpha_lo - 0.005 <= ALPHA_MSD_EXAMPLE <= row.alpha_hi + 0.005), source))
    if "zeta_slope_low" in summary:
        kink = row.zeta_slope_high - row.zeta_slope_low
        out.append(Claim("MSD example", "the fractional moments' exponents zeta(q) are bilinear (Levy walk)",
                         f"zeta slopes {row.zeta_slope_low:.3g} below q = {row.zeta_q_c:.3g}, "
                         f"{row.zeta_slope_high:.3g} above", "high-q slope exceeds low-q slope by >= 0.2",
                         _verdict(kink >= 0.2), source))
    return out


# ----------------------------------------------------------------------------- Levy walks

def levy_claim(summary: pd.DataFrame, source: str = "") -> list[Claim]:
    """Main text, Fig. Levy: near the loss of integrability nu is close to 1 and alpha = 3 - nu holds well;
    at higher energy nu grows and alpha departs from 3 - nu.

    Ours: the residual alpha - (3 - nu) over initial conditions with 0.4 < E < 0.67 and a fitted nu in
    the relation's domain 1 < nu < 2 (for nu < 1 a Levy walk is ballistic, alpha = 2), median with 95%
    bootstrap interval, in the lower half of that range (0.4 < E < 0.5, "near the loss of integrability")
    and in all of it.  Criterion for the lower half: |median residual| <= 0.15."""
    paper = "alpha = 3 - nu (1 < nu < 2) near the loss of integrability (0.4 < E < 0.5 here)"
    crit = "|median of alpha - (3 - nu)| <= 0.15"
    if summary.empty or "nu" not in summary:
        return [Claim("Levy walk", paper, "no bout exponents in the runs", crit, NO_DATA, source)]
    energy = summary.energy.round(6)
    sel = summary[(energy >= 0.4) & (energy <= 0.67)].dropna(subset=["nu", "alpha"])
    sel = sel[(sel.nu > 1) & (sel.nu < 2)]
    resid = sel.alpha - (3 - sel.nu)
    low = resid[sel.energy < 0.5]
    med, lo, hi = _median_ci(low)
    out = [Claim("Levy walk", paper, f"median residual {_fmt(med, lo, hi)} over {len(low)} initial conditions; "
                 f"median nu there {np.median(sel.nu[sel.energy < 0.5]):.3g}" if len(low) else "none in range",
                 crit, _verdict(np.isfinite(med) and abs(med) <= 0.15) if len(low) else NO_DATA, source)]
    m_all, lo_all, hi_all = _median_ci(resid)
    upper = sel[sel.energy >= 0.5]
    nu_trend = np.corrcoef(sel.energy, sel.nu)[0, 1] if len(sel) > 2 else np.nan
    departs = np.corrcoef(sel.energy, resid.abs())[0, 1] if len(sel) > 2 else np.nan
    out.append(Claim("Levy walk", "as E grows nu increases away from 1 and alpha departs from 3 - nu",
                     f"residual over 0.4-0.67: median {_fmt(m_all, lo_all, hi_all)}; median nu "
                     f"{np.median(sel.nu[sel.energy < 0.5]) if len(low) else np.nan:.3g} (E < 0.5) -> "
                     f"{np.median(upper.nu) if len(upper) else np.nan:.3g} (E >= 0.5); corr(E, nu) = {nu_trend:.2f}, "
                     f"corr(E, |residual|) = {departs:.2f}", "corr(E, nu) > 0 and corr(E, |residual|) > 0",
                     _verdict(np.isfinite(nu_trend) and nu_trend > 0 and departs > 0), source))
    return out


# ----------------------------------------------------------------------------- spectra (Fig. 2)

def spectrum_claims(series: pd.DataFrame, source: str = "") -> list[Claim]:
    """Fig. 2 e-h: at E = 0.02 the spectrum peaks at the degenerate frequency sqrt(3/2); at E = 0.62 it
    has an omega^-2 slope (Brownian motion) and still a peak near sqrt(3/2).

    Ours: Welch spectra (engine.analysis.spectra, segments of 4096 samples) of the kept series of the
    E = 0.02 and the E = 0.62 trajectory (``series`` needs an ``energy`` column; an ``alpha`` column, the
    group's MSD exponent, adds the Levy-walk expectation S(omega) ~ omega^-(1 + alpha) to the text).  The peak is the maximum of the angular-velocity spectrum
    over 0.5 < omega < 3; the slope is a least-squares line of log P_theta against log omega over
    0.01 < omega < 0.3.  Criteria: peak within 5% of sqrt(3/2) at E = 0.02 and 10% at 0.62 (the paper's
    "around"); slope within 0.3 of -2."""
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
        sample_dt = float(np.median(np.diff(one.time.to_numpy())))
        omega, p_theta, p_vel = spectra(one.theta.to_numpy(), sample_dt)
        band = (omega > 0.5) & (omega < 3)
        peak = float(omega[band][np.argmax(p_vel[band])])
        out.append(Claim("spectra", f"E = {e_paper}: spectrum peaks at the degenerate frequency sqrt(3/2) = 1.225",
                         f"peak of the d theta/dt spectrum at omega = {peak:.4g}", f"within {tol:.0%} of sqrt(3/2)",
                         _verdict(abs(peak / OMEGA_DEGENERATE - 1) <= tol), source))
        if e_paper == 0.62:
            slope = loglog_slope(omega, p_theta, 0.01, 0.3)
            levy = (f"; a Levy walk with this run's alpha = {one.alpha.iloc[0]:.3g} has -(1 + alpha) = "
                    f"{-1 - one.alpha.iloc[0]:.3g}" if "alpha" in one and np.isfinite(one.alpha.iloc[0]) else "")
            out.append(Claim("spectra", "E = 0.62: the theta spectrum has an omega^-2 slope (Brownian motion)",
                             f"slope {slope:.3g} over 0.01 < omega < 0.3{levy}", "within 0.3 of -2",
                             _verdict(abs(slope + 2) <= 0.3), source))
    return out


def loglog_slope(omega: np.ndarray, power: np.ndarray, lo: float, hi: float) -> float:
    band = (omega > lo) & (omega < hi) & (power > 0)
    if band.sum() < 3:
        return np.nan
    return float(np.polyfit(np.log(omega[band]), np.log(power[band]), 1)[0])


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
    group, the alpha difference to the reference and whether their 95% intervals overlap.  Criterion:
    for every group the two intervals overlap, or |d alpha| <= 0.02 (the paper
    quotes alpha to two decimals; a regular orbit's replicas are nearly identical, so its bootstrap
    interval is far narrower than that)."""
    paper = "alpha and D do not depend on dt, integrator or precision (SI Methods)"
    crit = "every group: the 95% alpha intervals overlap, or |d alpha| <= 0.02"

    def setting(m):
        return m.integrator, float(m.dt if m.dt is not None else np.nan), m.precision

    ref = [r for r in runs if setting(r[1]) == ("euler", 0.01, "f64")]
    variants = [r for r in runs if setting(r[1]) != ("euler", 0.01, "f64")]
    if not ref or not variants:
        return Claim("robustness", paper, f"{len(runs)} run(s): need the reference (euler, dt 0.01, f64) and at "
                     "least one variant (threebody run ... --set integrate.dt=0.005 etc.)", crit, NO_DATA)
    base = ref[-1][2].set_index("group")
    parts, ok = [], True
    for name, manifest, summary in variants:
        s = summary.set_index("group").reindex(base.index)
        overlap = (s.alpha_lo <= base.alpha_hi) & (s.alpha_hi >= base.alpha_lo)
        ok &= bool((overlap | ((s.alpha - base.alpha).abs() <= 0.02)).all())
        integrator, dt, precision = setting(manifest)
        parts.append(f"{integrator} dt={dt:g} {precision}: max |d alpha| {np.nanmax(np.abs(s.alpha - base.alpha)):.3g}, "
                     f"{int(overlap.sum())}/{len(overlap)} overlap")
    return Claim("robustness", paper, "; ".join(parts), crit, _verdict(ok),
                 ", ".join([ref[-1][0]] + [v[0] for v in variants]))
