"""Executors: where a run's slices are integrated, in this process or on a Dask cluster.

An executor advances chunks slice by slice (``run_slices``), hands over a chunk's state for a checkpoint
(``checkpoint``) and at the end (``final``), and says what it can do through attributes the run loop
reads instead of its type: ``one_slice_at_a_time`` (answer Ctrl-C within a slice), ``resizes_slices``
(towards engine.runner.SLICE_SECONDS), ``holds_states`` (a chunk's live state is never lost, so its
initial state can go once its ensemble is built: ``run_slices(tasks, built)`` calls ``built(index)``
then), ``streams_slices`` (``extend(task)`` adds a task to the running ``run_slices``, so a chunk's next
slice is submitted as soon as its last one returns, with no round of slices to wait for),
``integrates_elsewhere`` (the slices run in other processes, so this one is free to fit and
write the tables of finished chunks meanwhile: engine.finishing.RowsAhead, each finished chunk's state
returned by its last slice, ``run_slices(..., final_at=)``), ``traffic`` (the bytes a cluster moved;
None in process).

* :class:`LocalExecutor`: one slice after another in this process; each chunk's ensemble stays live
  between slices, so a checkpoint is a copy taken only when one is due.
* :class:`DaskExecutor`: a ``dask.distributed.LocalCluster`` of N single-threaded worker processes, or an
  existing cluster; each chunk's ensemble lives on the worker that ran its first slice, and its state
  travels only when a checkpoint is due and once at the end.
"""
from __future__ import annotations

import contextlib
import functools
import logging
import pickle
import signal
import threading
import time

from . import heap
from .errors import RunError, StudyError
from .plan import ChunkSpec
from .results import Checkpoint

LIVENESS_POLL = 5.0
"""Seconds between checks that the workers holding chunks are still there, while slices run."""

SCHEDULER_TIMEOUT = 20.0
"""Seconds to wait for a Dask scheduler (``--scheduler``) before the run fails with one line."""

HANDLED_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
"""Ctrl-C, what SLURM, systemd and docker send, and a closed terminal."""


_live: dict = {}
"""Per process: chunk key -> live Ensemble, so consecutive slices skip the host round trip."""


def advance_chunk(spec: ChunkSpec, ckpt: Checkpoint | None, samples: int, n_steps: int, threads: int | None = None,
                  run_key: str = "", checkpoint: bool = True, built=None):
    """Advance one chunk, now at ``samples`` sample points, by n_steps: its live ensemble in this process
    if there is one at that point, else one rebuilt from ``ckpt`` (None: from the initial states), after
    which ``built()`` (if given) is called, before the ensemble advances.  Returns (samples reached, the
    new Checkpoint or None if ``checkpoint`` is False)."""
    from .ensemble import Ensemble
    from .model import Parameters

    key = (run_key, spec.index)
    ens = _live.get(key)
    if ens is None or ens.samples != samples:
        from . import backend

        if (ckpt.samples if ckpt is not None else 0) != samples:
            raise RuntimeError(f"chunk {spec.index}: no state at sample {samples} in this process")
        if ckpt is None and spec.q is None:
            raise RuntimeError(f"chunk {spec.index}: its initial states were released and no live state holds it")
        backend.ensure(spec.integration.arch, spec.integration.precision, threads)
        if spec.radius is not None:
            from .sphere_ensemble import SphereEnsemble

            ens = SphereEnsemble(Parameters(*spec.params), spec.q, spec.v, radius=spec.radius,
                                 integration=spec.integration, observe=spec.observe, threads=threads)
        else:
            ens = Ensemble(Parameters(*spec.params), spec.q, spec.v, integration=spec.integration,
                           observe=spec.observe, seed=spec.seed + spec.index, threads=threads, shadow=spec.shadow)
        if ckpt is not None:
            ens.restore(ckpt)
        if built is not None:
            built()
        heap.release_free_memory()  # what building it needed, and the states let go, before it runs
    ens.advance(n_steps)
    _live[key] = ens
    return ens.samples, (ens.checkpoint() if checkpoint else None)


# ----------------------------------------------------------------------------- in this process


class LocalExecutor:
    """Runs slices one after another in this process (all CPU threads to Taichi); the ensembles stay
    live, so a checkpoint is taken only when asked for."""

    threads = None
    one_slice_at_a_time = True
    """One slice per call of run_slices, so that Ctrl-C is answered within a slice."""
    holds_states = True
    """A chunk's live ensemble holds its state once built and is never lost: the plan's initial states of
    that chunk are not needed again (engine.plan.Plan.release_initial_states), from before its first slice."""
    resizes_slices = True
    """Slices are resized towards engine.runner.SLICE_SECONDS of wall time."""
    streams_slices = False
    integrates_elsewhere = False
    """The slices run here, holding the GIL through each kernel launch (engine.finishing): the tables wait
    for the last chunk."""
    traffic = None
    """Bytes sent to and received from workers (a cluster's): none here."""

    def run_slices(self, tasks, built=None, final_at=None):
        """Yields (chunk, samples reached, None) per slice; ``built(index)`` is called once chunk index's
        ensemble is built, before its first slice runs.  ``final_at`` is not needed here: a chunk's live
        ensemble stays in this process until :meth:`final` hands it over."""
        for spec, ckpt, samples, n, key in tasks:
            told = None if built is None else functools.partial(built, spec.index)
            yield spec.index, *advance_chunk(spec, ckpt, samples, n, self.threads, key, checkpoint=False, built=told)

    def checkpoint(self, spec: ChunkSpec, run_key: str) -> Checkpoint:
        """The checkpoint of a chunk's live ensemble in this process."""
        return _live[(run_key, spec.index)].checkpoint()

    def final(self, spec: ChunkSpec, run_key: str):
        """The chunk's final state for the tables: its live Ensemble, handed over (no copy)."""
        return _live.pop((run_key, spec.index))

    def connected(self) -> bool:
        return True

    def release(self, run_key: str) -> None:
        release(run_key)

    def close(self):
        pass


class ChunkLost(RuntimeError):
    """A worker holding a chunk's live state went away; the chunk restarts from its last checkpoint."""


def _advance_on_worker(spec: ChunkSpec, ckpt: Checkpoint | None, samples: int, n_steps: int, run_key: str,
                       final_at: int | None = None):
    """A Dask task: advance the chunk's ensemble that lives on this worker (or rebuild it from ``ckpt``);
    returns the samples reached, this worker's address -- a few bytes, not the state -- and None, or,
    where the slice reached sample ``final_at``, the chunk's final state, which the worker lets go."""
    from dask.distributed import get_worker

    reached, _ = advance_chunk(spec, ckpt, samples, n_steps, 1, run_key, checkpoint=False)
    final = _live.pop((run_key, spec.index)).checkpoint() if final_at is not None and reached >= final_at else None
    return reached, get_worker().address, final


def _checkpoint_on_worker(run_key: str, index: int, let_go: bool = False) -> Checkpoint:
    """A Dask task: the checkpoint of the chunk's live ensemble on this worker, which lets it go if
    ``let_go`` (a finished chunk's final state)."""
    ens = (_live.pop if let_go else _live.get)((run_key, index), None)
    if ens is None:
        raise ChunkLost(f"chunk {index}: no live state on this worker")
    return ens.checkpoint()


def _release_on_worker(run_key: str) -> None:
    release(run_key)


def _quiet_worker_at_shutdown() -> None:
    """While a local cluster closes, a worker's heartbeat can meet the scheduler already gone and log
    "Failed to communicate with scheduler" with a traceback (at ERROR, which silence_logs lets through):
    expected at that moment, noise on the user's terminal, so the worker's logger is raised past it."""
    logging.getLogger("distributed.worker").setLevel(logging.CRITICAL)


@contextlib.contextmanager
def _signals_held():
    """Ctrl-C goes to the terminal's whole process group, and ``kill -TERM -PGID`` (SLURM's scancel,
    systemd) to every process of it.  While the local cluster starts, Ctrl-C, SIGTERM and SIGHUP are
    blocked in this thread: the threads and worker processes started in here inherit the blocked mask
    (it survives exec), so they never see these signals and only this process answers them, by stopping
    the run cleanly; a signal that arrives meanwhile stays pending and is handled when this returns."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    from multiprocessing import resource_tracker

    resource_tracker.ensure_running()  # started later, it would unblock SIGINT and SIGTERM in the thread starting it
    signal.pthread_sigmask(signal.SIG_BLOCK, HANDLED_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, HANDLED_SIGNALS)


class DaskExecutor:
    """Runs slices as Dask tasks, one per chunk at a time, as they complete.  A chunk's ensemble lives on
    the worker that ran its first slice (its *home*) and stays there: a slice sends the scattered spec's
    key and returns the samples reached, and the state travels only when a checkpoint is due.  If a home
    worker goes away, its chunk is restarted from its last checkpoint (:class:`ChunkLost`); the kernel is
    deterministic, so the numbers do not change.  ``traffic`` counts the pickled bytes of what the
    client sent and received (the spec once per chunk, checkpoints when due), and apart from them the
    final states fetched for the tables (``final``)."""

    one_slice_at_a_time = False
    resizes_slices = False
    streams_slices = True
    """A chunk's next slice is submitted as its last one returns (:meth:`extend`): a worker never waits for
    the other chunks' slices of a round."""
    integrates_elsewhere = True
    """The workers integrate; this process fits and writes the tables of the chunks that finished."""
    holds_states = False
    """A chunk whose home worker went away restarts from its checkpoint or its initial state: keep them."""

    def __init__(self, workers: int | None = None, scheduler: str | None = None):
        from concurrent.futures import CancelledError

        from dask.distributed import Client, LocalCluster
        from distributed import KilledWorker

        self.lost = (OSError, RuntimeError, KeyError, CancelledError, KilledWorker)
        """What waiting on the task of a vanished worker raises here (CommClosedError is an OSError; a
        cancelled future, whose inputs were on that worker, a CancelledError; ChunkLost a RuntimeError)."""

        self.cluster = self.client = None
        try:
            with _signals_held():  # the client's threads, the workers and their nannies
                if scheduler:
                    self.client = Client(scheduler, timeout=SCHEDULER_TIMEOUT)
                else:
                    self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                                dashboard_address=None, silence_logs=logging.ERROR)
                    self.client = Client(self.cluster)
        except BaseException:
            self.close()
            raise
        self.home: dict[int, str] = {}
        self.specs: dict[int, object] = {}
        self.traffic = {"sent": 0, "received": 0, "slices": 0, "final": 0}
        self.run_keys: set[str] = set()
        self._in_flight: dict = {}
        self._final_at: int | None = None
        self._workers = (1, -float("inf"))  # (count, when asked)

    def _spec(self, spec: ChunkSpec):
        if spec.index not in self.specs:
            self.specs[spec.index] = self.client.scatter(spec)
            self.traffic["sent"] += len(pickle.dumps(spec))
        return self.specs[spec.index]

    def run_slices(self, tasks, built=None, final_at=None):
        """Yields (chunk, samples reached, None) per finished slice, or (chunk, None, None) for a chunk
        whose home worker was lost (the caller restarts it from its last checkpoint), until no slice is in
        flight: those of ``tasks`` and those :meth:`extend` added meanwhile.  A slice that reaches sample
        ``final_at`` (not None) yields the chunk's final state in place of None, and its worker lets the
        chunk go.  ``built`` is never called: the states stay with the plan (``holds_states`` is false: a
        lost chunk restarts from them).  The workers holding chunks are checked every LIVENESS_POLL
        seconds, also while other slices keep returning."""
        from dask.distributed import wait

        self._in_flight, self._final_at = {}, final_at  # future -> chunk index
        for task in tasks:
            self.extend(task)
        checked = time.monotonic()
        while self._in_flight:
            pending = set(self._in_flight)
            try:
                done, _ = wait(pending, timeout=LIVENESS_POLL, return_when="FIRST_COMPLETED")
            except (TimeoutError,) + self.lost:  # none finished in time, or one was cancelled (its inputs
                done = {f for f in pending if f.done()}  # were on a lost worker): wait() raises for both
            for fut in done:
                index = self._in_flight.pop(fut)
                try:
                    reached, address, final = self._result(fut, self.home.get(index), index)
                except self.lost:
                    self.home.pop(index, None)
                    self.specs.clear()  # scattered again: the lost worker may have held any of them
                    yield index, None, None
                    continue
                self.traffic["received"] += len(pickle.dumps((reached, address)))
                self.traffic["slices"] += 1
                if final is None:
                    self.home[index] = address
                else:  # let go on its worker
                    self.home.pop(index, None)
                    self.traffic["final"] += len(pickle.dumps(final))
                yield index, reached, final
            if not done or time.monotonic() - checked >= LIVENESS_POLL:  # a slice pinned to a worker that
                checked = time.monotonic()  # left would wait for it forever
                alive = self._alive()
                for fut in [f for f in self._in_flight if self.home.get(self._in_flight[f]) not in alive | {None}]:
                    index = self._in_flight.pop(fut)
                    fut.cancel()
                    self.home.pop(index, None)
                    yield index, None, None

    def extend(self, task) -> None:
        """Submit one more slice, ``(spec, ckpt, samples, n_steps, run key)``, to the running
        :meth:`run_slices`, pinned to its chunk's home worker (strictly: a stolen slice would find no state
        there; a chunk without one goes to any worker)."""
        spec, ckpt, samples, n, key = task
        self.run_keys.add(key)
        home = self.home.get(spec.index)
        if ckpt is not None:
            self.traffic["sent"] += len(pickle.dumps(ckpt))
        fut = self.client.submit(_advance_on_worker, self._spec(spec), ckpt, samples, n, key, self._final_at,
                                 pure=False, workers=[home] if home else None, allow_other_workers=False)
        self._in_flight[fut] = spec.index

    def checkpoint(self, spec: ChunkSpec, run_key: str) -> Checkpoint:
        """The chunk's state, fetched from its home worker; ChunkLost if that worker is gone."""
        ckpt = self._fetch(spec, run_key)
        self.traffic["received"] += len(pickle.dumps(ckpt))
        return ckpt

    def take(self, spec: ChunkSpec, run_key: str) -> Checkpoint:
        """A finished chunk's final state for the tables, fetched from its home worker, which lets it go;
        ChunkLost if that worker is gone (the chunk restarts from its last checkpoint)."""
        ckpt = self._fetch(spec, run_key, let_go=True)
        self.home.pop(spec.index, None)
        self.traffic["final"] += len(pickle.dumps(ckpt))
        return ckpt

    def _fetch(self, spec: ChunkSpec, run_key: str, let_go: bool = False) -> Checkpoint:
        """The chunk's checkpoint from its home worker (which lets the chunk go if ``let_go``); ChunkLost if
        that worker is gone."""
        home = self.home.get(spec.index)
        if home is None or home not in self._alive():
            self.home.pop(spec.index, None)
            raise ChunkLost(f"chunk {spec.index}: no worker holds its state")
        fut = self.client.submit(_checkpoint_on_worker, run_key, spec.index, let_go, workers=[home],
                                 allow_other_workers=False, pure=False)
        try:
            return self._result(fut, home, spec.index)
        except self.lost as e:
            self.home.pop(spec.index, None)
            raise ChunkLost(f"chunk {spec.index}: its worker {home} is gone ({type(e).__name__})") from None

    def _result(self, fut, home: str | None, index: int):
        """The future's result, waited for LIVENESS_POLL seconds at a time while ``home``, the worker
        it is pinned to, is alive; ChunkLost once that worker is gone.  A finished task's result lives on
        its worker: fetching it from one that died meanwhile would wait forever for a recomputation that
        the pin forbids elsewhere."""
        while True:
            try:
                return fut.result(timeout=LIVENESS_POLL)
            except TimeoutError:
                if home is not None and home not in self._alive():
                    fut.cancel()
                    raise ChunkLost(f"chunk {index}: its worker {home} is gone") from None

    def final(self, spec: ChunkSpec, run_key: str) -> Checkpoint:
        """The chunk's final state for the tables once the run has ended (:meth:`take`); RunError if its
        worker is gone (the last slices are lost; the run resumes from its checkpoints)."""
        try:
            return self.take(spec, run_key)
        except ChunkLost as e:
            raise RunError(f"{e}: its last slices are lost; resume the run (threebody run ... --resume)") from None

    def release(self, run_key: str) -> None:
        release(run_key)

    def workers(self) -> int:
        """Workers the scheduler knows (at least 1: a cluster that is scaling up gets one chunk), asked
        again after LIVENESS_POLL seconds (asking is a call to the scheduler)."""
        now = time.monotonic()
        if now - self._workers[1] >= LIVENESS_POLL:
            self._workers = (max(1, len(self._alive())), now)
        return self._workers[0]

    def connected(self) -> bool:
        """Whether the client still talks to a scheduler."""
        return self.client.status == "running"

    def _alive(self) -> set[str]:
        """Addresses of the workers the scheduler knows now."""
        return set(self.client.scheduler_info().get("workers", {}))

    def close(self):
        if self.client is not None:
            try:
                for key in self.run_keys:  # an external cluster keeps running: free the ensembles it holds
                    self.client.run(_release_on_worker, key)
            except self.lost:
                pass
            if self.cluster is not None:  # our own workers: their shutdown is ours to keep quiet
                try:
                    self.client.run(_quiet_worker_at_shutdown)
                except self.lost:
                    pass
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def make_executor(workers: int | None, scheduler: str | None):
    """The local executor, or a Dask one; StudyError (one line) when Dask is not installed or the
    scheduler cannot be reached within SCHEDULER_TIMEOUT seconds."""
    if not (workers or scheduler):
        return LocalExecutor()
    import importlib.util

    if importlib.util.find_spec("distributed") is None:
        raise StudyError("--workers and --scheduler need Dask: pip install -e '.[cluster]' (in this checkout) or "
                         "pip install 'dask[distributed]'")
    try:
        return DaskExecutor(workers, scheduler)
    except (OSError, TimeoutError) as e:
        raise StudyError(f"--scheduler {scheduler}: no Dask scheduler answered within {SCHEDULER_TIMEOUT:g} s "
                         f"({type(e).__name__}: {e})") from None
    except ValueError as e:  # a malformed address
        raise StudyError(f"--scheduler {scheduler!r}: {e}") from None


def release(run_key: str) -> None:
    """Drop a run's live ensembles in this process."""
    for key in [k for k in _live if k[0] == run_key]:
        del _live[key]
