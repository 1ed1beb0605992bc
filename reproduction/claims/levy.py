"""Levy walks (paper Fig. Levy; studies/paper_levy): alpha = 3 - nu near the loss of integrability, and
alpha departing from it as E grows."""
from __future__ import annotations

import numpy as np
import pandas as pd

from dashboard import figures as plots

from .base import NO_DATA, Claim, fmt, median_ci, register, verdict

STUDIES = ("paper_levy",)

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
    med, lo, hi = median_ci(low)
    out = [Claim("Levy walk", paper, (f"median residual {fmt(med, lo, hi)} over {len(low)} initial conditions; "
                 f"median nu there {np.median(sel.nu[sel.energy < 0.5]):.3g}" if len(low) else "none in range") + tails_note,
                 crit, verdict(np.isfinite(med) and abs(med) <= 0.15) if len(low) else NO_DATA, source)]
    m_all, lo_all, hi_all = median_ci(resid)
    upper = sel[sel.energy >= 0.5]
    nu_trend = np.corrcoef(sel.energy, sel.nu)[0, 1] if len(sel) > 2 else np.nan
    departs = np.corrcoef(sel.energy, resid.abs())[0, 1] if len(sel) > 2 else np.nan
    out.append(Claim("Levy walk", "as E grows nu increases away from 1 and alpha departs from 3 - nu",
                     f"residual over 0.4-0.67: median {fmt(m_all, lo_all, hi_all)} ({len(sel)} initial conditions); "
                     f"median nu {np.median(sel.nu[sel.energy < 0.5]) if len(low) else np.nan:.3g} (E < 0.5) -> "
                     f"{np.median(upper.nu) if len(upper) else np.nan:.3g} (E >= 0.5); corr(E, nu) = {nu_trend:.2f}, "
                     f"corr(E, |residual|) = {departs:.2f}", "corr(E, nu) > 0 and corr(E, |residual|) > 0",
                     verdict(np.isfinite(nu_trend) and nu_trend > 0 and departs > 0), source))
    return out


def claims(runs) -> list[Claim]:
    run = runs.latest("paper_levy")
    if run is None:
        return [Claim("Levy walk", "alpha = 3 - nu", "no paper_levy run", "", NO_DATA)]
    return levy_claim(run.table("summary"), run.ref)


def figures(runs) -> list:
    run = runs.latest("paper_levy")
    if run is None:
        return []
    return [("nu against alpha, 0.4 < E < 0.67 (paper Fig. Levy)", plots.nu_alpha_figure(run.table("summary")))]


register(__name__, STUDIES, claims, figures)
