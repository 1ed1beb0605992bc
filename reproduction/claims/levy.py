"""Levy walks (paper Fig. Levy; studies/paper_levy and paper_levy_bouts): alpha = 3 - nu near the loss of
integrability, alpha departing from it as E grows, and, bout by bout, what the relation assumes."""
from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

from dashboard import figures as plots
from engine import levywalk
from engine.tails import GOF_REJECT

from .base import NO_DATA, Claim, fmt, median_ci, register, verdict
from .features import ageing_claim, collapse_figure, ergodicity_claims, nu_at, propagator_claims

STUDIES = ("paper_levy", "paper_levy_bouts")

SIGNIFICANCE = 0.05
"""A trend counts only where its Spearman correlation is significant at this level (two-sided)."""
CUTOFF_FACTORS = (0.5, 2.0)
"""nu's cutoff sensitivity: nu with the cutoff at these multiples of the KS-chosen one (bouts table scan)."""


def levy_claim(summary: pd.DataFrame, source: str = "", bouts: pd.DataFrame | None = None) -> list[Claim]:
    """Main text, Fig. Levy: near the loss of integrability nu is close to 1 and alpha = 3 - nu holds well;
    at higher energy nu grows and alpha departs from 3 - nu.

    Ours: the residual alpha - (3 - nu), alpha on the default (long) window and nu above each group's
    KS-chosen cutoff, over initial conditions with 0.4 <= E <= 0.67, a fitted nu in the relation's domain
    1 < nu < 2 and a power-law tail not ruled out (goodness-of-fit p >= 0.1); median with 95% bootstrap
    interval, in the lower half of that range (0.4 <= E < 0.5, "near the loss of integrability") and in
    all of it.  Criterion for the lower half: |median residual| <= 0.15.  With the ``bouts`` table, the text
    adds nu's cutoff sensitivity (the median nu of the same groups with the cutoff halved and doubled).

    The trend half ("as E grows nu increases ... and alpha departs"): Spearman's correlation of E with nu
    and with |residual| over 0.4 <= E <= 0.67, each positive with p < SIGNIFICANCE (revised: the first
    criterion asked only for positive Pearson correlations, docs/REPRODUCTION.md)."""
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
    med, lo, hi = median_ci(low)
    moved = cutoff_sensitivity(sel[sel.energy < 0.5], bouts if bouts is not None else pd.DataFrame())
    if len(low) and moved.shape[1]:
        tails_note += "; nu with the cutoff " + ", ".join(
            f"x{f:g}: {np.nanmedian(moved[f'nu_at_{f:g}']):.3g}" for f in CUTOFF_FACTORS) + " (median, E < 0.5)"
    out = [Claim("Levy walk", paper, (f"median residual {fmt(med, lo, hi)} over {len(low)} initial conditions; "
                 f"median nu there {np.median(sel.nu[sel.energy < 0.5]):.3g}" if len(low) else "none in range") + tails_note,
                 crit, verdict(np.isfinite(med) and abs(med) <= 0.15) if len(low) else NO_DATA, source)]
    m_all, lo_all, hi_all = median_ci(resid)
    upper = sel[sel.energy >= 0.5]
    nu_trend, nu_p = spearman(sel.energy, sel.nu)
    departs, departs_p = spearman(sel.energy, resid.abs())
    out.append(Claim("Levy walk", "as E grows nu increases away from 1 and alpha departs from 3 - nu",
                     f"residual over 0.4-0.67: median {fmt(m_all, lo_all, hi_all)} ({len(sel)} initial conditions); "
                     f"median nu {np.median(sel.nu[sel.energy < 0.5]) if len(low) else np.nan:.3g} (E < 0.5) -> "
                     f"{np.median(upper.nu) if len(upper) else np.nan:.3g} (E >= 0.5); Spearman(E, nu) = {nu_trend:.2f} "
                     f"(p = {nu_p:.2g}), Spearman(E, |residual|) = {departs:.2f} (p = {departs_p:.2g})",
                     f"both Spearman correlations > 0 with p < {SIGNIFICANCE:g}",
                     verdict(nu_trend > 0 and nu_p < SIGNIFICANCE and departs > 0 and departs_p < SIGNIFICANCE)
                     if len(sel) > 2 else NO_DATA, source))
    return out


def spearman(x, y) -> tuple[float, float]:
    """Spearman's rho and its two-sided p-value (NaN with fewer than 3 points)."""
    if len(x) < 3:
        return np.nan, np.nan
    rho, p = stats.spearmanr(x, y)
    return float(rho), float(p)


def cutoff_sensitivity(summary: pd.DataFrame, bouts: pd.DataFrame) -> pd.DataFrame:
    """Per group with a fitted nu: nu with the cutoff moved to CUTOFF_FACTORS times the chosen one (the
    nearest bin edge of the bouts table's scan nu(t_min)); columns nu_at_<factor>."""
    if bouts.empty or "nu_above" not in bouts or "nu_t_min" not in summary:
        return pd.DataFrame(index=summary.index)
    out = pd.DataFrame(index=summary.index)
    scan = {g: df for g, df in bouts.groupby("group")}
    for factor in CUTOFF_FACTORS:
        values = []
        for g, t_min in zip(summary.group, summary.nu_t_min):
            values.append(nu_at(scan.get(g), factor * t_min)[0])
        out[f"nu_at_{factor:g}"] = values
    return out


DECIDES = 0.1
"""Two alphas of the bout-by-bout comparison differ when they are further apart than this (about the
window systematic of alpha in the Levy band)."""


def diagnoses(run) -> pd.DataFrame:
    """engine.levywalk.diagnose of every kept series of a paper_levy_bouts run, one row per trajectory
    with its group's energy and the kernel's alpha and nu; empty without a run or series."""
    if run is None:
        return pd.DataFrame()
    series, summary = run.table("series"), run.table("summary")
    if series.empty or summary.empty:
        return pd.DataFrame()
    window, fit_window = run.manifest.bout_window, run.manifest.fit_window
    info = summary.set_index("group")
    rows = []
    for (g, trajectory), one in series.groupby(["group", "trajectory"]):
        one = one.sort_values("time")
        t = one.time.to_numpy()
        dt = float(np.median(np.diff(t)))
        theta = np.concatenate([[one.theta.iloc[0] - (one.theta.iloc[1] - one.theta.iloc[0])], one.theta.to_numpy()])
        d = levywalk.diagnose(theta, dt, window, fit_window, shuffles=3, seed=int(trajectory))
        rows.append({"group": g, "trajectory": trajectory, "energy": info.energy.get(g, np.nan),
                     "alpha_kernel": info.alpha.get(g, np.nan), "nu_kernel": info.nu.get(g, np.nan),
                     **d.__dict__, "levy": d.levy, "levy_speed": d.levy_speed})
    return pd.DataFrame(rows)


def bout_claims(diag: pd.DataFrame, source: str = "") -> list[Claim]:
    """What alpha = 3 - nu assumes, measured bout by bout on the kept series of paper_levy_bouts
    (engine.levywalk; criteria written before the run).

    (a) "The rotation is the renewal Levy walk of alpha = 3 - nu" (the model behind the paper's relation):
    over the trajectories with 1 < nu < 2 (nu of their own bouts), the median alpha of a one-speed
    renewal walk drawn from the trajectory's bout durations is within DECIDES of the median alpha of the
    series itself.  (b) What sets alpha, a decomposition stated beside it: the bouts' correlation matters
    where shuffling the skeleton moves alpha by more than DECIDES; the speed-duration coupling where the
    renewal walk with each bout's own speed differs from the one-speed walk by more than DECIDES; beta
    (speed ~ tau^beta over the tail's bouts) and 3 - nu + 2 beta (docs/statistics.md) beside 3 - nu."""
    paper = "alpha = 3 - nu is the relation of a renewal Levy walk: independent bouts at one speed (the model behind Fig. Levy)"
    crit = (f"median alpha of a one-speed renewal walk from the measured bout durations within {DECIDES:g} of the series' "
            "median alpha (trajectories with 1 < nu < 2)")
    if diag.empty:
        return [Claim("Levy walk (bouts)", paper, "no paper_levy_bouts run with kept series", crit, NO_DATA, source)]
    sel = diag[(diag.nu > 1) & (diag.nu < 2)].dropna(subset=["alpha_series", "alpha_one_speed"])
    if sel.empty:
        return [Claim("Levy walk (bouts)", paper, f"none of {len(diag)} series has 1 < nu < 2", crit, NO_DATA, source)]
    m = {c: float(np.nanmedian(sel[c])) for c in ("alpha_series", "alpha_skeleton", "alpha_shuffled", "alpha_renewal",
                                              "alpha_one_speed", "levy", "levy_speed", "nu", "nu_kernel", "alpha_kernel")}
    beta, blo, bhi = median_ci(sel.beta_tail)
    rho, rho_lo, rho_hi = median_ci(sel.rho_length)
    correlated = abs(m["alpha_skeleton"] - m["alpha_shuffled"]) > DECIDES
    speed = abs(m["alpha_renewal"] - m["alpha_one_speed"]) > DECIDES
    causes = [c for c, on in (("the correlation of successive bouts", correlated),
                              ("the speed growing with the bout's duration", speed)) if on]
    ours = (f"{len(sel)} trajectories (E {sel.energy.min():.2f}-{sel.energy.max():.2f}), {int(sel.n_bouts.sum())} bouts; "
            f"median alpha: series {m['alpha_series']:.3f} (kernel {m['alpha_kernel']:.3f}), skeleton {m['alpha_skeleton']:.3f}, "
            f"shuffled {m['alpha_shuffled']:.3f}, renewal with own speeds {m['alpha_renewal']:.3f}, one speed "
            f"{m['alpha_one_speed']:.3f}; 3 - nu = {m['levy']:.3f} (nu {m['nu']:.3f}, kernel's {m['nu_kernel']:.3f}); "
            f"speed ~ tau^beta over the tail (bouts above nu's cutoff): beta {fmt(beta, blo, bhi)} (over all bouts "
            f"{np.nanmedian(sel.beta):.2f}), 3 - nu + 2 beta = {m['levy_speed']:.3f} (the long-lag limit, clipped at 2); "
            f"Spearman rho of successive durations {fmt(rho, rho_lo, rho_hi, 2)}; what moves alpha by more than "
            f"{DECIDES:g}: {', '.join(causes) if causes else 'neither the correlation nor the speed coupling'}")
    return [Claim("Levy walk (bouts)", paper, ours, crit,
                  verdict(abs(m["alpha_one_speed"] - m["alpha_series"]) <= DECIDES), source)]


def claims(runs) -> list[Claim]:
    run = runs.latest("paper_levy")
    if run is None:
        return [Claim("Levy walk", "alpha = 3 - nu", "no paper_levy run", "", NO_DATA)]
    out = levy_claim(run.table("summary"), run.ref, run.table("bouts"))
    out += ergodicity_claims(run.table("summary"), "Levy walk", run.ref)
    out += propagator_claims(run.table("summary"), run.table("propagator"), run.manifest.fit_window, "Levy walk", run.ref)
    out.append(ageing_claim(run.table("ergodicity"), run.table("ageing"), run.manifest.fit_window, "Levy walk", run.ref,
                                 run.table("summary")))
    return out + bout_claims(runs.memo("levy_bouts", lambda: diagnoses(runs.latest("paper_levy_bouts"))),
                             getattr(runs.latest("paper_levy_bouts"), "ref", ""))


def figures(runs) -> list:
    run = runs.latest("paper_levy")
    if run is None:
        return []
    return [("nu against alpha, 0.4 < E < 0.67 (paper Fig. Levy)", plots.nu_alpha_figure(run.table("summary"))),
            ("Beyond the paper: the propagator's width exponent gamma against alpha, per group, beside the Levy walk's "
             "1/(3 - alpha) and the self-similar alpha/2",
             collapse_figure(run.table("summary"), run.table("propagator"), run.manifest.fit_window))]


register(__name__, STUDIES, claims, figures)
