"""Run a study: time slices, checkpoints by wall time, resume, local or Dask execution, progress.

Flow: study -> plan (engine.plan: groups, initial states, chunks) -> executor -> tables -> store.  A
*slice* advances one chunk by ``slice_steps`` (automatic: resized to about a second of wall time, in
whole multiples of the diagnostics interval so that the numbers do not depend on it); progress and
the manifest are updated after every slice.  The complete state of every chunk
(engine.results.Checkpoint: device arrays, drained series and crossings) is written to
``chunks/chunk_NNNNN.npz`` atomically every ``run.checkpoint_every`` seconds of wall time, when the
run is interrupted (Ctrl-C, SIGTERM), and before the fits of a run that integrated for longer than
that.  A run killed at any moment resumes from the last checkpoint of every chunk and ends with
exactly the numbers of an uninterrupted run: the kernel is deterministic and the checkpoint is the
full state, bit for bit.

Executors (engine.executors): in-process (default: the ensembles stay live between slices, and a
checkpoint is a copy taken only when one is due), a ``dask.distributed.LocalCluster`` of N
single-threaded worker processes (``workers=N``), or an existing cluster (``scheduler="tcp://host:port"``),
where a chunk's ensemble stays on its worker.  Chunks are the tasks, results come back as NumPy, and
only this process writes the store.  Where the workers integrate, this process gathers each chunk as it
finishes and fits and writes the rows of the groups it completed while the others integrate
(engine.finishing.RowsAhead); in process the kernel holds the GIL, and the tables follow the last chunk.

The manifest records the wall time of each phase (``phases``: plan, integrate, checkpoint, fit, store;
fit and store overlap while the row tables are written, each counted for the time it was busy, and on a
Dask run of several chunks they overlap the integration too; the summary and trajectories tables are
written beside the row tables, in a thread of their own, where a large run's summary is fitted part by
part as it is written: engine.tables.GroupStatistics)
and the checkpoint bytes written; ``wall_s`` is the whole run (summed over resumed sessions).
"""
from __future__ import annotations

import contextlib
import gc
import os
import queue
import shutil
import signal
import socket
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from . import __version__, heap
from .analysis import FitConfig
from .executors import HANDLED_SIGNALS, ChunkLost, make_executor
from .finishing import Gather, RowsAhead
from .plan import ChunkSpec, Plan, plan
from .model import Parameters
from .results import DIAG_EVERY, Checkpoint, DamagedCheckpoint, checkpoint_owner
from .store import SCHEMA_VERSION, Manifest, RunLock, Store, atomic_write, atomic_write_bytes
from .errors import RunError
from .study import Study, StudyError
from .tables import GroupStatistics

SLICE_TARGET = 2e8
"""Triangle-steps of the first slice at most when the study does not set slice_steps (~1.5 s on a 2-core
CPU); later slices are resized towards SLICE_SECONDS of wall time (a GPU gets long launches)."""

MAX_LOSSES = 3
"""Times a chunk may lose the Dask worker that held its progress before the run gives up."""

MAX_STALLS = 10
"""Times a chunk may fail before finishing a slice (resubmitted while a cluster settles after a loss, or a
task that fails every time) before the run gives up."""

SLICE_SECONDS = 1.0
"""Wall time of one automatic slice on the local executor: progress stays live, launches amortise."""


class Interrupted(RuntimeError):
    """Ctrl-C, SIGTERM or SIGHUP: the run stopped cleanly after checkpointing its last slice."""


# ----------------------------------------------------------------------------- the run loop


def _state(spec: ChunkSpec, ckpts: dict, executor, run_key: str) -> Checkpoint:
    """A chunk's latest state: the checkpoint in hand (read at resume, or returned by a Dask slice),
    else a copy of its live ensemble (the local executor keeps no checkpoint between slices)."""
    c = ckpts[spec.index]
    return c if c is not None else executor.checkpoint(spec, run_key)


class _Clock:
    """Wall time by phase (seconds), added to what a resumed run had already spent."""

    PHASES = ("plan", "integrate", "checkpoint", "fit", "store")

    def __init__(self, before: dict | None):
        self.spent = {p: float((before or {}).get(p, 0.0)) for p in self.PHASES}

    def add(self, phase: str, since: float) -> float:
        now = time.time()
        self.spent[phase] += now - since
        return now


def _versions() -> dict:
    import numpy
    import taichi

    from . import machine

    return {"threebody": __version__, "taichi": taichi.__version__, "numpy": numpy.__version__,
            "python": sys.version.split()[0], "machine": machine.signature(), "cpu": machine.description()}


def run(study: Study, store: Store, *, source: str = "<study>", study_text: str | None = None,
        resume: bool = False, workers: int | None = None, scheduler: str | None = None,
        progress: bool = True, stop_after_slices: int | None = None, label: str | None = None,
        overrides: list[str] | None = None, should_stop=None, on_start=None) -> Path:
    """Run (or resume) a study and return its run directory.  ``label`` names the run in the catalogue
    and the dashboard (a resume with a label replaces it); ``overrides`` are the ``--set`` strings the
    study was loaded with, recorded in the manifest for the catalogue.  ``should_stop()``, asked before
    every slice, stops the run as a signal does (checkpoint, ``interrupted``, Interrupted raised);
    ``on_start(path)`` is told the run directory once it exists (engine.service records it).

    ``stop_after_slices`` stops after that many slices as if interrupted (for tests of resume).
    """
    t_start = time.time()
    resumed = _resumable(store, study) if resume else None  # (run id, directory, manifest)
    if scheduler and study.integrate.force == "auto" and not (resumed and resumed[2].force):
        raise StudyError(f"{source}: [integrate]: force = \"auto\" is measured on the machine that plans the run, "
                         "not on the cluster's workers; with --scheduler name the form (--set integrate.force=divide "
                         "or rsqrt; threebody bench on a worker's machine times both)")
    prep = plan(study, source, force=resumed[2].force if resumed else None)  # a resume keeps the run's force
    heap.release_free_memory()  # the plan's temporaries, before the device state is allocated
    it = study.integrate
    if not (workers or scheduler):  # an unavailable arch or precision fails before anything is stored
        from . import backend

        backend.ensure(it.arch, it.precision)
    stop = {"flag": False, "asked": should_stop}
    previous = _catch_signals(stop)  # from here a signal stops the run cleanly (one while a cluster starts too)
    try:
        executor = make_executor(workers, scheduler)  # a cluster that cannot be had fails before anything is stored
    except BaseException:
        _restore_signals(previous)
        raise
    try:
        if resumed:
            _, path, manifest = resumed
            lock = _lock(path)
        else:
            path, manifest, lock = _create_run(store, study, prep, label, overrides, study_text)
    except BaseException:
        executor.close()
        _restore_signals(previous)
        raise
    manifest.status, manifest.owner = "running", OWNER
    if label is not None:
        manifest.label = label
    manifest.heartbeat = time.strftime("%Y-%m-%dT%H:%M:%S")
    store.write_manifest(path, manifest)
    if on_start is not None:
        on_start(path)
    try:
        return _loop(study, prep, store, path, manifest, executor, t_start, progress, stop_after_slices, stop)
    except Interrupted:
        raise
    except BaseException as e:
        manifest.status, manifest.error = "failed", f"{type(e).__name__}: {e}"
        store.write_manifest(path, manifest)
        if not executor.connected():
            raise RunError(f"the Dask scheduler went away ({type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}); "
                           f"run {manifest.ref} is saved at its last checkpoints: resume it with --resume once the "
                           "cluster is back") from None
        raise
    finally:
        executor.close()
        executor.release(str(path))
        lock.release()
        _restore_signals(previous)


def _create_run(store: Store, study: Study, prep: Plan, label, overrides, study_text) -> tuple[Path, Manifest, RunLock]:
    """A new run directory that appears in the store whole: its manifest, study file and lock are made
    under a hidden name first (engine.store.Store.new_run)."""
    it, made = study.integrate, {}

    def prepare(where: Path, run_id: str) -> None:
        made["manifest"] = Manifest(
            schema_version=SCHEMA_VERSION, fits=study.fit_settings(),
            study_name=study.study.name, run_id=run_id, fingerprint=study.fingerprint(),
            study=study.model_dump(mode="json"), versions=_versions(), arch=it.arch, precision=it.precision,
            integrator=it.integrator, force=prep.integration.force, dt=it.dt, duration=it.duration,
            n_groups=int(len(prep.groups)),
            n_trajectories=int(prep.n_trajectories), n_chunks=len(prep.chunks), status="running", progress=0.0,
            started=time.strftime("%Y-%m-%dT%H:%M:%S"), wall_s=0.0, label=label,
            overrides=list(overrides) if overrides else None, owner=OWNER)
        made["lock"] = _lock(where)
        if study_text is not None:
            atomic_write_bytes(where / "study.toml", study_text.encode())
        store.write_manifest(where, made["manifest"])

    try:
        _, path = store.new_run(study.study.name, prepare)
    except BaseException:
        if "lock" in made:
            made["lock"].release()
        raise
    made["lock"].moved(path)
    return path, made["manifest"], made["lock"]


def _loop(study: Study, prep: Plan, store: Store, path: Path, manifest: Manifest, executor, t_start: float,
          progress: bool, stop_after_slices: int | None, stop: dict) -> Path:
    """The slices of a run whose directory and lock are in hand, to the tables; the caller marks a
    failure."""
    it = study.integrate
    n_steps, n_traj = it.n_steps, prep.n_trajectories
    ckpts: dict[int, Checkpoint | None] = {}
    target = it.n_steps // it.sample_stride
    for spec in prep.chunks:
        ckpts[spec.index] = _load_checkpoint(path, spec, manifest.fingerprint, target)
    samples = {i: 0 if c is None else c.samples for i, c in ckpts.items()}
    saved = dict(samples)  # sample reached by each chunk's checkpoint on disk
    release = prep.release_initial_states if executor.holds_states else None  # once a chunk's ensemble is built
    if release is not None:  # a chunk a resume finds finished runs no slice: its initial states go now
        for spec in prep.chunks:
            if samples[spec.index] >= target:
                release(spec.index)
    first = it.slice_steps or _auto_slice(n_steps, max(len(s.trajectories) for s in prep.chunks), it.sample_stride)
    slice_of = {s.index: first for s in prep.chunks}  # steps of each chunk's next slice
    adapt = it.slice_steps is None and executor.resizes_slices
    done_steps = sum(len(s.trajectories) * samples[s.index] for s in prep.chunks) * it.sample_stride
    bar = _progress_bar(progress, n_traj * n_steps, done_steps, n_traj)
    clock = _Clock(manifest.phases)
    clock.add("plan", t_start)  # initial states, chunks, memory check, backend start
    wall0, steps_at_start, slices = float(manifest.wall_s or 0.0), done_steps, 0
    last_saved, key = time.time(), str(path)

    ahead = None  # the row tables fitted and written as chunks finish, where the workers integrate
    if executor.integrates_elsewhere and len(prep.chunks) > 1:
        ahead = RowsAhead(prep, _run_observers(study), _fit_config(study), store, path)

    losses = {s.index: 0 for s in prep.chunks}
    stalls = {s.index: 0 for s in prep.chunks}
    advanced = {s.index: False for s in prep.chunks}  # a slice finished since the chunk's last (re)start

    def restart(index: int) -> None:
        """A chunk whose worker went away: back to its last checkpoint on disk (or its initial state).  A
        loss is counted (and said) once per worker that held the chunk's progress; a chunk that fails
        again before finishing a slice shows the same loss again (its task resubmitted while the cluster
        settles), or a task that fails every time: those are counted apart, up to MAX_STALLS."""
        if advanced[index]:
            losses[index] += 1
            if losses[index] > MAX_LOSSES:
                raise RunError(f"chunk {index} lost its worker {losses[index]} times; giving up: resume the run "
                               "(threebody run ... --resume) when the cluster is healthy")
            print(f"threebody: warning: chunk {index}: its worker went away; restarting it from sample "
                  f"{saved[index]}", file=sys.stderr)
        else:
            stalls[index] += 1
            if stalls[index] > MAX_STALLS:
                raise RunError(f"chunk {index} could not finish one slice in {stalls[index]} attempts (its workers "
                               "keep going away); giving up: resume the run when the cluster is healthy")
        advanced[index] = False
        ckpts[index] = _load_checkpoint(path, prep.chunks[index], manifest.fingerprint, target)
        samples[index] = saved[index] = 0 if ckpts[index] is None else ckpts[index].samples

    def write_checkpoint(spec: ChunkSpec, c: Checkpoint) -> None:
        owner = checkpoint_owner(manifest.fingerprint, spec.index)
        atomic_write(_checkpoint_path(path, spec.index), lambda f: c.write(f, owner))
        manifest.checkpoint_bytes = (manifest.checkpoint_bytes or 0) + _checkpoint_path(path, spec.index).stat().st_size
        saved[spec.index] = samples[spec.index]

    def save_checkpoints():
        """Write the checkpoint of every chunk that advanced since its last one (a chunk whose final state
        was gathered for the tables keeps the checkpoint it had: see hand_over)."""
        nonlocal last_saved
        t = time.time()
        for spec in prep.chunks:
            if samples[spec.index] > saved[spec.index] and not (ahead and spec.index in ahead.gather.gathered):
                try:
                    c = _state(spec, ckpts, executor, key)
                except ChunkLost:
                    restart(spec.index)
                    continue
                write_checkpoint(spec, c)
        last_saved = clock.add("checkpoint", t)

    def hand_over(index: int) -> None:
        """A finished chunk's final state (returned by its last slice, whose worker let it go, or read at
        resume) to the row tables (RowsAhead).  Its checkpoint is written first where the run has
        integrated for checkpoint_every seconds (as a long run's chunks are before the fits), so a run that
        fails later resumes without integrating it again; in a shorter run a resume integrates it again
        from its last checkpoint."""
        spec, state, t = prep.chunks[index], ckpts[index], time.time()
        ckpts[index] = None
        if clock.spent["integrate"] >= study.run.checkpoint_every and samples[index] > saved[index]:
            write_checkpoint(spec, state)
            t = clock.add("checkpoint", t)
        ahead.add(spec, state)
        del state
        clock.add("fit", t)

    def task(spec: ChunkSpec) -> tuple:
        """The next slice of chunk ``spec``."""
        steps = min(slice_of[spec.index], n_steps - samples[spec.index] * it.sample_stride)
        return spec, ckpts[spec.index], samples[spec.index], steps, key

    def refill(in_flight: set) -> None:
        """On an executor that streams slices, the next slices submitted as soon as a slice returns: the
        unfinished chunks (with RowsAhead the first ones in order, one per worker and one more) that have
        none in flight.  Nothing is submitted once the run should stop or a checkpoint is due: the slices in
        flight return, and the round ends there."""
        if not executor.streams_slices or time.time() - last_saved >= study.run.checkpoint_every or stop["flag"] \
                or (stop["asked"] is not None and stop["asked"]()) \
                or (stop_after_slices is not None and slices >= stop_after_slices):
            return
        room = executor.workers() + 1 - len(in_flight) if ahead is not None else len(prep.chunks)
        for spec in prep.chunks:
            if room <= 0:
                return
            if samples[spec.index] < target and spec.index not in in_flight:
                executor.extend(task(spec))
                in_flight.add(spec.index)
                room -= 1

    def record_progress():
        total = sum(len(s.trajectories) * samples[s.index] for s in prep.chunks) * it.sample_stride
        elapsed = time.time() - t_start
        manifest.progress, manifest.wall_s, manifest.phases = total / (n_traj * n_steps), wall0 + elapsed, clock.spent
        manifest.steps_per_s = (total - steps_at_start) / clock.spent["integrate"] if clock.spent["integrate"] > 0 else None
        manifest.heartbeat = time.strftime("%Y-%m-%dT%H:%M:%S")
        store.write_manifest(path, manifest)

    try:
        for spec in prep.chunks if ahead is not None else ():  # finished before a resume: their tables now
            if samples[spec.index] >= target:
                hand_over(spec.index)
        while any(samples[s.index] < target for s in prep.chunks):
            if stop["flag"] or (stop["asked"] is not None and stop["asked"]()) or \
                    (stop_after_slices is not None and slices >= stop_after_slices):
                raise Interrupted
            tasks = [task(s) for s in prep.chunks if samples[s.index] < target]
            if executor.one_slice_at_a_time:
                tasks = tasks[:1]
            elif ahead is not None:  # chunks in order, one per worker and one more (no worker waits for the
                tasks = tasks[:executor.workers() + 1]  # client between slices): they finish one after another,
                # and their tables are written while the next ones integrate
            in_flight = {spec.index for spec, *_ in tasks}
            t = time.time()
            for index, reached, ckpt in executor.run_slices(tasks, built=release,
                                                            final_at=target if ahead is not None else None):
                took = time.time() - t
                t = clock.add("integrate", t)
                in_flight.discard(index)
                if reached is None:
                    restart(index)
                    refill(in_flight)
                    continue
                if adapt:
                    slice_of[index] = _resized_slice(slice_of[index], took, it.sample_stride)
                spec = prep.chunks[index]
                advanced[index] = True
                steps = (reached - samples[index]) * it.sample_stride
                samples[index] = reached
                ckpts[index] = ckpt  # None but a Dask chunk's final state: a live ensemble holds the state
                slices += 1
                if ahead is not None and reached >= target:
                    hand_over(index)  # counted as fitting (and checkpointing), not as integration:
                    t = time.time()
                record_progress()
                if bar is not None:
                    bar.update(len(spec.trajectories) * steps)
                    bar.set_postfix_str(f"t={min(samples.values()) * it.sample_dt:.4g}/{it.duration:g}")
                refill(in_flight)
            if time.time() - last_saved >= study.run.checkpoint_every:
                save_checkpoints()
        if clock.spent["integrate"] >= study.run.checkpoint_every:  # a long integration is saved before the fits
            save_checkpoints()
        _finish(prep, executor, ckpts, path, store, manifest, clock, lambda: wall0 + time.time() - t_start, ahead)
        return path
    except Interrupted:
        if ahead is not None:
            ahead.abort()
            for index in ahead.gather.gathered:  # their final states were not saved: a resume integrates
                samples[index] = saved[index]  # them again from their last checkpoints (the progress says so)
        save_checkpoints()
        manifest.status = "interrupted"
        record_progress()
        raise
    except BaseException:
        if ahead is not None:
            ahead.abort()
        raise
    finally:
        if bar is not None:
            bar.close()


def _load_checkpoint(path: Path, spec: ChunkSpec, fingerprint: str | None, target: int) -> Checkpoint | None:
    """A chunk's checkpoint, or None (start the chunk from its initial state) when there is none or it
    cannot be trusted (damaged, another chunk's or study's, another shape): the file is named on stderr
    and moved aside as ``*.damaged``; the kernel is deterministic, so recomputing the chunk gives the
    numbers the checkpoint would have."""
    f = _checkpoint_path(path, spec.index)
    if not f.exists():
        return None
    try:
        ckpt = Checkpoint.load(f, checkpoint_owner(fingerprint, spec.index))
        sphere = spec.radius is not None
        ckpt.check_shape(len(spec.trajectories), spec.observe.build(spec.integration.sample_dt, Parameters(*spec.params),
                                                                    sphere).n_columns, target, f, sphere)
        return ckpt
    except DamagedCheckpoint as e:
        f.replace(f.with_suffix(".damaged"))
        print(f"threebody: warning: {e}; its chunk is recomputed from the start", file=sys.stderr)
        return None


def _catch_signals(stop: dict) -> dict:
    """Turn Ctrl-C, SIGTERM and SIGHUP into a clean stop after the current slice (where this process
    still has the default handlers); returns the handlers to put back."""
    previous = {}
    defaults = {signal.SIGINT: signal.default_int_handler, signal.SIGTERM: signal.SIG_DFL, signal.SIGHUP: signal.SIG_DFL}
    for sig in HANDLED_SIGNALS:
        if signal.getsignal(sig) is defaults[sig]:
            previous[sig] = signal.signal(sig, lambda *_: stop.update(flag=True))
    return previous


def _restore_signals(previous: dict) -> None:
    for sig, handler in previous.items():
        signal.signal(sig, handler)


def _checkpoint_path(path: Path, index: int) -> Path:
    return path / "chunks" / f"chunk_{index:05d}.npz"


def _slice_unit(stride: int) -> int:
    """Automatic slices are whole multiples of the diagnostics interval, so that slicing does not change
    where the diagnostics are evaluated (engine.ensemble.Ensemble.advance)."""
    return stride * DIAG_EVERY


def _auto_slice(n_steps: int, chunk: int, stride: int) -> int:
    """The first slice: SLICE_TARGET triangle-steps, but at most a twentieth of the run (progress)."""
    unit = _slice_unit(stride)
    steps = min(SLICE_TARGET / max(1, chunk), n_steps / 20)
    return max(unit, int(steps) // unit * unit)


def _resized_slice(steps: int, took: float, stride: int) -> int:
    """The next slice, scaled towards SLICE_SECONDS of wall time (by 1/2 to 4 at a time)."""
    unit = _slice_unit(stride)
    factor = min(4.0, max(0.5, SLICE_SECONDS / max(took, 1e-6)))
    return max(unit, int(steps * factor) // unit * unit)


def _progress_bar(enabled: bool, total: int, initial_steps: int, n_traj: int):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial_steps, unit="step", unit_scale=True, file=sys.stderr,
                desc=f"{n_traj} trajectories", dynamic_ncols=True, smoothing=0.1, mininterval=1.0)


OWNER = f"{socket.gethostname()}:{os.getpid()}"
"""This process, as the manifest's ``owner`` names it."""


def _lock(path: Path) -> RunLock:
    """Hold the run's lock (engine.store.RunLock) with this process as its owner: StoreError if a live
    process writes the run already."""
    lock = RunLock(path)
    lock.acquire(f"{OWNER} (since {time.strftime('%Y-%m-%dT%H:%M:%S')})")
    return lock


def _resumable(store: Store, study: Study):
    """The latest unfinished (running, stale, interrupted or failed) run of this exact study; damaged runs
    are passed over."""
    cat = store.catalogue()
    mine = cat[(cat.study == study.study.name) & ~cat.status.isin(["complete", "damaged"])].sort_values("run_id")
    for run_id in reversed(mine.run_id.tolist()):
        m = store.manifest(study.study.name, run_id)
        if m.fingerprint == study.fingerprint():
            return run_id, store.run_dir(study.study.name, run_id), m
    raise StudyError(f"--resume: no unfinished run of study {study.study.name!r} with this exact study file in "
                     f"{store.root}")


def _run_observers(study: Study):
    """The observers in the accumulator layout of the statistics (the run's, without the series buffer)."""
    return study.observe_config().standard().build(study.integrate.sample_dt, study.params())


def _fit_config(study: Study) -> FitConfig:
    return FitConfig(n_boot=study.run.n_boot, seed=study.initial.seed)


def _finish(prep: Plan, executor, ckpts: dict, path: Path, store: Store, manifest: Manifest, clock: _Clock,
            wall, ahead: RowsAhead | None = None) -> None:
    """Gather every chunk's final state into per-trajectory arrays (engine.finishing.Gather; those of a
    run with ``ahead`` are gathered already, and the rows of the tables of all but the last chunk's groups
    written or being written), compute the tables and stream them to the store."""
    study, it = prep.study, prep.study.integrate
    t = time.time()
    cfg = study.observe_config()
    params = study.params()
    gather = ahead.gather if ahead is not None else Gather(prep, _run_observers(study))
    for spec in prep.chunks:
        if spec.index not in gather.gathered:
            state = ckpts[spec.index]  # read at resume and not advanced since, or else the executor's
            ckpts[spec.index] = None
            gather.add(spec, state if state is not None else executor.final(spec, str(path)))
            del state
    arrays, drained, dropped = gather.arrays, gather.drained, gather.dropped
    arrays.release_final_state()  # no table keeps the final state: its memory goes before the fits
    gc.collect()
    res = arrays.result(it.n_steps // it.sample_stride, it.sample_stride, it.dt)
    stats = GroupStatistics(res, arrays.acc, gather.run_observers, prep.group, prep.replica, prep.energy,
                            params=prep.groups, fit=_fit_config(study))
    heap.release_free_memory()  # the fits' temporaries, before the tables are encoded
    t = clock.add("fit", t)
    summary_fit = _Clock(None)  # the summary's parts fitted beside the rows: fitting, not storing

    summary_ahead = ahead is not None and ahead.has_summary  # fitted as the chunks finished

    def write_beside():  # the summary (part by part, as fitted) and the trajectories table
        parts = ahead.summary_parts(stats.groups.all_have_members) if summary_ahead else stats.summary_parts()
        store.write_table(path, "summary", _timed(parts, summary_fit))
        store.write_table(path, "trajectories", stats.trajectories)

    waited = 0.0
    with ThreadPoolExecutor(1, thread_name_prefix="store-whole") as beside:  # Parquet encoding releases the GIL
        whole = beside.submit(write_beside)
        if ahead is not None:  # the rows fitted and written as the chunks finished: their last groups' now
            t_rows = time.time()
            ahead.close()
            waited += time.time() - t_rows  # counted below as the rows' own fitting and writing
        else:
            for name in stats.tables_with_rows():  # fitted slice by slice of groups while the last is written
                rows = Ahead(_timed(stats.rows(name), clock))
                with contextlib.closing(iter(rows)) as parts:  # a failed write stops the producer at once
                    store.write_table(path, name, parts, allow_empty=True)
                waited += rows.waited
                if whole.done() and whole.exception() is not None:  # a failed whole table stops the run here
                    raise whole.exception()
        t_end = time.time()
        whole.result()
        tail = time.time() - t_end  # waited for the summary's thread: fitting there, as far as it fitted
    manifest.n_excluded, manifest.warnings = excluded_warning(res.status)
    summary_warnings = ahead.summary_warnings if summary_ahead else stats.warnings  # complete: the summary is fitted
    manifest.warnings = manifest.warnings + summary_warnings
    for line in manifest.warnings:
        print(f"threebody: warning: {manifest.ref}: {line}", file=sys.stderr)
    for c in (c for c in cfg if c.drains):
        table = c.drained_table(drained.get(c.name, []), prep, params, it.sample_dt)
        if table is not None:
            store.write_table(path, c.name, table)
    for name, n in dropped.items():
        setattr(manifest, f"{name}_dropped", n)
    clock.add("store", t)
    clock.spent["store"] -= waited + min(tail, summary_fit.spent["fit"])  # the writers' own time: the phases
    clock.spent["fit"] += summary_fit.spent["fit"]  # overlap, each is counted for the time it was busy
    if ahead is not None:
        clock.spent["fit"] += ahead.fit_s
        clock.spent["store"] += ahead.store_s
        manifest.groups_fitted_ahead = ahead.groups_ahead
    if executor.traffic is not None:
        manifest.dask_traffic = dict(executor.traffic)
    manifest.status, manifest.progress, manifest.finished = "complete", 1.0, time.strftime("%Y-%m-%dT%H:%M:%S")
    manifest.phases, manifest.wall_s = clock.spent, wall()
    store.write_manifest(path, manifest)
    shutil.rmtree(path / "chunks", ignore_errors=True)  # the tables are written: checkpoints are spent


def excluded_warning(status: np.ndarray) -> tuple[int, list[str]]:
    """How many trajectories the statistics left out, and one line per status bit saying why."""
    from .results import Status

    bad = status != 0
    if not bad.any():
        return 0, []
    lines = [f"{int(bad.sum())} of {status.size} trajectories excluded from the statistics"
             + (" (every one: the summary's statistics are NaN)" if bad.all() else "")]
    for bit in Status:  # the flags (IntFlag iteration leaves out OK = 0)
        n = int(((status & bit) != 0).sum())
        if n:
            lines.append(f"{n} {bit.name}: {bit.message}")
    return int(bad.sum()), lines


class Ahead:
    """Iterate ``parts`` computed ``depth`` ahead in a worker thread: the rows of the next slice of
    groups are fitted while this one is written (NumPy's array loops and Arrow's Parquet encoding
    release the GIL, so the two use both cores).  ``waited`` is the time the consumer spent waiting
    for a part; an exception of the producer is raised in the consumer, and a consumer that stops
    early stops the producer."""

    _DONE = object()

    def __init__(self, parts, depth: int = 2):
        self.parts, self.depth, self.waited = parts, depth, 0.0

    def __iter__(self):
        items, stop = queue.Queue(self.depth), threading.Event()

        def put(item) -> bool:  # False once the consumer has stopped
            while not stop.is_set():
                try:
                    items.put(item, timeout=0.1)
                    return True
                except queue.Full:
                    pass
            return False

        def produce():
            try:
                for part in self.parts:
                    if not put(part):
                        return
                put(self._DONE)
            except BaseException as e:  # handed to the consumer, raised there
                put(e)

        worker = threading.Thread(target=produce, name="fit-ahead", daemon=True)
        worker.start()
        try:
            while True:
                t = time.perf_counter()
                item = items.get()
                self.waited += time.perf_counter() - t
                if item is self._DONE:
                    return
                if isinstance(item, BaseException):
                    raise item
                yield item
        finally:
            stop.set()
            worker.join()


def _timed(parts, clock: _Clock):
    """Yield ``parts``, counting the time spent producing them as fitting."""
    it = iter(parts)
    while True:
        t = time.time()
        part = next(it, None)
        clock.add("fit", t)
        if part is None:
            return
        yield part
