"""Per-group statistics of an integrated ensemble: the tables the store keeps and the API returns.

A *group* is one initial condition and its replicas.  Trajectories flagged by the kernel (status != 0,
engine.results.Status) are excluded from every group statistic and counted in ``n_excluded``.  Each
observable contributes its own columns and rows (engine.observables: ``Readout``); this module only
merges them, in column order.
"""
from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .analysis import FitConfig
from .observables import Observers
from .results import EnsembleResult


@dataclass
class Tables:
    """summary (one row per group), trajectories (one per trajectory), msd (group x lag, both estimators
    when both ran), bouts (group x bin), series (long format: trajectory, time, theta) and poincare
    (crossings with Birkhoff coordinates; ``poincare_dropped`` counts those that did not fit)."""

    summary: pd.DataFrame
    trajectories: pd.DataFrame
    msd: pd.DataFrame
    bouts: pd.DataFrame = field(default_factory=pd.DataFrame)
    series: pd.DataFrame = field(default_factory=pd.DataFrame)
    poincare: pd.DataFrame = field(default_factory=pd.DataFrame)
    poincare_dropped: int = 0


def trajectories_table(res: EnsembleResult, group: np.ndarray, replica: np.ndarray, energy: np.ndarray,
                       readouts) -> pd.DataFrame:
    df = pd.DataFrame({
        "group": group, "replica": replica, "energy": energy, "energy_error_max": res.energy_error_max,
        "angular_momentum_max": res.angular_momentum_max, "linear_momentum_max": res.linear_momentum_max,
        "theta_final": res.theta, "status": res.status,
    })
    for r in readouts:
        for name, values in r.trajectory_columns().items():
            df[name] = values
    return df


def group_tables(res: EnsembleResult, acc: np.ndarray, observers: Observers, group: np.ndarray,
                 replica: np.ndarray, energy: np.ndarray, params: pd.DataFrame | None = None,
                 fit: FitConfig = FitConfig()) -> Tables:
    """Merge per-trajectory results and accumulators (acc: (N, columns) in the layout of ``observers``)
    into per-group statistics and fits (the summary, trajectories, msd and bouts tables).

    ``params`` (optional) has one row per group (index = group id) with the initial-condition
    parameters, copied into the summary.  The series and poincare tables come from what the host
    drained (engine.observables.series, engine.observables.poincare).
    """
    readouts = observers.readouts(acc, res)
    traj = trajectories_table(res, group, replica, energy, readouts)
    ok = traj["status"].to_numpy() == 0
    rows, parts = [], defaultdict(list)
    for g in np.unique(group):
        members = (group == g) & ok
        row = {"group": int(g), "energy": float(np.mean(energy[group == g])), "n_trajectories": int((group == g).sum()),
               "n_excluded": int(((group == g) & ~ok).sum())}
        for r in readouts:
            row.update(r.group_summary(members, fit, row))
            if r.table is not None and (part := r.group_rows(members, g)) is not None:
                parts[r.table].append(part)
        rows.append(row)
    summary = pd.DataFrame(rows)
    if params is not None and len(summary):
        summary = summary.merge(params, left_on="group", right_index=True, how="left")

    def joined(name):
        return pd.concat(parts[name], ignore_index=True) if parts[name] else pd.DataFrame()

    return Tables(summary=summary, trajectories=traj, msd=joined("msd"), bouts=joined("bouts"))
