"""Trajectories by group, for statistics vectorised over groups.

A *group* is one initial condition and its replicas.  :class:`Groups` sorts the good trajectories
(status 0) by group once; every per-group sum, mean and the blocks of equal-sized groups that the
bootstrap needs are then array operations, linear in the number of trajectories (no Python loop over
groups, no scan of all trajectories per group).  Work on many groups goes in slices of
:data:`GROUP_BLOCK` groups (:meth:`Groups.slices`), so temporaries stay bounded whatever the run size.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from . import rowblocks

GROUP_BLOCK = 1 << 13
"""Groups per slice of per-group work: small enough for the fits' temporaries to stay in cache (8192
groups fit 2.5x faster per group than 2e5 at once, measured), large enough to amortise NumPy's calls."""

def unique_rows(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(values, axis=0, return_inverse=True)`` for a 2-D float array, by hashing instead of a
    sort of whole rows: (distinct rows in lexicographic order, the index of each row's among them).

    Each column is factorised (pandas' hash table, linear time) and the codes are combined column by
    column, re-factorised after each so they stay below the row count; sorted factorisation keeps the
    lexicographic order.  For finite rows it is np.unique's answer (tested); -0.0 counts as 0.0 (np.unique
    returns -0.0 where such a row came first) and NaN as one value (np.unique keeps NaN rows apart).  A million rows
    of six columns take ~0.3 s, against ~5 s for np.unique's row sort; a column of one value orders nothing
    and is skipped (a map's rays: 7 columns, 6 of them constant)."""
    values = np.asarray(values, dtype=float) + 0.0  # -0.0 + 0.0 is 0.0
    code = np.zeros(values.shape[0], np.int64)
    for column in values.T:
        if column.size and np.all(column == column[0]):
            continue
        c, distinct = pd.factorize(column, sort=True, use_na_sentinel=False)
        code, _ = pd.factorize(code * len(distinct) + c, sort=True)
    first = np.full(code.max() + 1 if code.size else 0, values.shape[0], np.int64)
    np.minimum.at(first, code, np.arange(values.shape[0]))
    return values[first], code


class Groups:
    """``ids`` (G,) the sorted distinct group ids; ``size`` (G,) trajectories per group; ``n_ok`` (G,)
    good trajectories per group; ``has_members`` = n_ok > 0."""

    def __init__(self, group: np.ndarray, ok: np.ndarray, replicated: bool | None = None):
        self.ids, self.inverse = np.unique(np.asarray(group), return_inverse=True)
        self.inverse = self.inverse.reshape(-1)
        g = self.ids.size
        self.size = np.bincount(self.inverse, minlength=g)
        good = np.flatnonzero(ok)
        self.order = good[np.argsort(self.inverse[good], kind="stable")]  # good trajectories, by group
        self.n_ok = np.bincount(self.inverse[good], minlength=g)
        self.starts = np.concatenate([[0], np.cumsum(self.n_ok)]).astype(np.int64)  # G + 1 offsets into order
        self.has_members = self.n_ok > 0
        self.all_have_members = bool(self.has_members.all())
        """Whether every group of the run has good trajectories (a part's says the whole's: a column's dtype
        is decided by it, the same in every part)."""
        self.replicated = bool(self.size.max() >= 2) if replicated is None and g else bool(replicated)
        """Whether the run has groups of two or more trajectories (replicas): a table's columns over them (the
        msd's standard error) are decided by it, the same in every part and in the groups of some of the run's
        trajectories (``replicated`` given: the whole run's)."""
        self._in_order = bool(self.order.size == self.inverse.size and np.all(self.order == np.arange(self.order.size)))
        self._one_each = bool(self.inverse.size == g and np.all(self.inverse[1:] > self.inverse[:-1]))  # inverse = 0 .. g - 1

    def __len__(self) -> int:
        return self.ids.size

    def part(self, a: int, b: int) -> "Groups":
        """The groups at positions a .. b as a Groups of their own, at positions 0 .. b - a (their
        trajectories keep their indices into the run's arrays): what a summary computed part by part
        reads (engine.tables).  With a and b on :data:`GROUP_BLOCK` boundaries its slices are the whole's,
        so per-slice work (the bootstrap's draws among it) gives the same numbers.  The per-trajectory
        lookups (``inverse``, :meth:`mean_all`) are the whole's only: a part has none."""
        p = object.__new__(Groups)
        p.ids, p.size, p.n_ok, p.has_members = self.ids[a:b], self.size[a:b], self.n_ok[a:b], self.has_members[a:b]
        p.starts = self.starts[a:b + 1]  # offsets into the whole's order
        p.order, p._in_order, p._one_each, p.inverse = self.order, self._in_order, False, None
        p.all_have_members, p.replicated = self.all_have_members, self.replicated
        return p

    def slices(self, block: int | None = None):
        """Consecutive slices of at most ``block`` (default :data:`GROUP_BLOCK`) group positions, covering
        all groups."""
        block = block or GROUP_BLOCK
        return [slice(a, min(a + block, len(self))) for a in range(0, len(self), block)]

    def each_slice(self, work) -> list:
        """``work(sel)`` for every slice of groups, on all cores (engine.rowblocks.each); results in slice
        order.  Each slice's work is independent of the others (disjoint groups), so the results do not
        depend on the threads."""
        return rowblocks.each(work, self.slices())

    def sum(self, values: np.ndarray, sel: slice = slice(None)) -> np.ndarray:
        """Per-group sum over the good trajectories of ``values`` (N, ...) for the groups in ``sel`` ->
        (g, ...); 0 for a group without any.  Trajectories already in group order are not gathered, and
        where each group has one, its values are returned as they are (a view: do not modify it)."""
        a, b, _ = sel.indices(len(self))
        lo, hi = self.starts[a], self.starts[b]
        has = self.has_members[a:b]
        values = np.asarray(values)
        if self._in_order and hi - lo == b - a:  # one good trajectory per group, in order: the values themselves
            return values[lo:hi].astype(np.result_type(values.dtype, np.float64), copy=False)
        out = np.zeros((b - a,) + values.shape[1:], dtype=np.result_type(values.dtype, np.float64))
        if hi > lo:
            taken = values[lo:hi] if self._in_order else values[self.order[lo:hi]]
            out[has] = np.add.reduceat(taken, self.starts[a:b][has] - lo, axis=0)
        return out

    def mean(self, values: np.ndarray, sel: slice = slice(None)) -> np.ndarray:
        """Per-group mean over the good trajectories; NaN for a group without any."""
        s = self.sum(values, sel)
        n = self.n_ok[sel].reshape((-1,) + (1,) * (s.ndim - 1))
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(n > 0, s / np.maximum(n, 1), np.nan)

    def mean_all(self, values: np.ndarray) -> np.ndarray:
        """Per-group mean over all trajectories (good or not) of a 1-D array; where each group is one
        trajectory, in order (a map's cells), the values themselves (a view: do not modify it)."""
        if self.inverse is None:
            raise ValueError("Groups.mean_all: a part of the groups has no per-trajectory lookup; take the whole's")
        if self._one_each:  # the bincount's 0.0 + x / 1: x itself, but for -0.0 (+0.0 there; no energy is)
            return np.asarray(values).astype(np.float64, copy=False)
        return np.bincount(self.inverse, weights=values, minlength=len(self)) / self.size

    def blocks(self, sel: slice = slice(None)):
        """(group positions (g,), member trajectory indices (g, n)) for each n of good trajectories per
        group that occurs among the groups in ``sel`` (groups without any are left out)."""
        a, b, _ = sel.indices(len(self))
        n_ok = self.n_ok[a:b]
        for n in np.unique(n_ok[n_ok > 0]):
            where = a + np.flatnonzero(n_ok == n)
            yield where, self.order[self.starts[where][:, None] + np.arange(n)]

    def masked(self, values: np.ndarray) -> np.ndarray:
        """``values`` (G,) with NaN for the groups without good trajectories (float where some group of the
        run has none: the same dtype in every part)."""
        if self.all_have_members:
            return values
        return np.where(self.has_members, values, np.nan)
