"""The phase-space atlas: regime fractions of the energy shell, the distribution of alpha and lambda per
energy, how much of alpha the energy explains, and where the outliers sit (docs/atlas.md).

Input: the summary table of a run whose groups are microcanonical samples (one trajectory or a few
replicas per sample; ``energy_target`` the shell).  Classes and the regular-orbit bound come from
:mod:`engine.regimes`.  Every function is pure: a table in, a table out.
"""
from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

from .regimes import CLASSES, classify, regular, resolved

CONFIDENCE = 0.95
QUANTILES = (0.05, 0.16, 0.5, 0.84, 0.95)


def _energy(summary: pd.DataFrame) -> pd.Series:
    """The shell's energy of each row (energy_target, or the measured energy where no target was set)."""
    if "energy_target" in summary and summary.energy_target.notna().all():
        return summary.energy_target.round(10)
    return summary.energy.round(10)


def clopper_pearson(k, n, confidence: float = CONFIDENCE) -> tuple[np.ndarray, np.ndarray]:
    """The exact (Clopper-Pearson) binomial interval of k successes in n trials, vectorised."""
    k, n = np.asarray(k, float), np.asarray(n, float)
    a = 1 - confidence
    with np.errstate(invalid="ignore"):
        lo = np.where(k > 0, stats.beta.ppf(a / 2, k, n - k + 1), 0.0)
        hi = np.where(k < n, stats.beta.ppf(1 - a / 2, k + 1, n - k), 1.0)
    return lo, hi


def classified(summary: pd.DataFrame, duration: float) -> pd.DataFrame:
    """The summary with ``shell_energy``, ``regime`` (engine.regimes.classify), ``resolved`` (the class
    holds across alpha's interval and window systematic) and ``regular`` (lambda) columns."""
    regime = classify(summary)
    return summary.assign(shell_energy=_energy(summary), regime=regime, resolved=resolved(summary, regime),
                          regular=regular(summary, duration))


def regime_fractions(table: pd.DataFrame) -> pd.DataFrame:
    """Per shell energy and class: ``count``, ``resolved`` (of them, those whose class holds across their
    interval), ``n`` (samples at that energy), ``fraction`` and its 95% Clopper-Pearson interval ``lo``, ``hi``.  ``table`` is :func:`classified`'s output; every class of
    engine.regimes.CLASSES appears at every energy (count 0 where none)."""
    counts = pd.crosstab(table.shell_energy, table.regime).reindex(columns=list(CLASSES), fill_value=0)
    sure = pd.crosstab(table.shell_energy, table.regime, values=table.resolved.astype(int), aggfunc="sum")
    sure = sure.reindex(index=counts.index, columns=list(CLASSES)).fillna(0).astype(int)
    long = counts.stack().rename("count").reset_index()
    long["resolved"] = sure.stack().to_numpy()
    long["n"] = long.shell_energy.map(counts.sum(axis=1))
    long["fraction"] = long["count"] / long["n"]
    long["lo"], long["hi"] = clopper_pearson(long["count"], long["n"])
    return long.rename(columns={"shell_energy": "energy"})


def distribution(table: pd.DataFrame, column: str = "alpha") -> pd.DataFrame:
    """Quantiles (5, 16, 50, 84, 95%) of ``column`` per shell energy over the rows where it is finite,
    and ``n``."""
    values = table[[column]].assign(energy=table.shell_energy)
    values = values[np.isfinite(values[column])]
    q = values.groupby("energy")[column].quantile(list(QUANTILES)).unstack()
    q.columns = [f"q{round(100 * c):02d}" for c in q.columns]
    return q.assign(n=values.groupby("energy").size()).reset_index()


def energy_explains(table: pd.DataFrame, column: str = "alpha", n_boot: int = 1000, seed: int = 0):
    """The correlation ratio eta^2 = 1 - (variance of ``column`` within energies) / (its total variance)
    over the rotating rows with a finite value: the share of alpha's variance that the energy explains
    (1: the energy fixes alpha, 0: it says nothing).  Returns (eta2, lo, hi, n) with a 95% bootstrap
    interval that resamples within each energy."""
    rows = table[np.isfinite(table[column]) & (table.regime != "non-rotating")]
    if rows.shell_energy.nunique() < 2:
        return np.nan, np.nan, np.nan, len(rows)
    codes, _ = pd.factorize(rows.shell_energy)
    x = rows[column].to_numpy(float)

    def eta2(x, codes):
        means = np.bincount(codes, x) / np.bincount(codes)
        within = np.sum((x - means[codes]) ** 2)
        total = np.sum((x - x.mean()) ** 2)
        return 1 - within / total if total > 0 else np.nan

    rng = np.random.default_rng(seed)
    order = np.argsort(codes, kind="stable")
    starts = np.searchsorted(codes[order], np.arange(codes.max() + 1))
    sizes = np.bincount(codes)
    boot = np.empty(n_boot)
    for b in range(n_boot):
        pick = order[starts[codes[order]] + (rng.random(x.size) * sizes[codes[order]]).astype(int)]
        boot[b] = eta2(x[pick], codes[order])
    lo, hi = np.nanpercentile(boot, [2.5, 97.5])
    return float(eta2(x, codes)), float(lo), float(hi), len(rows)


def outliers(table: pd.DataFrame) -> pd.DataFrame:
    """Samples whose class differs from the most common class at their energy (among fitted rows), with
    ``modal`` (that class) beside them: the outliers of the paper's alpha(E) figure."""
    fitted = table[table.regime != "unfitted"]
    modal = fitted.groupby("shell_energy").regime.agg(lambda r: r.value_counts().idxmax())
    out = fitted.assign(modal=fitted.shell_energy.map(modal))
    return out[out.regime.astype(str) != out.modal.astype(str)]


def coloured_crossings(poincare: pd.DataFrame, table: pd.DataFrame, energy: float,
                       column: str = "alpha") -> pd.DataFrame:
    """The section crossings of the samples at shell energy ``energy`` (the nearest one in ``table``),
    each with its trajectory's ``column`` (alpha, lyapunov, ...) and ``regime``: the alpha-coloured
    Poincare section.  ``poincare`` is the run's poincare table (``group`` per crossing)."""
    energies = np.unique(table.shell_energy)
    e = energies[np.argmin(np.abs(energies - energy))]
    rows = table[table.shell_energy == e].set_index("group")
    pts = poincare[poincare.group.isin(rows.index)]
    return pts.assign(value=pts.group.map(rows[column]), regime=pts.group.map(rows.regime.astype(str)),
                      shell_energy=e)
