"""Per-group statistics of an integrated ensemble: the tables the store keeps and the API returns.

A *group* is one initial condition and its replicas.  Trajectories flagged by the kernel (status != 0,
engine.results.Status) are excluded from every group statistic and counted in ``n_excluded``.  Each
observable contributes its own columns and rows (engine.observables: ``Readout``), for all groups at
once (engine.groups.Groups); this module only merges them, in column order.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .analysis import FitConfig
from .groups import GROUP_BLOCK, Groups
from .observables import Observers
from .observables.base import summary_in_parts
from .results import EnsembleResult


@dataclass
class Tables:
    """summary (one row per group), trajectories (one per trajectory), msd (group x lag, both estimators
    when both ran), bouts (group x bin), series (long format: trajectory, time, theta) and poincare
    (crossings with Birkhoff coordinates; ``poincare_dropped`` counts those that did not fit); on the
    sphere, swim (group x lag: the swimmer's arc-displacement moments, engine.observables.swim)."""

    summary: pd.DataFrame
    trajectories: pd.DataFrame
    msd: pd.DataFrame
    bouts: pd.DataFrame = field(default_factory=pd.DataFrame)
    series: pd.DataFrame = field(default_factory=pd.DataFrame)
    poincare: pd.DataFrame = field(default_factory=pd.DataFrame)
    poincare_dropped: int = 0
    swim: pd.DataFrame = field(default_factory=pd.DataFrame)
    warnings: list[str] = field(default_factory=list)
    """Statistics that could not be computed, and why (their columns are NaN)."""


def _rows_by_group(params: pd.DataFrame, ids: np.ndarray) -> pd.DataFrame:
    """``params`` (index = group id) at the groups ``ids``, as rows 0 .. g - 1 (the summary's): ``params``
    itself where its rows are those groups in that order (a study's groups: no copy of 1e6 rows; pandas
    copies a column on a write, and keeps its dtype), else a reindexed copy (NaN where a group is missing)."""
    return params.rename_axis(None) if _is_range(params.index, ids) else params.reindex(ids).reset_index(drop=True)


def _is_range(index: pd.Index, ids: np.ndarray) -> bool:
    """Whether ``index`` is 0 .. n - 1 in order and so are the sorted distinct ``ids``, told without
    making either as an array (a RangeIndex keeps the values it is once asked for: 8 MB at 10^6)."""
    n = ids.size
    return (isinstance(index, pd.RangeIndex) and index.start == 0 and index.step == 1 and len(index) == n
            and (n == 0 or (ids[0] == 0 and ids[-1] == n - 1)))


def trajectories_table(res: EnsembleResult, group: np.ndarray, replica: np.ndarray, energy: np.ndarray,
                       readouts) -> pd.DataFrame:
    df = pd.DataFrame({"group": group, "replica": replica, "energy": energy, **res.diagnostics(),
                       "theta_final": res.theta, "status": res.status}, copy=False)  # the arrays as they are
    for r in readouts:
        for name, values in r.trajectory_columns().items():
            df[name] = values
    return df


ROW_BLOCK = 1 << 13
"""Groups per part of a streamed table (split into Parquet row groups of at most engine.store.ROW_GROUP_ROWS
rows).  A table has several rows per group (the msd table one per lag), so a part of 8192 groups (270 000
msd rows at 33 lags) keeps the parts in flight between the fits and the writer small: the 1e6-cell map's
peak memory (T = 40) fell from 2.24 to 1.88 GB against parts of 65536 groups, in the same time, and to 1.93
GB from 2.76 GB together with the collection of the released ensemble (benchmarks/RESULTS.md)."""


SUMMARY_PART = 8 * GROUP_BLOCK
"""Groups per part of a summary computed part by part (:meth:`GroupStatistics.summary_parts`): whole
GROUP_BLOCK slices, so that each part's fits are the whole's to the bit, and as many rows as a Parquet
row group of the store (engine.store.ROW_GROUP_ROWS), so that the file has the row groups it would have
written whole.  The 10^6-cell map holds one part of its summary columns at a time instead of 137 MiB of
them (benchmarks/RESULTS.md, "A map's host memory")."""


class GroupStatistics:
    """The per-group statistics of one ensemble (or a whole run): the summary and trajectories tables,
    and the rows of the per-group tables (msd, bouts) produced slice by slice of groups, so that a run of
    a million groups streams them to the store.

    ``acc`` (N, columns) is in the layout of ``observers``; ``params`` (optional) has one row per group
    (index = group id) with the initial-condition parameters, appended to the summary's columns (a group
    missing from it gets NaN); a column the summary has already (``energy``: there, the mean energy of
    the group's trajectories) is not taken from it.

    The summary of more than :data:`SUMMARY_PART` groups, where every observable allows it
    (engine.observables.base.summary_in_parts), is computed part by part as it is read
    (:meth:`summary_parts`; :attr:`warnings` are complete once it has been read); else it is computed
    for all groups at once, here, or where ``summary`` is False when it is first read (statistics made
    for the rows, or for one part of a run's summary: engine.finishing).
    ``replicated`` says whether the run has replicas where these are the statistics of some of its
    groups (engine.groups.Groups; None: told from these groups).
    """

    def __init__(self, res: EnsembleResult, acc: np.ndarray, observers: Observers, group: np.ndarray,
                 replica: np.ndarray, energy: np.ndarray, params: pd.DataFrame | None = None,
                 fit: FitConfig = FitConfig(), replicated: bool | None = None, summary: bool = True):
        self.readouts = observers.readouts(acc, res)
        for r in self.readouts:  # before any summary or rows are read: rows may resample as the fits do
            r.fit = fit
        self.trajectories = trajectories_table(res, group, replica, energy, self.readouts)
        self.groups = groups = Groups(group, res.status == 0, replicated)
        self._fit, self._energy = fit, groups.mean_all(np.asarray(energy, float))
        self._params = _rows_by_group(params, groups.ids) if params is not None and groups.ids.size else None
        self.parts_allowed = all(summary_in_parts(r) for r in self.readouts)
        """Whether every observable's summary may be computed part by part of the groups."""
        self._in_parts = len(groups) > SUMMARY_PART and self.parts_allowed
        self._whole = self._summary(slice(0, len(groups))) if summary and not self._in_parts else None

    def _summary(self, sel: slice) -> pd.DataFrame:
        """The summary's rows of the groups at positions ``sel`` (all of them, or a part)."""
        whole = sel == slice(0, len(self.groups))
        groups = self.groups if whole else self.groups.part(sel.start, sel.stop)
        summary = {"group": groups.ids.astype(np.int64, copy=False), "energy": self._energy[sel],
                   "n_trajectories": groups.size.astype(np.int64, copy=False),
                   "n_excluded": (groups.size - groups.n_ok).astype(np.int64)}
        for r in self.readouts:
            summary.update(r.group_summary(groups, self._fit, summary))
        if self._params is not None:
            summary.update({name: column if whole else column.iloc[sel].reset_index(drop=True)  # views
                            for name, column in self._params.items() if name not in summary})
        return pd.DataFrame(summary, copy=False)  # the arrays as they are, not copied into 2-D blocks

    def summary_parts(self):
        """The summary, one DataFrame per part of :data:`SUMMARY_PART` groups where it goes in parts, else
        the whole one."""
        if self._whole is None and not self._in_parts:  # made with summary=False: computed now
            self._whole = self._summary(slice(0, len(self.groups)))
        if self._whole is not None:
            yield self._whole
            return
        for sel in self.groups.slices(SUMMARY_PART):
            yield self._summary(sel)

    @property
    def summary(self) -> pd.DataFrame:
        """The whole summary (where it goes in parts, they are joined and kept: asked for whole, it is held)."""
        if self._whole is None:
            parts = list(self.summary_parts())
            self._whole = parts[0] if len(parts) == 1 else pd.concat(parts, ignore_index=True)
        return self._whole

    @property
    def warnings(self) -> list[str]:
        """Statistics that could not be computed, and why, one line each (a line said more than once, by
        several parts or observables, once)."""
        return list(dict.fromkeys(line for r in self.readouts for line in r.warnings()))

    def tables_with_rows(self) -> list[str]:
        return sorted({t for r in self.readouts for t in r.tables()})

    def rows(self, name: str):
        """The rows of table ``name``, one DataFrame per slice of groups, group by group (the parts of
        two observables writing the same table interleaved per group, as in one loop over groups)."""
        for sel in self.groups.slices(ROW_BLOCK):
            parts = [p for r in self.readouts if name in r.tables()
                     and (p := (r.group_rows(self.groups, sel) if name == r.table else
                                r.extra_rows(name, self.groups, sel))) is not None]
            if not parts:
                continue
            df = pd.concat(parts, ignore_index=True) if len(parts) > 1 else parts[0]
            if len(parts) > 1:
                df = df.iloc[np.argsort(df["group"].to_numpy(), kind="stable")].reset_index(drop=True)
            yield df

    def table(self, name: str) -> pd.DataFrame:
        parts = list(self.rows(name))
        return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()

    def tables(self) -> Tables:
        return Tables(summary=self.summary, trajectories=self.trajectories, msd=self.table("msd"),
                      bouts=self.table("bouts"), swim=self.table("swim"), warnings=self.warnings)


def group_tables(res: EnsembleResult, acc: np.ndarray, observers: Observers, group: np.ndarray,
                 replica: np.ndarray, energy: np.ndarray, params: pd.DataFrame | None = None,
                 fit: FitConfig = FitConfig()) -> Tables:
    """The summary, trajectories, msd and bouts tables in memory (:class:`GroupStatistics`).  The
    series and poincare tables come from what the host drained (engine.observables.series,
    engine.observables.poincare)."""
    return GroupStatistics(res, acc, observers, group, replica, energy, params, fit).tables()
