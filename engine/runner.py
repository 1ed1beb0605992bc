"""Run a study: time slices, checkpoints, resume, local or Dask execution, progress.

Flow: study -> plan (engine.plan: groups, initial states, chunks) -> executor -> chunk checkpoints ->
tables -> store.  A *slice* advances one chunk by ``slice_steps``.  After every slice the chunk's
complete state (engine.results.Checkpoint: device arrays, drained series and crossings) is written to
``chunks/chunk_NNNNN.npz`` atomically, and the manifest's progress with it.  A run killed at any moment
resumes from the last checkpoint of every chunk and ends with exactly the numbers of an uninterrupted
run: the kernel is deterministic and the checkpoint is the full state, bit for bit.

Executors: in-process (default), a ``dask.distributed.LocalCluster`` of N single-threaded worker
processes (``workers=N``), or an existing cluster (``scheduler="tcp://host:port"``).  Chunks are the
tasks, results come back as NumPy, and only this process writes the store.
"""
from __future__ import annotations

import logging
import shutil
import signal
import sys
import time
from pathlib import Path

import numpy as np

from . import __version__
from .analysis import FitConfig
from .observables.poincare import crossings_table
from .plan import ChunkSpec, Plan, plan
from .results import CROSSING_COLUMNS, Checkpoint, merge_chunks
from .store import Manifest, Store, atomic_write_bytes
from .study import Study, StudyError
from .tables import group_tables

SLICE_TARGET = 2e8
"""Triangle-steps per slice at most when the study does not set slice_steps (~1-2 s on a 2-core CPU)."""


class Interrupted(RuntimeError):
    """Ctrl-C: the run stopped cleanly after saving its last slice."""


_live: dict = {}
"""Per process: chunk key -> live Ensemble, so consecutive slices skip the host round trip."""


def advance_chunk(spec: ChunkSpec, ckpt: Checkpoint | None, n_steps: int, threads: int | None = None,
                  run_key: str = "") -> Checkpoint:
    """Advance one chunk by n_steps from its checkpoint (None = from the initial states) and return
    the new checkpoint.  A kept series is trimmed to ``observe.series.until``."""
    from .ensemble import Ensemble
    from .model import Parameters

    key = (run_key, spec.index)
    ens = _live.get(key)
    samples = 0 if ckpt is None else ckpt.samples
    if ens is None or ens.samples != samples:
        from . import backend

        backend.ensure(spec.arch, spec.precision, threads)
        ens = Ensemble(Parameters(*spec.params), spec.q, spec.v, dt=spec.dt, integrator=spec.integrator,
                       precision=spec.precision, arch=spec.arch, sample_stride=spec.sample_stride,
                       observe=spec.observe, seed=spec.seed + spec.index, threads=threads)
        if ckpt is not None:
            ens.restore(ckpt)
    ens.advance(n_steps)
    series = spec.observe.series
    if series is not None:  # points after `until` are dropped
        kept = ens.series_points()
        ens.series = [kept[:, : series.points_until(kept.shape[1])]]
    _live[key] = ens
    return ens.checkpoint()


# ----------------------------------------------------------------------------- executors


class LocalExecutor:
    """Runs slices one after another in this process (all CPU threads to Taichi)."""

    threads = None

    def run_slices(self, tasks):
        for spec, ckpt, n, key in tasks:
            yield spec.index, advance_chunk(spec, ckpt, n, self.threads, key)

    def close(self):
        pass


class DaskExecutor:
    """Runs slices as Dask tasks, one per chunk at a time, as they complete."""

    def __init__(self, workers: int | None = None, scheduler: str | None = None):
        from dask.distributed import Client, LocalCluster

        if scheduler:
            self.cluster, self.client = None, Client(scheduler)
        else:
            self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                        dashboard_address=None, silence_logs=logging.ERROR)
            self.client = Client(self.cluster)

    def run_slices(self, tasks):
        from dask.distributed import as_completed

        futures = {self.client.submit(advance_chunk, spec, ckpt, n, 1, key, pure=False): spec.index
                   for spec, ckpt, n, key in tasks}
        for fut in as_completed(futures):
            yield futures[fut], fut.result()

    def close(self):
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


# ----------------------------------------------------------------------------- the run loop


def _versions() -> dict:
    import numpy
    import taichi

    return {"threebody": __version__, "taichi": taichi.__version__, "numpy": numpy.__version__,
            "python": sys.version.split()[0]}


def run(study: Study, store: Store, *, source: str = "<study>", study_text: str | None = None,
        resume: bool = False, workers: int | None = None, scheduler: str | None = None,
        progress: bool = True, stop_after_slices: int | None = None) -> Path:
    """Run (or resume) a study and return its run directory.

    ``stop_after_slices`` stops after that many slices as if interrupted (for tests of resume).
    """
    prep = plan(study, source)
    it = study.integrate
    n_steps = it.n_steps
    n_traj = prep.q.shape[0]
    if not (workers or scheduler):  # an unavailable arch or precision fails before anything is stored
        from . import backend

        backend.ensure(it.arch, it.precision)
    if resume:
        run_id, path, manifest = _resumable(store, study)
    else:
        run_id, path = store.new_run(study.study.name)
        manifest = Manifest(study_name=study.study.name, run_id=run_id, fingerprint=study.fingerprint(),
                            study=study.model_dump(mode="json"), versions=_versions(), arch=it.arch,
                            precision=it.precision, integrator=it.integrator, dt=it.dt, duration=it.duration,
                            n_groups=int(len(prep.groups)), n_trajectories=int(n_traj), n_chunks=len(prep.chunks),
                            status="running", progress=0.0, started=time.strftime("%Y-%m-%dT%H:%M:%S"), wall_s=0.0)
        if study_text is not None:
            atomic_write_bytes(path / "study.toml", study_text.encode())
        store.write_manifest(path, manifest)
    ckpts: dict[int, Checkpoint | None] = {}
    for spec in prep.chunks:
        f = _checkpoint_path(path, spec.index)
        ckpts[spec.index] = Checkpoint.load(f) if f.exists() else None
    done_steps = {i: 0 if c is None else c.samples * it.sample_stride for i, c in ckpts.items()}
    slice_steps = it.slice_steps or _auto_slice(n_steps, max(len(s.trajectories) for s in prep.chunks), it.sample_stride)
    executor = DaskExecutor(workers, scheduler) if (workers or scheduler) else LocalExecutor()
    stop = {"flag": False}
    previous = signal.signal(signal.SIGINT, lambda *_: stop.update(flag=True)) \
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler else None
    bar = _progress_bar(progress, n_traj * n_steps, sum(len(s.trajectories) * d for s, d in
                                                         zip(prep.chunks, done_steps.values())), n_traj, it.dt)
    t_start, wall0, slices = time.time(), float(manifest.wall_s or 0.0), 0
    steps_at_start = sum(len(s.trajectories) * done_steps[s.index] for s in prep.chunks)
    try:
        manifest.status = "running"
        store.write_manifest(path, manifest)
        while any(done_steps[s.index] < n_steps for s in prep.chunks):
            if stop["flag"] or (stop_after_slices is not None and slices >= stop_after_slices):
                raise Interrupted
            tasks = [(s, ckpts[s.index], min(slice_steps, n_steps - done_steps[s.index]), str(path))
                     for s in prep.chunks if done_steps[s.index] < n_steps]
            if isinstance(executor, LocalExecutor):
                tasks = tasks[:1]  # one slice at a time, so Ctrl-C is answered within a slice
            for index, ckpt in executor.run_slices(tasks):
                spec = prep.chunks[index]
                atomic_write_bytes(_checkpoint_path(path, index), ckpt.to_bytes())
                advanced = ckpt.samples * it.sample_stride - done_steps[index]
                ckpts[index], done_steps[index] = ckpt, done_steps[index] + advanced
                slices += 1
                total = sum(len(s.trajectories) * done_steps[s.index] for s in prep.chunks)
                elapsed = time.time() - t_start
                manifest.progress, manifest.wall_s = total / (n_traj * n_steps), wall0 + elapsed
                manifest.steps_per_s = (total - steps_at_start) / elapsed if elapsed > 0 else None
                store.write_manifest(path, manifest)
                if bar is not None:
                    bar.update(len(spec.trajectories) * advanced)
                    bar.set_postfix_str(f"t={min(done_steps.values()) * it.dt:.4g}/{it.duration:g}")
        _release(path)  # the live ensembles hold a copy of everything in ckpts
        _finish(prep, ckpts, path, store, manifest)
        return path
    except Interrupted:
        manifest.status = "interrupted"
        store.write_manifest(path, manifest)
        raise
    except BaseException as e:
        manifest.status, manifest.error = "failed", f"{type(e).__name__}: {e}"
        store.write_manifest(path, manifest)
        raise
    finally:
        if bar is not None:
            bar.close()
        executor.close()
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
        _release(path)


def _checkpoint_path(path: Path, index: int) -> Path:
    return path / "chunks" / f"chunk_{index:05d}.npz"


def _release(path: Path) -> None:
    """Drop this run's live ensembles (engine.runner._live)."""
    for key in [k for k in _live if k[0] == str(path)]:
        del _live[key]


def _auto_slice(n_steps: int, chunk: int, stride: int) -> int:
    """SLICE_TARGET triangle-steps per slice, but at least 20 slices per run (progress, checkpoints)."""
    steps = min(SLICE_TARGET / max(1, chunk), n_steps / 20)
    return max(stride, int(steps) // stride * stride)


def _progress_bar(enabled: bool, total: int, initial_steps: int, n_traj: int, dt: float):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial_steps, unit="step", unit_scale=True, file=sys.stderr,
                desc=f"{n_traj} trajectories", dynamic_ncols=True, smoothing=0.1, mininterval=1.0)


def _resumable(store: Store, study: Study):
    cat = store.catalogue()
    mine = cat[(cat.study == study.study.name) & (cat.status != "complete")].sort_values("run_id")
    for run_id in reversed(mine.run_id.tolist()):
        m = store.manifest(study.study.name, run_id)
        if m.fingerprint == study.fingerprint():
            return run_id, store.run_dir(study.study.name, run_id), m
    raise StudyError(f"--resume: no unfinished run of study {study.study.name!r} with this exact study file in "
                     f"{store.root}")


def _finish(prep: Plan, ckpts: dict, path: Path, store: Store, manifest: Manifest) -> None:
    """Reassemble per-trajectory arrays in trajectory order, compute the tables, write them."""
    study, it = prep.study, prep.study.integrate
    n = prep.n_trajectories
    cfg = study.observe_config()
    params = study.params()
    run_observers = cfg.replace(series=None).build(it.sample_dt, params)  # the standard accumulator layout

    def chunk_arrays():
        for spec in prep.chunks:
            arrays = ckpts[spec.index].per_trajectory(len(spec.trajectories))
            arrays.acc = spec.observe.build(it.sample_dt, params).without_drained(arrays.acc)
            yield spec.trajectories, arrays

    merged = merge_chunks(chunk_arrays(), n, run_observers.n_columns)
    res = merged.result(it.n_steps // it.sample_stride, it.sample_stride, it.dt)
    fit = FitConfig(n_boot=study.run.n_boot, seed=study.initial.seed)
    tables = group_tables(res, merged.acc, run_observers, prep.group, prep.replica, prep.energy,
                          params=prep.groups.drop(columns=["energy"]), fit=fit)
    if cfg.series is not None and prep.series_trajectories.size:  # chunk 0 kept them
        kept = ckpts[0].series
        if kept.size:
            series = np.full((n,) + kept.shape[1:], np.nan)
            series[prep.series_trajectories] = kept
            tables.series = cfg.series.table(series, it.sample_dt, prep.group, prep.replica)
    for name in ("summary", "trajectories", "msd", "bouts", "series"):
        df = getattr(tables, name)
        if len(df):
            store.write_table(path, name, df)
    if cfg.poincare is not None:
        crossings = []
        for spec in prep.chunks:  # chunk-local trajectory ids -> run ids; each checkpoint's copy released
            c = ckpts[spec.index]
            if c.crossings.size:
                crossings.append(np.column_stack([spec.trajectories[c.crossings[:, 0].astype(int)], c.crossings[:, 1:]]))
                c.crossings = np.zeros((0, len(CROSSING_COLUMNS)))
        pts = np.concatenate(crossings) if crossings else np.zeros((0, len(CROSSING_COLUMNS)))
        del crossings
        pts = pts[np.lexsort((pts[:, 1], pts[:, 0]))]
        store.write_table(path, "poincare", _poincare_parts(pts, prep, params))
        manifest.poincare_dropped = sum(ckpts[s.index].crossings_dropped for s in prep.chunks)
    manifest.status, manifest.progress, manifest.finished = "complete", 1.0, time.strftime("%Y-%m-%dT%H:%M:%S")
    store.write_manifest(path, manifest)
    shutil.rmtree(path / "chunks", ignore_errors=True)  # the tables are written: checkpoints are spent


POINCARE_ROWS_PER_PART = 1 << 21
"""Crossings converted to Birkhoff coordinates and written per Parquet row group (bounds the memory)."""


def _poincare_parts(pts: np.ndarray, prep: Plan, params):
    """The poincare table in parts: crossing rows (sorted by trajectory and time) with Birkhoff
    coordinates and the trajectory's group, replica and energy."""
    for start in range(0, max(1, len(pts)), POINCARE_ROWS_PER_PART):
        table = crossings_table(pts[start: start + POINCARE_ROWS_PER_PART], params)
        idx = table.trajectory.to_numpy()
        table.insert(1, "group", prep.group[idx])
        table.insert(2, "replica", prep.replica[idx])
        table.insert(3, "energy", prep.energy[idx])
        yield table
