"""One exponent per energy from many independent initial conditions: the groups of a random family
(microcanonical, energy_shell) at one energy pooled into one ensemble, fitted with the paper's
estimator and bootstrapped over the groups.

A study of ``states_per_energy`` random states keeps one group per state (its replicas, often one).  The
groups at one energy are independent draws from the same measure, so their MSD rows (the msd table's
``msd``, or the swim table's) average into the ensemble's MSD, and resampling the groups gives its
interval: the same fit as engine.analysis.fit_msd_groups with the groups in the place of the
trajectories.  Besides alpha (with its window systematic) it returns what the scaling laws read:

* ``D_window``, the mean of MSD / (2 t) over the fit window's lags (the coefficient of a diffusive walk;
  defined at any alpha, so it can be compared across runs before alpha is judged), and
* ``msd_first``, the MSD at the window's first lag (and ``msd_last``, at its last, without an interval),

each with a 95% bootstrap interval, and their bootstrap replicates (the same resamples for every
quantity of an energy), from which :func:`scaling_slope` gives the interval of a log-log slope across runs.

>>> import numpy as np, pandas as pd
>>> lags = np.geomspace(1, 1000, 16)
>>> rng = np.random.default_rng(0)
>>> summary = pd.DataFrame({"group": np.arange(40), "energy": np.repeat([0.5, 1.0], 20)})
>>> rows = pd.DataFrame({"group": np.repeat(np.arange(40), 16), "lag": np.tile(lags, 40), "count": 10.0,
...                      "msd": np.concatenate([2 * 0.3 * lags * rng.lognormal(0, 0.1) for _ in range(40)])})
>>> pooled = pool_by_energy(summary, rows, (10.0, 500.0))
>>> pooled.alpha.round(6).tolist(), bool(abs(pooled.D_window[0] - 0.3) < 0.05)
([1.0, 1.0], True)
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from .analysis import bootstrap_weights, fit_msd_groups


def pool_by_energy(summary: pd.DataFrame, rows: pd.DataFrame, window, n_boot: int = 1000,
                   seed: int = 0) -> pd.DataFrame:
    """Per energy of ``summary`` (group -> energy): the groups' number ``n``, the pooled fit's alpha,
    alpha_lo, alpha_hi, alpha_sys and K_alpha, ``D_window`` and ``msd_first`` with ``_lo``/``_hi``, and in
    the columns ``D_boot`` and ``msd_first_boot`` their bootstrap replicates (arrays).  ``rows`` has
    group, lag, count and msd (of the msd table, only its ``segments`` estimator's rows: the one that
    fits the summary); groups without rows (none of their trajectories good) are left out."""
    if "estimator" in rows:
        rows = rows[rows.estimator == "segments"]
    energy = summary.set_index("group").energy.round(9)
    out = []
    for e, groups in energy.groupby(energy):
        part = rows[rows.group.isin(groups.index)]
        if part.empty:
            continue
        table = part.pivot(index="group", columns="lag", values="msd").dropna(axis=1)
        lags = table.columns.to_numpy(float)
        per_state = table.to_numpy()
        n = per_state.shape[0]
        counts = np.ones(lags.size)
        fit = fit_msd_groups(lags, per_state[None], counts, window, n_boot, seed).row(0)
        inside = (lags >= window[0]) & (lags <= window[1])
        d_state = (per_state[:, inside] / (2 * lags[inside])).mean(axis=1)
        first = per_state[:, np.flatnonzero(inside)[0]]
        weights = bootstrap_weights(n, n_boot, seed) if n >= 2 else np.full((1, n), 1.0 / n)
        d_boot, first_boot = weights @ d_state, weights @ first
        row = {"energy": e, "n": n, "alpha": fit.alpha, "alpha_lo": fit.alpha_lo, "alpha_hi": fit.alpha_hi,
               "alpha_sys": fit.alpha_sys, "K_alpha": fit.K, "first_lag": lags[inside][0],
               "msd_last": per_state[:, np.flatnonzero(inside)[-1]].mean()}
        for name, value, boot in (("D_window", d_state.mean(), d_boot), ("msd_first", first.mean(), first_boot)):
            row |= {name: value, name + "_lo": np.percentile(boot, 2.5), name + "_hi": np.percentile(boot, 97.5)}
        row |= {"D_boot": d_boot, "msd_first_boot": first_boot}
        out.append(row)
    return pd.DataFrame(out)


def scaling_slope(x, y, replicates: list[np.ndarray]) -> tuple[float, float, float]:
    """The log-log slope of y against x through the points (x_k, y_k), with a 95% interval from refitting
    on independent draws of one bootstrap replicate of y per point (each point's bootstrap is over its
    own run's groups, so the points are independent)."""
    x = np.log(np.asarray(x, float))
    y = np.log(np.asarray(y, float))
    slope = np.polyfit(x, y, 1)[0]
    rng = np.random.default_rng(0)
    draws = np.stack([rng.choice(r, 2000) for r in replicates], axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        slopes = np.polyfit(x, np.log(draws).T, 1)[0]
    slopes = slopes[np.isfinite(slopes)]
    return float(slope), float(np.percentile(slopes, 2.5)), float(np.percentile(slopes, 97.5))


__all__ = ["pool_by_energy", "scaling_slope"]
