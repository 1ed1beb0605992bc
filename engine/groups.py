"""Trajectories by group, for statistics vectorised over groups.

A *group* is one initial condition and its replicas.  :class:`Groups` sorts the good trajectories
(status 0) by group once; every per-group sum, mean and the blocks of equal-sized groups that the
bootstrap needs are then array operations, linear in the number of trajectories (no Python loop over
groups, no scan of all trajectories per group).
"""
from __future__ import annotations

import numpy as np


class Groups:
    """``ids`` (G,) the sorted distinct group ids; ``size`` (G,) trajectories per group; ``n_ok`` (G,)
    good trajectories per group; ``has_members`` = n_ok > 0."""

    def __init__(self, group: np.ndarray, ok: np.ndarray):
        self.ids, self.inverse = np.unique(np.asarray(group), return_inverse=True)
        self.inverse = self.inverse.reshape(-1)
        g = self.ids.size
        self.size = np.bincount(self.inverse, minlength=g)
        good = np.flatnonzero(ok)
        self.order = good[np.argsort(self.inverse[good], kind="stable")]  # good trajectories, by group
        self.n_ok = np.bincount(self.inverse[good], minlength=g)
        self.starts = np.concatenate([[0], np.cumsum(self.n_ok)[:-1]]).astype(np.int64)
        self.has_members = self.n_ok > 0

    def __len__(self) -> int:
        return self.ids.size

    def sum(self, values: np.ndarray) -> np.ndarray:
        """Per-group sum over the good trajectories of ``values`` (N, ...) -> (G, ...); 0 for a group
        without any."""
        values = np.asarray(values)
        out = np.zeros((len(self),) + values.shape[1:], dtype=np.result_type(values.dtype, np.float64))
        if self.order.size:
            sums = np.add.reduceat(values[self.order], self.starts[self.has_members], axis=0)
            out[self.has_members] = sums
        return out

    def mean(self, values: np.ndarray) -> np.ndarray:
        """Per-group mean over the good trajectories; NaN for a group without any."""
        s = self.sum(values)
        n = self.n_ok.reshape((-1,) + (1,) * (s.ndim - 1))
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(n > 0, s / np.maximum(n, 1), np.nan)

    def mean_all(self, values: np.ndarray) -> np.ndarray:
        """Per-group mean over all trajectories (good or not) of a 1-D array."""
        return np.bincount(self.inverse, weights=values, minlength=len(self)) / self.size

    def blocks(self):
        """(group positions (g,), member trajectory indices (g, n)) for each n of good trajectories per
        group that occurs (groups without any are left out)."""
        for n in np.unique(self.n_ok[self.has_members]):
            where = np.flatnonzero(self.n_ok == n)
            yield where, self.order[self.starts[where][:, None] + np.arange(n)]

    def masked(self, values: np.ndarray) -> np.ndarray:
        """``values`` (G,) with NaN for the groups without good trajectories (float where needed)."""
        if self.has_members.all():
            return values
        return np.where(self.has_members, values, np.nan)
