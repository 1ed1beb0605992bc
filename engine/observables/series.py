"""A strobed series of theta1 and the six position components, kept for chosen trajectories.

Every ``stride`` (time) the kernel appends theta1, x1, y1, x2, y2, x3, y3 (on the sphere theta, the
orientation, and x1, y1, z1, ..., z3) to a per-trajectory buffer
of ``capacity`` points, which the host drains after each launch (engine.ensemble keeps launches short
enough that it never overflows).  A study keeps the series of the first ``replicas`` replicas (default
replica 0 alone) of its first ``groups`` groups, up to time ``until`` (None: the whole run); the
notebook API keeps it for every trajectory.
Kernel part: engine.kernels.observers.Series.  Table: ``series`` (long format, one row per point).
"""
from __future__ import annotations

from typing import ClassVar

import numpy as np
import pandas as pd
from pydantic import Field

from .base import Observable, Readout, whole_samples

POSITIONS = ("x1", "y1", "x2", "y2", "x3", "y3")
SPHERE_POSITIONS = ("x1", "y1", "z1", "x2", "y2", "z2", "x3", "y3", "z3")
"""The position columns of a series on the sphere (engine.kernels.observers.Series.on_sphere)."""
WIDTH = 1 + len(POSITIONS)
"""Values per point: theta1, then the positions (the plane's; 1 + 9 on the sphere)."""


class SeriesConfig(Observable):
    name: ClassVar[str] = "series"
    drains: ClassVar[bool] = True
    stride: float = Field(default=1.0, gt=0)
    groups: int = Field(default=4, ge=1, le=1000, description="a study keeps the series of the first N groups")
    replicas: int = Field(default=1, ge=1, le=10_000, description="... of their first R replicas (1: replica 0)")
    capacity: int = Field(default=4096, ge=16, le=1 << 20, description="points per trajectory between two drains")
    until: float | None = Field(default=None, gt=0, description="keep the series up to this time (default: all)")

    def build(self, sample_dt, params):
        from ..kernels.observers import Series

        return Series(whole_samples("series.stride", self.stride, sample_dt), self.capacity,
                      None if self.until is None else int(round(self.until / self.stride)))

    def check_run(self, duration, sample_dt, observe):
        whole_samples("series.stride", self.stride, sample_dt)
        if self.stride > duration:
            raise ValueError(f"series.stride = {self.stride:g} is longer than the run (integrate.duration = {duration:g}): "
                             "no point would be kept")

    def readout(self, kernel, acc, result, sample_dt):
        return Readout()  # the points are drained to the host, not accumulated: see table()

    def point_bytes(self, duration: float) -> int:
        """Host bytes per kept trajectory over a run of ``duration``: host copy, checkpoint and table."""
        return int(min(duration, self.until or np.inf) / self.stride) * (1 + len(SPHERE_POSITIONS)) * 8 * 3

    def drained_table(self, parts, run, params, sample_dt: float) -> pd.DataFrame | None:
        """The series table of a run from what each chunk drained: ``parts`` [(the chunk's run trajectory
        indices, its points (n, points, 7))], ``run`` the run's engine.plan.Plan; None if nothing was kept."""
        series = None
        for trajectories, kept in parts:
            if kept.size:
                if series is None:
                    series = np.full((run.n_trajectories,) + kept.shape[1:], np.nan)
                series[trajectories] = kept
        return None if series is None else self.table(series, sample_dt, run.group, run.replica)

    def table(self, series: np.ndarray, sample_dt: float, group: np.ndarray, replica: np.ndarray) -> pd.DataFrame:
        """The long-format table of ``series`` (N, points, 7; on the sphere 10): trajectory, group, replica,
        time, theta and the positions (POSITIONS, or SPHERE_POSITIONS); trajectories that kept none (all
        NaN) are left out."""
        if not series.size:
            return pd.DataFrame()
        keep = ~np.isnan(series[:, :, 0]).all(axis=1)
        values, idx = series[keep], np.flatnonzero(keep)
        step = whole_samples("series.stride", self.stride, sample_dt) * sample_dt
        n, m, _ = values.shape
        df = pd.DataFrame({"trajectory": np.repeat(idx, m), "group": np.repeat(group[idx], m),
                           "replica": np.repeat(replica[idx], m), "time": np.tile(np.arange(1, m + 1) * step, n),
                           "theta": values[:, :, 0].reshape(-1)})
        for j, name in enumerate(POSITIONS if values.shape[2] == WIDTH else SPHERE_POSITIONS):
            df[name] = values[:, :, 1 + j].reshape(-1)
        return df
