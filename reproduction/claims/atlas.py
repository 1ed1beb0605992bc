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
    * "outliers ... within periodic islands": the outliers are ballistic samples at energies where most
      samples are Levy-like or diffusive; criterion: the share of them that is regular (lambda below
      engine.regimes.regular_bound) has a 95% Clopper-Pearson interval above 0.5 (at least MIN_OUTLIERS
      outliers, else no data).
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
                     f"are regular: {fmt(k / len(fast), float(plo), float(phi))}; of the {len(sure)} whose ballistic "
                     f"class is resolved (interval with alpha_sys above 1.9), {int(sure.regular.sum())}; {int(rest.regular.sum())} "
                     f"of {len(rest)} other samples at those energies; {len(odd) - len(fast)} other outliers",
                     criterion, verdict(plo > 0.5), source))
    return out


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
                        f"; the largest alpha there: {near.alpha.max():.3f}"), crit, verdict(len(hits) > 0), source))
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
