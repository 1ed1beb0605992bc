"""A run's chunks as they finish: their final states gathered into the run's arrays, and the row tables
of the groups they complete fitted and written while other chunks still integrate.

:class:`Gather` puts every chunk's final state into one engine.results.RunArrays in the run's
accumulator layout, chunk by chunk, each released once copied, with what the draining observables kept.

:class:`RowsAhead` is for a run whose chunks integrate in other processes (a Dask cluster,
engine.executors.DaskExecutor): each chunk is gathered as soon as it finishes (its last slice returns
its final state), and the groups whose trajectories are now all in hand -- up to the first group that
is not, in whole engine.tables.ROW_BLOCK's of groups, so that every table keeps group order and the row
groups it would have had -- have the rows of their tables (msd, bouts, lyapunov_time, ergodicity, ...) fitted in a
worker thread and written by a thread per table while the integration goes on.  A group's rows depend
on its own trajectories only (sums over its good trajectories in trajectory order; resamples drawn
alike for every block of groups; the run-wide choices, such as the msd's standard error in a run with
replicas, told from the whole plan), so they are the bits the whole run's statistics give (tested).
The summary of a run of more than engine.tables.SUMMARY_PART groups, where every observable allows
it in parts (engine.observables.base.summary_in_parts), is fitted the same way, part by part as its
groups come in hand, and held: a column's dtype depends on every group of the run (a flag is boolean,
a count an integer, only where every group kept a trajectory: engine.groups.Groups.masked), so the
parts are written at the end, each cast to the whole run's dtypes (a boolean flag to 1.0 / 0.0, an
integer count to its float: the values the whole run's summary has).  The trajectories table, and the
summary of other runs, are computed from the whole run at the end, as before.

In this process the integration cannot be overlapped: Taichi 1.7.4 holds Python's GIL through a kernel
launch (``python -m benchmarks.gil_during_launch``: a Python thread gets under 1% of its speed while a
kernel runs), so a fitting thread would wait for the slice to end.  The local executor's run fits its
tables at the end (engine.runner).
"""
from __future__ import annotations

import gc
import queue
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from .results import Checkpoint, RunArrays
from .tables import ROW_BLOCK, SUMMARY_PART, GroupStatistics

COLLECT_BYTES = 1 << 26
"""Device bytes of released chunks after which a garbage collection runs (Taichi's arrays of a released
ensemble are freed only by one: 0.54 GB of the 1e6-cell map's peak; a collection costs tens of
milliseconds, too much to pay after each of many small chunks, so the bytes of several small ones are
counted together)."""


def holds_the_run(prep, spec, chunk_columns: int, columns: np.ndarray, n_columns: int) -> bool:
    """Whether chunk ``spec`` is the whole run as the fits read it: every trajectory in run order, and its
    ``chunk_columns`` accumulator columns exactly the run's layout (``columns``, the chunk's picked for the
    run, are 0 .. n_columns - 1 in order, and there are no others: no kept series' buffer), so that its
    device memory, re-laid in trajectory order, can be the run arrays (engine.results.RunArrays.adopt)
    instead of a copy."""
    n = prep.n_trajectories
    return (len(prep.chunks) == 1 and spec.trajectories.size == n and np.array_equal(spec.trajectories, np.arange(n))
            and chunk_columns == n_columns and np.array_equal(columns, np.arange(n_columns)))


class Gather:
    """Every chunk's final state as one engine.results.RunArrays (``arrays``) in the accumulator layout of
    ``run_observers``, chunk by chunk as :meth:`add` is given them, with what the draining observables kept
    (``drained``: name -> [(trajectories, points)], chunk by chunk) and how many records they dropped
    (``dropped``: name -> count).  A run of one chunk in run order needs no copy: its device memory (on
    the CPU arch, or a checkpoint's arrays) is re-laid in trajectory order and becomes the run arrays (the
    1e6-cell map: 0.54 GB less at the peak).  A released chunk's memory is collected with the next
    COLLECT_BYTES of released ones, before the next chunk is copied."""

    def __init__(self, prep, run_observers):
        self.prep, self.run_observers = prep, run_observers
        self.arrays: RunArrays | None = None
        self.drained: dict[str, list] = {}
        self.dropped: dict[str, int] = {}
        self.gathered: set[int] = set()
        self._released = 0

    def add(self, spec, state) -> None:
        """Copy chunk ``spec``'s final ``state`` (its live ensemble, or a Checkpoint) into the run arrays;
        the caller lets ``state`` go afterwards."""
        if self._released >= COLLECT_BYTES:
            gc.collect()  # the released ensembles' Taichi arrays sit in reference cycles: freed as the copy grows
            self._released = 0
        prep, it = self.prep, self.prep.study.integrate
        chunk_observers = spec.observe.build(it.sample_dt, prep.study.params(), spec.radius is not None)
        columns = chunk_observers.standard_columns()
        live = not isinstance(state, Checkpoint)
        if live:  # its arrays as views of their own memory (None on a GPU), what its drains kept
            device = state.host_arrays()
            points = {name: d.points() for name, d in state.drains.items()}
            lost = {name: d.dropped for name, d in state.drains.items() if d.dropped is not None}
        else:
            device = {k: getattr(state, k) for k in Checkpoint.DEVICE}
            points, lost = state.drained, state.dropped
        n_columns = self.run_observers.n_columns
        adopted = None  # the chunk's memory becomes the run arrays where it holds the whole run
        if device is not None and holds_the_run(prep, spec, chunk_observers.n_columns, columns, n_columns):
            adopted = RunArrays.adopt(device, prep.n_trajectories, prep.study.radius)
        if adopted is not None:
            self.arrays = adopted
        else:  # copied block by block: the device state and this one copy, no checkpoint-sized copy between
            if self.arrays is None:
                self.arrays = RunArrays(prep.n_trajectories, n_columns, prep.study.radius)
            if live:
                state.copy_into(self.arrays, spec.trajectories, columns)
            else:
                self.arrays.add(spec.trajectories, state, columns)
            self._released += len(spec.trajectories) * self.run_observers.bytes_per_trajectory()
        for name, pts in points.items():  # what the observables that drain kept, chunk by chunk
            self.drained.setdefault(name, []).append((spec.trajectories, pts))
        for name, n in lost.items():
            self.dropped[name] = self.dropped.get(name, 0) + int(n)
        self.gathered.add(spec.index)


class RowsAhead:
    """The row tables of a run of several chunks, fitted and written as its chunks finish (module doc).

    :meth:`add` (in the thread that drives the run) gathers a finished chunk and hands the groups it
    completed to the fitting thread; :meth:`close` fits what is left, waits for the writers and says
    how long the fitting and the writing were busy (``fit_s``, ``store_s``); :meth:`abort` stops both
    and leaves no table behind.  ``groups_ahead`` counts the groups handed over before the last chunk
    finished: the rows fitted while the integration went on."""

    def __init__(self, prep, run_observers, fit, store, path):
        self.prep, self.run_observers, self.fit = prep, run_observers, fit
        self.gather = Gather(prep, run_observers)
        ids, position = np.unique(prep.group, return_inverse=True)
        self._position = position.reshape(-1)
        self._by_group = np.argsort(self._position, kind="stable")  # trajectories, group after group
        sizes = np.bincount(self._position, minlength=ids.size)
        self._starts = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        self._missing = sizes.copy()  # per group: trajectories not gathered yet
        self._replicated = bool(sizes.size and sizes.max() >= 2)  # the whole run's (engine.groups.Groups)
        self.handed = 0  # groups handed to the fitting thread, in group order
        self.summarised = 0  # groups whose summary part was handed over
        self._summaries = []  # futures of (summary part, warnings), or None where parts are not allowed
        self._parts_allowed = None  # whether every observable's summary goes in parts: told by the first statistics
        self.groups_ahead = 0
        self.fit_s = 0.0
        self._writers = TableWriters(store, path)
        self._fitting = ThreadPoolExecutor(1, thread_name_prefix="rows-ahead")
        self._jobs = []

    @property
    def store_s(self) -> float:
        return self._writers.busy

    def add(self, spec, state) -> None:
        """Gather chunk ``spec``'s final ``state`` and hand the groups it completed to the fitting thread."""
        self._raise_failed()
        self.gather.add(spec, state)
        self._missing -= np.bincount(self._position[spec.trajectories], minlength=self._missing.size)
        n = self._missing.size
        waiting = np.flatnonzero(self._missing[self.handed:])
        complete = self.handed + int(waiting[0]) if waiting.size else n  # groups 0 .. complete - 1 are in hand
        end = complete if complete == n else self.handed + (complete - self.handed) // ROW_BLOCK * ROW_BLOCK
        if end > self.handed:
            self._hand(self.handed, end)
        if n > SUMMARY_PART:  # the summary's whole parts now in hand, and the last one once every group is
            last = n if complete == n else complete // SUMMARY_PART * SUMMARY_PART
            for a in range(self.summarised, last, SUMMARY_PART):
                self._summaries.append(self._fitting.submit(self._fit_summary, a, min(a + SUMMARY_PART, n)))
            self.summarised = max(self.summarised, last)
        if len(self.gather.gathered) < len(self.prep.chunks):
            self.groups_ahead = self.handed

    def close(self) -> None:
        """Finish every row table, once every chunk was added; the first error of the fitting or of a
        writer is raised here."""
        if self.handed < self._missing.size:
            raise RuntimeError(f"RowsAhead.close: {self._missing.size - self.handed} groups still wait for their "
                               "chunks")
        self._fitting.shutdown(wait=True)
        try:
            for job in self._jobs + self._summaries:
                job.result()
        except BaseException:
            self._writers.abort()
            raise
        self._writers.close()

    @property
    def has_summary(self) -> bool:
        """Whether the summary was fitted here, part by part (a run of more than SUMMARY_PART groups whose
        observables all allow it): :meth:`summary_parts` has it, once every chunk was added."""
        return bool(self._summaries) and self.summarised == self._missing.size and \
            all(job.result() is not None for job in self._summaries)

    def summary_parts(self, all_have_members: bool):
        """The summary's parts as the whole run has them (``all_have_members``: the run's
        engine.groups.Groups.all_have_members): where some group of the run kept no trajectory, every part
        takes the dtypes of a part with such a group (a flag float, a count float)."""
        parts = [job.result()[0] for job in self._summaries]
        dtypes = None if all_have_members else next(
            p.dtypes for p in parts if (p.n_excluded.to_numpy() == p.n_trajectories.to_numpy()).any())
        for part in parts:
            cast = {} if dtypes is None else {c: dtypes[c] for c in part.columns if part[c].dtype != dtypes[c]}
            yield part.astype(cast) if cast else part

    @property
    def summary_warnings(self) -> list[str]:
        """The summary parts' warnings, each line once."""
        return list(dict.fromkeys(line for job in self._summaries for line in job.result()[1]))

    def abort(self) -> None:
        """Stop: the fitting thread after its current slice, the writers without leaving a table."""
        for job in self._jobs:
            job.cancel()
        self._writers.abort()  # a fitting job blocked on a writer's full queue is let go by it
        self._fitting.shutdown(wait=True)

    def _raise_failed(self) -> None:
        for job in self._jobs:
            if job.done() and job.exception() is not None:
                raise job.exception()

    def _hand(self, a: int, b: int) -> None:
        self._jobs.append(self._fitting.submit(self._fit_rows, a, b))
        self.handed = b

    def _statistics(self, a: int, b: int, **given) -> GroupStatistics:
        """The statistics of the groups at positions a .. b, all of whose trajectories are gathered."""
        prep, it = self.prep, self.prep.study.integrate
        rows = np.sort(self._by_group[self._starts[a]:self._starts[b]])
        if rows.size and rows[-1] - rows[0] == rows.size - 1:
            rows = slice(int(rows[0]), int(rows[-1]) + 1)  # consecutive trajectories: views, no copy
        part = self.gather.arrays.rows(rows)
        res = part.result(it.n_steps // it.sample_stride, it.sample_stride, it.dt)
        stats = GroupStatistics(res, part.acc, self.run_observers, prep.group[rows], prep.replica[rows],
                                prep.energy[rows], fit=self.fit, replicated=self._replicated, summary=False, **given)
        self._parts_allowed = stats.parts_allowed
        return stats

    def _fit_summary(self, a: int, b: int):
        """The summary of the groups at positions a .. b (a part of SUMMARY_PART groups: its fits' slices are
        the whole run's) and its warnings; None where an observable's summary needs the whole run."""
        if self._parts_allowed is False:  # told by the rows' statistics, fitted before (one thread, in order)
            return None
        t = time.time()
        stats = self._statistics(a, b, params=self.prep.groups)
        out = (stats.summary, stats.warnings) if stats.parts_allowed else None
        self.fit_s += time.time() - t
        return out

    def _fit_rows(self, a: int, b: int) -> None:
        """The rows of every table for the groups at positions a .. b, all of whose trajectories are
        gathered, to the writers (in the fitting thread)."""
        t = time.time()
        stats = self._statistics(a, b)
        for name in stats.tables_with_rows():
            for df in stats.rows(name):
                self.fit_s += time.time() - t
                self._writers.put(name, df)
                t = time.time()
        self.fit_s += time.time() - t


class _Aborted(Exception):
    """Raised into a table's writer to stop it without a table."""


class TableWriters:
    """One thread per table writing the parts it is given as they come (engine.store.Store.write_table:
    the table appears whole, or not at all), so that several tables grow at once.  ``busy`` is the
    writers' time spent writing, not waiting for parts."""

    _DONE = object()
    DEPTH = 2
    """Parts waiting per table: the fitting runs this far ahead of a writer, and no further."""

    def __init__(self, store, path):
        self.store, self.path, self.busy = store, path, 0.0
        self._queues: dict[str, queue.Queue] = {}
        self._threads: dict[str, threading.Thread] = {}
        self._errors: list[BaseException] = []
        self._lock = threading.Lock()
        self._stopped = False

    def put(self, name: str, df) -> None:
        """Queue a part of table ``name`` (a writer is started for a table's first part); a writer's error
        is raised here, and _Aborted once the writers were stopped (the fitting stops with it)."""
        with self._lock:
            if self._stopped:
                raise _Aborted()
            if name not in self._queues:
                self._queues[name] = queue.Queue(self.DEPTH)
                self._threads[name] = threading.Thread(target=self._write, args=(name,), name=f"write-{name}",
                                                       daemon=True)
                self._threads[name].start()
        self._put(name, df)

    def close(self) -> None:
        """Finish every table; the first writer's error is raised."""
        for name in self._queues:
            self._put(name, self._DONE)
        self._join()
        if self._errors:
            raise self._errors[0]

    def abort(self) -> None:
        """Stop every writer, leaving no table (a writer's own error is dropped: the caller's is the one)."""
        with self._lock:
            self._stopped = True
            queues = dict(self._queues)
        for name, q in queues.items():
            while True:  # make room, then tell it
                try:
                    q.get_nowait()
                except queue.Empty:
                    break
            self._put(name, _Aborted())
        self._join()

    def _put(self, name: str, item) -> None:
        while True:
            if self._errors and not isinstance(item, _Aborted) and item is not self._DONE:
                raise self._errors[0]
            if not self._threads[name].is_alive():
                return
            try:
                self._queues[name].put(item, timeout=0.1)
                return
            except queue.Full:
                continue

    def _join(self) -> None:
        for thread in self._threads.values():
            thread.join()

    def _write(self, name: str) -> None:
        q, t0, waited = self._queues[name], time.time(), 0.0

        def parts():
            nonlocal waited
            while True:
                t = time.time()
                item = q.get()
                waited += time.time() - t
                if item is self._DONE:
                    return
                if isinstance(item, _Aborted):
                    raise item
                yield item

        try:
            self.store.write_table(self.path, name, parts(), allow_empty=True)
        except _Aborted:
            pass
        except BaseException as e:
            self._errors.append(e)
        finally:
            with self._lock:
                self.busy += time.time() - t0 - waited
