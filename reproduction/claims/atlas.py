"""The atlas of the energy shell (SI "Mapping the phase space", main text Fig. alpha&D; studies/atlas_cpu or
atlas_gpu): the energy controls alpha, the outliers sit in islands, a ballistic random state near
E = 0.7, and how tightly E predicts alpha."""
from __future__ import annotations

import numpy as np
import pandas as pd

from dashboard import figures as plots
from engine.atlas import classified, clopper_pearson, energy_explains, outliers, regime_fractions
from engine.regimes import regular_bound

from .base import NO_DATA, Claim, fmt, register, verdict

STUDIES = ("atlas",)

ETA2_MAIN = 0.5
"""The energy is "the main parameter controlling alpha" if it explains more than half of alpha's variance."""
MIN_OUTLIERS = 5


def atlas_claims(table: pd.DataFrame, source: str = "") -> list[Claim]:
    """Two sentences of the SI's "Mapping the phase space" judged on microcanonical samples
    (engine.atlas.classified: ``shell_energy``, ``regime``, ``regular``).

    * "the energy is the main parameter controlling the value of alpha": the correlation ratio eta^2 of
      alpha on the energy over the rotating samples (engine.atlas.energy_explains); criterion: its 95%
      bootstrap interval lies above ETA2_MAIN = 0.5.
    * "outliers ... within periodic islands": the outliers are the samples whose ballistic class is
      *resolved* (engine.atlas.classified ``resolved``: alpha's interval widened by alpha_sys stays above
      1.9) at energies where most samples are Levy-like or diffusive; criterion: the share of them that is
      regular (lambda below engine.regimes.regular_bound) has a 95% Clopper-Pearson interval above 0.5 (at
      least MIN_OUTLIERS outliers, else no data).  Revised (docs/REPRODUCTION.md): the first criterion
      counted every ballistic sample there, and a Levy walk whose interval reaches into the ballistic band
      at this T is not an outlier.
    """
    if table.empty or "alpha" not in table:
        return [Claim("atlas", "the energy is the main parameter controlling alpha", "no atlas run", "", NO_DATA, source),
                Claim("atlas", "outliers lie within periodic islands", "no atlas run", "", NO_DATA, source)]
    eta2, lo, hi, n = energy_explains(table)
    out = [Claim("atlas", "the energy is the main parameter controlling the value of alpha (SI, Mapping the phase space)",
                 f"eta^2 = {fmt(eta2, lo, hi)} of alpha's variance explained by E, over {n} rotating microcanonical "
                 f"samples at {table.shell_energy.nunique()} energies",
                 f"eta^2's 95% interval above {ETA2_MAIN:g}", verdict(lo > ETA2_MAIN) if np.isfinite(lo) else NO_DATA,
                 source)]
    odd = outliers(table)
    ballistic = odd[(odd.regime.astype(str) == "ballistic") & odd.modal.isin(["Levy-like", "diffusive"])]
    fast = ballistic[ballistic.resolved] if "resolved" in ballistic else ballistic.iloc[:0]
    criterion = "among the resolved ballistic outliers, the regular share's 95% interval above 0.5"
    if len(fast) < MIN_OUTLIERS or "lyapunov" not in table:
        out.append(Claim("atlas", "outliers lie within periodic islands (SI, Mapping the phase space)",
                         f"{len(fast)} resolved ballistic outliers (fewer than {MIN_OUTLIERS}) or no Lyapunov exponents",
                         criterion, NO_DATA, source))
        return out
    k = int(fast.regular.sum())
    plo, phi = clopper_pearson(k, len(fast))
    rest = table[table.shell_energy.isin(fast.shell_energy) & ~table.index.isin(ballistic.index)]
    loose = ballistic[~ballistic.index.isin(fast.index)]
    out.append(Claim("atlas", "outliers lie within periodic islands (SI, Mapping the phase space)",
                     f"{k} of {len(fast)} resolved ballistic outliers (interval with alpha_sys above 1.9, at energies where "
                     f"most samples are Levy-like or diffusive) are regular: {fmt(k / len(fast), float(plo), float(phi))}; "
                     f"{int(loose.regular.sum())} of the {len(loose)} unresolved ballistic samples there (Levy walks whose "
                     f"interval reaches the band); {int(rest.regular.sum())} of {len(rest)} other samples at those energies; "
                     f"{len(odd) - len(ballistic)} other outliers", criterion, verdict(plo > 0.5), source))
    return out


ISLAND_ENERGY, ISLAND_WITHIN = 0.7, 0.05
PAPER_RANDOM_NEAR = 3
"""Random initial conditions of the paper's Fig. alpha&D within ISLAND_WITHIN of E = 0.7: the paper does
not give its sample; its random series is one plot over the figure's energy grid (spacing 0.05, like the
phase-difference series), so 0.65, 0.7 and 0.75."""
PLAUSIBLE = 0.05
"""One island state in the paper's sample is plausible when, at the upper bound of the islands' share,
the chance of at least one among PAPER_RANDOM_NEAR draws is at least this."""
SPREAD, SPREAD_SHARE = 0.15, 0.5
"""Energy predicts alpha "for most initial conditions" when more than SPREAD_SHARE of the rotating samples
at an energy lie within SPREAD of that energy's median alpha (SPREAD: the tolerance of the Levy-walk
claim)."""


def random_island_claims(table: pd.DataFrame, source: str = "") -> list[Claim]:
    """Main text (Fig. alpha&D): "a random initial condition at E = 0.7 ... alpha = 2", the outliers of the
    figure sit in regular islands, yet "for most initial conditions the energy suffices" to predict alpha.

    Ours, on the atlas (engine.atlas.classified microcanonical samples): (a) the share p of the shell
    within ISLAND_WITHIN of E = 0.7 whose ballistic class is resolved (its interval widened by alpha_sys
    stays above 1.9): k of n samples, with its 95% Clopper-Pearson upper bound p_u; criterion (revised,
    docs/REPRODUCTION.md; the first asked for one such sample among ours): one island state among the
    paper's PAPER_RANDOM_NEAR random states near 0.7 is plausible, 1 - (1 - p_u)^3 >= PLAUSIBLE; the text
    adds how many random states near 0.7 the paper would need for that.  (b) at every atlas energy more
    than SPREAD_SHARE of the rotating samples lie within SPREAD of the energy's median alpha (written
    before the report evaluated it)."""
    out = []
    paper = "a random initial condition near E = 0.7 has alpha = 2 (a regular island)"
    crit = (f"at the 95% upper bound p_u of the resolved-ballistic share within {ISLAND_WITHIN} of E = {ISLAND_ENERGY}: "
            f"P(>= 1 in the paper's {PAPER_RANDOM_NEAR} random states there) = 1 - (1 - p_u)^{PAPER_RANDOM_NEAR} >= {PLAUSIBLE:g}")
    if table.empty or "regime" not in table:
        return [Claim("islands", paper, "no atlas run", crit, NO_DATA, source),
                Claim("islands", "for most initial conditions the energy suffices to predict alpha", "no atlas run", "",
                      NO_DATA, source)]
    near = table[(table.shell_energy - ISLAND_ENERGY).abs() <= ISLAND_WITHIN + 1e-9]  # 0.75 - 0.7 is 0.05 + 1e-17
    hits = near[(near.regime == "ballistic") & near.resolved]
    regular = int(hits.regular.sum()) if "regular" in hits else 0
    if len(near):
        p_lo, p_hi = (float(x) for x in clopper_pearson(len(hits), len(near)))
        chance = 1 - (1 - p_hi) ** PAPER_RANDOM_NEAR
        needed = np.log(1 - PLAUSIBLE) / np.log1p(-p_hi) if 0 < p_hi < 1 else np.nan
        out.append(Claim("islands", paper, f"{len(hits)} of {len(near)} samples at E = "
                         f"{', '.join(f'{e:g}' for e in sorted(near.shell_energy.unique()))} are resolved ballistic ({regular} "
                         f"of them regular by lambda): share {fmt(len(hits) / len(near), p_lo, p_hi)} (95% upper bound "
                         f"{p_hi:.3g}); P(>= 1 in {PAPER_RANDOM_NEAR}) <= {chance:.3g}; {PLAUSIBLE:.0%} needs >= {needed:.0f} "
                         "random states near 0.7"
                         + (f"; their alpha: {', '.join(f'{a:.3f}' for a in np.sort(hits.alpha.to_numpy())[:6])}" if len(hits) else
                            f"; the largest alpha there: {near.alpha.max():.3f}"), crit, verdict(chance >= PLAUSIBLE), source))
    else:
        out.append(Claim("islands", paper, f"no atlas energy within {ISLAND_WITHIN} of {ISLAND_ENERGY}", crit, NO_DATA, source))
    rotating = table[(table.regime != "non-rotating") & table.alpha.notna()]
    share = rotating.groupby("shell_energy").alpha.apply(lambda a: float(((a - a.median()).abs() <= SPREAD).mean()))
    worst = share.idxmin() if len(share) else np.nan
    out.append(Claim("islands", "for most initial conditions the energy suffices to predict alpha (main text)",
                     f"share of samples within {SPREAD:g} of their energy's median alpha: lowest {share.min():.2f} at "
                     f"E = {worst:g}, median over energies {share.median():.2f}; below {SPREAD_SHARE:g} at "
                     f"{', '.join(f'{e:g}' for e in share[share <= SPREAD_SHARE].index) or 'no energy'}",
                     f"at every energy more than {SPREAD_SHARE:.0%} of the rotating samples within {SPREAD:g} of the median",
                     verdict(len(share) > 0 and bool((share > SPREAD_SHARE).all())), source))
    return out


def _table(runs, run) -> pd.DataFrame:
    def compute():
        summary = run.table("summary")
        return classified(summary, float(run.manifest.duration)) if len(summary) else pd.DataFrame()
    return runs.memo("atlas", compute)


def claims(runs) -> list[Claim]:
    run = runs.latest("atlas")
    if run is None:
        return atlas_claims(pd.DataFrame()) + random_island_claims(pd.DataFrame())
    table = _table(runs, run)
    return atlas_claims(table, run.ref) + random_island_claims(table, run.ref)


def figures(runs) -> list:
    run = runs.latest("atlas")
    if run is None:
        return []
    table = _table(runs, run)
    return [("Atlas: fractions of the energy shell in each motion class", plots.regime_fractions_figure(
                regime_fractions(table))),
            ("Atlas: alpha against the Lyapunov exponent (regular orbits left of the line)",
             plots.alpha_lyapunov_figure(table, regular_bound(float(run.manifest.duration)))),
            ("Atlas: the spread of alpha at each energy (how tightly E predicts alpha)",
             plots.alpha_distribution_figure(table))]


register(__name__, STUDIES, claims, figures)
