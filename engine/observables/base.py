"""The observable protocol, the registry and the one function that lays out accumulator columns.

An *observable* is one statistic the kernel records while it integrates (the MSD, bouts, a strobed
series, ...).  Everything about it lives in one module of :mod:`engine.observables`: its config (a
frozen pydantic model in physical units, every default stated once; it is also the study file's
``[observe.<name>]`` section), :meth:`Observable.build`, which makes its kernel part for a sample
interval (importing Taichi code lazily), and its read-back into table rows (:class:`Readout`).

Subclassing :class:`Observable` with a ``name`` registers it: :class:`engine.observables.ObserveConfig`
accepts it under that name, the ensemble gives its kernel part columns, and :mod:`engine.tables`
merges its rows.  Registration order is column order.
"""
from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np
import pandas as pd
from pydantic import BaseModel, ConfigDict, model_serializer

REGISTRY: dict[str, type["Observable"]] = {}
"""name -> config class, in registration (column) order."""


def finite(values):
    """Validator body: every entry finite (None allowed)."""
    for x in values if isinstance(values, (list, tuple)) else [values]:
        if x is not None and not math.isfinite(x):
            raise ValueError("must be finite (no NaN or inf)")
    return values


def nan_reduce(reduce, values: np.ndarray, axis: int) -> np.ndarray:
    """``reduce(values)``, a NaN-ignoring NumPy reduction along ``axis`` (np.nanmean, np.nanquantile, ...),
    with NaN where every value along ``axis`` is NaN, without the RuntimeWarning NumPy says there: the
    all-NaN slices are reduced as zeros and masked after (the others are reduced as they are, so the
    same numbers), where ``warnings.catch_warnings`` would change the process's warning filters, which
    is not safe while the tables are fitted in several threads."""
    empty = np.isnan(values).all(axis=axis)
    filled = np.where(np.expand_dims(empty, axis), 0.0, values) if empty.any() else values
    return np.where(empty, np.nan, reduce(filled))


class Strict(BaseModel):
    """Frozen, unknown keys rejected, and one finite-number rule for every float of every section and
    observable config (NaN and inf refused, inside lists too): the base of them all."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    quiet_defaults: ClassVar[tuple[str, ...]] = ()
    """Keys added after runs were stored: dumped (and so fingerprinted, for ``--resume``, and shown by a
    comparison) only when set away from their default, so a study that does not use one reads as
    before the key existed."""

    @model_serializer(mode="wrap")
    def _without_quiet_defaults(self, handler):
        data = handler(self)
        for key in self.quiet_defaults:
            if getattr(self, key) == type(self).model_fields[key].default:
                data.pop(key, None)
        return data


class Observable(Strict):
    """Base of every observable's config.  Subclasses set ``name`` and override what they record."""

    name: ClassVar[str]
    quiet_when_off: ClassVar[bool] = False
    """An observable added after runs were stored: left out of a study's ``[observe]`` dump when off
    (Strict.quiet_defaults of engine.study's ObserveSection)."""
    drains: ClassVar[bool] = False
    """Whether its kernel part records more than fits between launches (a kept series, crossings): the
    host drains it after every launch (engine.kernels.observers.Drain), its columns are a buffer, not
    statistics, and ``drained_table(parts, run, params, sample_dt)`` makes its table from what each
    chunk of a run drained."""

    @classmethod
    def __pydantic_init_subclass__(cls, **kwargs):
        super().__pydantic_init_subclass__(**kwargs)
        if "name" in cls.__dict__:
            if cls.name in REGISTRY and REGISTRY[cls.name].__qualname__ != cls.__qualname__:
                raise ValueError(f"observable name {cls.name!r} is taken by {REGISTRY[cls.name].__qualname__}")
            REGISTRY[cls.name] = cls

    def build(self, sample_dt: float, params):
        """The kernel part (an engine.kernels.observers.Observer) for sample interval ``sample_dt``
        and the model ``params`` (engine.model.Parameters)."""
        raise NotImplementedError

    def check_run(self, duration: float, sample_dt: float, observe) -> None:
        """Raise ValueError (one line, naming the key) if this config cannot give its statistics on a run
        of ``duration`` sampled every ``sample_dt`` beside the other observables of ``observe`` (the
        run's ObserveConfig): checked before anything is integrated, so that no finished integration is
        lost to a fit (a segment longer than the run, a fit window without two lags).  The default
        checks nothing."""

    def resolved(self, sample_dt: float) -> dict:
        """The settings as a run uses them, for its manifest (engine.store.Manifest.fits): every key of
        the config with its defaults filled in, and what they resolve to on the sample grid.  A stored run
        then reads the same after the code changes (its fit window is not recomputed from today's
        defaults).  Subclasses add what they resolve."""
        return self.model_dump(mode="json")

    def readout(self, kernel, acc: np.ndarray, result, sample_dt: float) -> "Readout":
        """Per-trajectory read-back of the kernel part's columns of ``acc`` (N, columns) at the end of
        ``result`` (an engine.results.EnsembleResult)."""
        raise NotImplementedError


class Readout:
    """What one observable contributes to the tables (engine.tables): per-trajectory columns, and for
    all groups at once (an engine.groups.Groups) summary columns and rows of its own table."""

    table: ClassVar[str | None] = None
    """Name of the stored table its group rows go to (None: summary only)."""
    extra_tables: ClassVar[tuple[str, ...]] = ()
    """Further tables it writes, each from :meth:`extra_rows`."""
    summary_in_parts: ClassVar[bool] = False
    """Whether its :meth:`group_summary` may be computed part by part of the groups (engine.tables: a
    large run's summary is written as its parts are fitted): true where each group's columns depend on
    the group and its GROUP_BLOCK slice only (engine.groups.Groups.part) and its rows do not depend on
    its summary; a readout that keeps no summary of its own (:meth:`group_summary` not overridden) is
    taken as such (:func:`summary_in_parts`)."""

    fit: Any = None
    """The run's fit settings (engine.analysis.FitConfig), told by engine.tables.GroupStatistics before any
    summary or rows are read (rows that resample use its bootstrap, whether or not the summary was fitted)."""

    def tables(self) -> tuple[str, ...]:
        return ((self.table,) if self.table is not None else ()) + self.extra_tables

    def extra_rows(self, name: str, groups, sel: slice) -> pd.DataFrame | None:
        """Rows of its extra table ``name`` for the groups in ``sel``, as :meth:`group_rows`."""
        return None

    def trajectory_columns(self) -> dict[str, np.ndarray]:
        return {}

    def group_summary(self, groups, fit: Any, summary: dict) -> dict[str, np.ndarray]:
        """Summary columns, arrays (G,) over ``groups`` (NaN for a group without good trajectories);
        ``summary`` holds the columns earlier observables already gave."""
        return {}

    def group_rows(self, groups, sel: slice) -> pd.DataFrame | None:
        """Rows of its table for the groups in ``sel`` (a slice of group positions) that have good
        trajectories, group by group."""
        return None

    def warnings(self) -> list[str]:
        """Lines saying which statistics could not be computed and why (their columns are NaN); the
        runner records them in the manifest beside the run's other warnings."""
        return []


def summary_in_parts(readout: Readout) -> bool:
    """Whether ``readout``'s summary columns may be computed part by part (:attr:`Readout.summary_in_parts`)."""
    return readout.summary_in_parts or type(readout).group_summary is Readout.group_summary


MAX_SAMPLES = 2**31 - 1
"""Sample intervals a window, segment or lag may span at most (int32 on the device)."""


def check_sample_count(duration: float, sample_dt: float) -> None:
    """Refuse a run of more than MAX_SAMPLES sample points (the device counts them in 32 bits)."""
    n = duration / sample_dt
    if n > MAX_SAMPLES:
        raise ValueError(f"duration = {duration:g} is {n:.3g} sample points of dt * sample_stride = {sample_dt:g}; at "
                         f"most {MAX_SAMPLES} ({MAX_SAMPLES * sample_dt:.3g} time units) fit the device's 32-bit "
                         "counters: use a larger sample_stride or split the run")


def whole_samples(name: str, time: float, sample_dt: float, minimum: int = 1) -> int:
    """``time`` in sample intervals; it must be a whole multiple (>= minimum) of ``sample_dt``."""
    n = round(time / sample_dt)
    if n > MAX_SAMPLES:
        raise ValueError(f"{name} = {time:g} is {n:.3g} sample intervals; at most {MAX_SAMPLES} ({MAX_SAMPLES * sample_dt:.3g} "
                         "time units) fit the device's 32-bit counters")
    if n < minimum or abs(n * sample_dt - time) > 1e-6 * max(time, sample_dt):
        raise ValueError(f"{name} = {time:g} must be a whole multiple (>= {minimum}) of the sample interval "
                         f"{sample_dt:g} (dt * sample_stride)")
    return n


def lags_in_window(name: str, lags: np.ndarray, window) -> None:
    """Refuse a fit ``window`` that holds fewer than two of the run's ``lags`` (time units)."""
    inside = int(((lags >= window[0]) & (lags <= window[1])).sum())
    if inside < 2:
        raise ValueError(f"{name} = [{window[0]:g}, {window[1]:g}] holds {inside} of this run's lags "
                         f"({lags.min():g} .. {lags.max():g}); a fit needs two: widen the window or run longer")


def assign_offsets(kernels, lanes: int) -> tuple:
    """Give each kernel part its first accumulator column (in order) and the lane count; the one place
    the column layout is decided.  Returns the bound parts."""
    offset, bound = 0, []
    for k in kernels:
        bound.append(k.bind(offset, lanes))
        offset += k.n_columns
    return tuple(bound)


def n_columns(kernels) -> int:
    return sum(k.n_columns for k in kernels)
