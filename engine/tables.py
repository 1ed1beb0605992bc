"""Per-group statistics of an integrated ensemble: the tables the store keeps and the API returns.

A *group* is one initial condition and its replicas.  Trajectories flagged by the kernel (status != 0,
engine.results.Status) are excluded from every group statistic and counted in ``n_excluded``.  Each
observable contributes its own columns and rows (engine.observables: ``Readout``), for all groups at
once (engine.groups.Groups); this module only merges them, in column order.
"""
from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .analysis import FitConfig
from .groups import Groups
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
    into per-group statistics and fits (the summary, trajectories, msd and bouts tables), vectorised
    over groups (engine.groups).

    ``params`` (optional) has one row per group (index = group id) with the initial-condition
    parameters, copied into the summary.  The series and poincare tables come from what the host
    drained (engine.observables.series, engine.observables.poincare).
    """
    readouts = observers.readouts(acc, res)
    traj = trajectories_table(res, group, replica, energy, readouts)
    ok = res.status == 0
    groups = Groups(group, ok)
    summary = {"group": groups.ids.astype(np.int64), "energy": groups.mean_all(np.asarray(energy, float)),
               "n_trajectories": groups.size.astype(np.int64), "n_excluded": (groups.size - groups.n_ok).astype(np.int64)}
    parts = defaultdict(list)
    for r in readouts:
        summary.update(r.group_summary(groups, fit, summary))
        if r.table is not None and (part := r.group_rows(groups)) is not None:
            parts[r.table].append(part)
    summary = pd.DataFrame(summary)
    if params is not None and len(summary):
        summary = summary.merge(params, left_on="group", right_index=True, how="left")

    def joined(name):
        if not parts[name]:
            return pd.DataFrame()
        df = pd.concat(parts[name], ignore_index=True)
        if len(parts[name]) > 1:  # interleave the parts group by group (each part is group-major)
            df = df.iloc[np.argsort(df["group"].to_numpy(), kind="stable")].reset_index(drop=True)
        return df

    return Tables(summary=summary, trajectories=traj, msd=joined("msd"), bouts=joined("bouts"))
