"""The results store: ``STORE/<study>/<run id>/`` with manifest.json and Parquet tables (docs/store.md).

Every file is written atomically (a temporary file in the same directory, then ``os.replace``), so a
reader -- the dashboard, ``threebody list`` -- never sees a partial file, even while a run writes or
after it was killed.  The catalogue of runs is the set of manifests, read on demand: there is no
shared index file that two concurrent runs could race on.  Runs never overwrite each other: a run
directory is created with ``exist_ok=False``.  This module does not import Taichi.
"""
from __future__ import annotations

import itertools
import json
import os
import re
import secrets
import shutil
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
from pydantic import BaseModel, ConfigDict

from .errors import StoreError  # noqa: F401 (raised here, re-exported)

TABLES = ("summary", "trajectories", "msd", "bouts", "poincare", "series", "lyapunov_time", "ergodicity", "propagator", "ageing",
          "swim")
RUN_ID = re.compile(r"^\d{8}-\d{6}-[0-9a-f]{6}$")
NAME = re.compile(r"^[A-Za-z0-9_.-]+$")


STATUSES = ("running", "interrupted", "failed", "complete")
DAMAGED, STALE = "damaged", "stale"
"""The catalogue's statuses of a run whose manifest cannot be read (its ``error`` says why; the rest of
the store is unaffected), and of a run marked running whose owner is gone (no process holds its lock:
killed with -9, or its machine went down); ``--resume`` continues a stale run."""


class RunLock:
    """An exclusive ``flock`` on the run's directory, held by the process that writes the run; the
    kernel drops it when that process ends, however it ends (kill -9 included), so a held lock means a
    live writer.  The lock is on the directory itself, not on a file in it, so deleting or replacing a
    file cannot let a second writer in; ``RUN/.lock`` only names the owner (host:pid) for messages.
    Where a filesystem cannot lock a directory, the ``.lock`` file is locked instead.  On a network
    filesystem without flock support the lock is advisory at best (docs/store.md)."""

    ACQUIRE_TRIES = 100
    """Tries 10 ms apart before a held lock is reported: a reader's :meth:`held` holds a shared lock for
    microseconds, which must not make a writer's start fail."""

    def __init__(self, run_dir: Path):
        self.dir = run_dir
        self.path = run_dir / ".lock"
        self.fd: int | None = None

    @staticmethod
    def _open(run_dir: Path) -> int:
        """A descriptor to lock: the directory, else (a filesystem that cannot) the .lock file."""
        import fcntl

        fd = os.open(run_dir, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
            fcntl.flock(fd, fcntl.LOCK_UN)
            return fd
        except BlockingIOError:
            return fd  # lockable, and locked by a writer now
        except OSError:
            os.close(fd)
            return os.open(run_dir / ".lock", os.O_RDWR | os.O_CREAT, 0o644)

    def acquire(self, owner: str) -> None:
        import fcntl

        fd = self._open(self.dir)
        for attempt in range(self.ACQUIRE_TRIES):
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if attempt == self.ACQUIRE_TRIES - 1:
                    os.close(fd)
                    try:
                        holder = self.path.read_text(errors="replace").strip()
                    except OSError:
                        holder = ""
                    raise StoreError(f"run {self.dir.parent.name}/{self.dir.name} is being written by "
                                     f"{holder or 'another process'}; wait for it to finish or stop it first") from None
                time.sleep(0.01)
        self.fd = fd
        atomic_write_bytes(self.path, owner.encode())
        remove_temporary_files(self.dir)  # left by a writer killed mid-write: only the lock holder writes here

    def moved(self, run_dir: Path) -> None:
        """The locked directory was renamed to ``run_dir`` (the lock is on its inode: it stays held)."""
        self.dir, self.path = run_dir, run_dir / ".lock"

    def release(self) -> None:
        if self.fd is not None:
            os.close(self.fd)  # closing drops the flock
            self.fd = None

    @staticmethod
    def held(run_dir: Path) -> bool:
        """Whether some process holds the run's lock now."""
        import fcntl

        try:
            fd = RunLock._open(run_dir)
        except OSError:
            return False
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
            return False
        except BlockingIOError:
            return True
        finally:
            os.close(fd)


def remove_temporary_files(run_dir: Path) -> list[Path]:
    """Remove the temporary files of atomic writes (``.NAME.XXXX.tmp``) in a run directory and its
    chunks; returns them.  Only for the holder of the run's lock."""
    found = [p for d in (run_dir, run_dir / "chunks") if d.is_dir() for p in d.glob(".*.tmp")]
    for p in found:
        p.unlink(missing_ok=True)
    return found


SCHEMA_VERSION = 2
"""The manifest's layout: 2 added ``schema_version`` and ``fits`` (the resolved settings the fits used);
1 is every run written before, read through the same accessors (docs/store.md, "Runs outlive the code")."""

EARLIER_WINDOW_FRACTION = (1 / 20, 1 / 2)
"""The fit window of a schema-1 run that stored none: [d/20, d/2] of its segment, the default of every release
that wrote schema 1 (frozen here: today's default may differ)."""


class Manifest(BaseModel):
    """``manifest.json`` of a run: the study as run, versions, settings, status, progress and timings.

    Unknown keys (from a newer version) are kept; every reader (cli, dashboard, report) reads these
    fields and accessors, never the JSON, and nothing re-validates the stored study against today's
    schema: a run written by an earlier release reads as it was written."""

    model_config = ConfigDict(extra="allow", validate_assignment=True)

    schema_version: int = 1
    """The manifest layout (SCHEMA_VERSION when written now; 1 for runs that predate the field)."""
    study_name: str
    run_id: str
    label: str | None = None
    """A short name the user gave the run (``threebody run --label``)."""
    overrides: list[str] | None = None
    """The ``--set SECTION.KEY=VALUE`` overrides the study was run with (already applied to ``study``)."""
    fingerprint: str | None = None
    study: dict = {}
    versions: dict = {}
    arch: str | None = None
    precision: str | None = None
    integrator: str | None = None
    dt: float | None = None
    duration: float | None = None
    n_groups: int | None = None
    n_trajectories: int | None = None
    n_chunks: int | None = None
    status: str = "running"
    progress: float = 0.0
    started: str | None = None
    finished: str | None = None
    wall_s: float = 0.0
    steps_per_s: float | None = None
    error: str | None = None
    poincare_dropped: int | None = None
    phases: dict | None = None
    """Wall seconds by phase: plan, integrate, checkpoint, fit, store (summed over resumed sessions)."""
    checkpoint_bytes: int | None = None
    """Bytes of checkpoints written."""
    owner: str | None = None
    """host:pid of the process that last wrote the run."""
    heartbeat: str | None = None
    """When that process last recorded progress (ISO time)."""
    n_excluded: int | None = None
    """Trajectories left out of the statistics (a status bit set); ``warnings`` says why."""
    warnings: list[str] = []
    dask_traffic: dict | None = None
    """Pickled bytes the client sent to and received from Dask workers, the slices run there, and apart
    (``final``) the final states fetched for the tables."""
    groups_fitted_ahead: int | None = None
    """Groups whose row tables (msd, bouts, ...) were handed to the writers while chunks still integrated
    (a run whose workers integrate: engine.finishing.RowsAhead); None where the tables came at the end."""
    force: str | None = None
    """The form of the springs' L / r the run integrated with (engine.kernels.forces), its study's
    ``integrate.force`` resolved; None in runs from before the setting, which divided."""
    fits: dict | None = None
    """The resolved settings the fits used (engine.study.Study.fit_settings): per observable (the MSD's
    segment, lags, fit window and systematic windows; the bouts' smoothing window and cutoff rule), the
    bootstrap, the motion classes' thresholds; None for runs of schema 1."""

    @property
    def ref(self) -> str:
        """``STUDY/RUN_ID``."""
        return f"{self.study_name}/{self.run_id}"

    @property
    def settings(self) -> str:
        """One line: arch, precision, integrator, dt, duration."""
        return (f"{self.arch}, {self.precision}, {self.integrator}, dt {self.dt}, "
                f"T {self.duration if self.duration is None else format(self.duration, 'g')}")

    @property
    def integration(self) -> tuple[str | None, float, str | None]:
        """(integrator, dt, precision): what the robustness comparisons vary."""
        return self.integrator, float(self.dt if self.dt is not None else "nan"), self.precision

    @property
    def variant(self) -> str:
        """``integrator dt=DT precision`` (and the force's form where it is not the division): the run's
        integration in a legend or a sentence."""
        integrator, dt, precision = self.integration
        return f"{integrator} dt={dt:g} {precision}" + (f" force={self.force}" if self.force not in (None, "divide") else "")

    def observable(self, name: str) -> dict | None:
        """The settings the run used for observable ``name``, None if it was off: the resolved ones it
        stored (schema 2), else its study section as stored, raw (schema 1)."""
        if self.fits is not None:
            return (self.fits.get("observe") or {}).get(name)
        section = (self.study.get("observe") or {}).get(name)
        return dict(section) if isinstance(section, dict) else None

    @property
    def segment(self) -> float:
        """The MSD segment d (time), NaN without the segment estimator."""
        msd = self.observable("msd")
        return float(msd.get("segment", "nan")) if msd else float("nan")

    @property
    def fit_window(self) -> tuple[float, float] | None:
        """The window (time) alpha was fitted on: the segment estimator's, else the multi-tau one's; None if
        neither ran.  A schema-1 run without a window of its own used [d/20, d/2] (EARLIER_WINDOW_FRACTION)."""
        for name in ("msd", "multitau"):
            cfg = self.observable(name)
            if cfg is None:
                continue
            window = cfg.get("fit_window") or cfg.get("window")
            if window:
                return float(window[0]), float(window[1])
            if name == "msd" and np.isfinite(self.segment):
                return self.segment * EARLIER_WINDOW_FRACTION[0], self.segment * EARLIER_WINDOW_FRACTION[1]
        return None

    @property
    def bout_window(self) -> float | None:
        """The bouts' smoothing window (time) as the run used it, None without bouts."""
        bouts = self.observable("bouts")
        if bouts is None:
            return None
        value = bouts.get("smoothing_window", bouts.get("window"))
        return float(value) if value is not None else None

    @property
    def family(self) -> str:
        """The initial-condition family of the study as run."""
        return (self.study.get("initial") or {}).get("family", "normal_modes")

    @property
    def replicas(self) -> int | None:
        return (self.study.get("initial") or {}).get("replicas")

    @property
    def description(self) -> str | None:
        return (self.study.get("study") or {}).get("description") or None

    @property
    def model(self) -> dict:
        """The study's [model] section (masses, stiffness, rest_lengths); empty if not recorded."""
        return self.study.get("model") or {}

    def parameters(self):
        """The run's engine.model.Parameters (the paper's if the manifest records no [model])."""
        from .model import Parameters

        springs = {k: v for k, v in self.model.items() if k in ("masses", "stiffness", "rest_lengths")}
        return Parameters(**springs)

    @property
    def radius(self) -> float | None:
        """The sphere's radius of a run of the spherical model, None in the plane."""
        return self.model.get("radius")

    def to_json(self) -> dict:
        return self.model_dump(mode="json", exclude_none=True)


_UMASK = os.umask(0)
os.umask(_UMASK)


@contextmanager
def _atomic(path: Path):
    """Yield a temporary path beside ``path``; on success it is fsynced, made 0644 (less the umask) and
    renamed onto ``path``, on any failure removed, so readers see the old file or the new one whole."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        yield tmp
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644 & ~_UMASK)  # mkstemp makes 0600; results are for reading
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write(path: Path, write) -> None:
    """Write ``path`` atomically by calling ``write(f)`` on a binary file object (streamed to disk)."""
    with _atomic(path) as tmp, open(tmp, "wb") as f:
        write(f)


def atomic_write_bytes(path: Path, data: bytes) -> None:
    atomic_write(path, lambda f: f.write(data))


def atomic_write_json(path: Path, obj) -> None:
    atomic_write_bytes(path, json.dumps(obj, indent=2, sort_keys=True, default=str).encode())


ROW_GROUP_ROWS = 1 << 16
"""Rows per Parquet row group at most: the dashboard reads one group's rows with a filter on ``group``,
which decodes only the row groups whose statistics can hold it, so a million-row summary or
trajectories table is not decoded whole for one group page (benchmarks/row_groups.py)."""


DICTIONARY_SHARE = 0.01
"""A column is dictionary-encoded when its first row group has at most this share of distinct values."""


def dictionary_columns(df: pd.DataFrame) -> list[str]:
    """The columns worth Parquet's dictionary encoding: categoricals and strings, and columns with few
    distinct values in the first row group of ``df`` (a table's first part; a dictionary is kept per
    row group, so what repeats within one is what it saves).  Arrow tries a dictionary on every column
    by default and gives up only when it overflows, so on columns of distinct floats (an msd column) or
    ids (``group``, 33 rows each in an msd table) it hashes every value for little: writing the msd rows
    of 10^5 groups took 0.62-0.74 s that way and 0.37-0.40 s (and 20% fewer bytes) with the dictionary
    kept to the columns that repeat.  Counting the distinct values of the first row group only, not of
    the whole part, keeps the choice itself cheap: on a 10^6-row summary of 35 columns it took 1.85 s
    counted over every row (benchmarks/RESULTS.md)."""
    head = df.iloc[:ROW_GROUP_ROWS]
    limit = DICTIONARY_SHARE * len(head)
    return [name for name in df.columns
            if isinstance(df[name].dtype, pd.CategoricalDtype) or pd.api.types.is_string_dtype(df[name].dtype)
            or head[name].nunique() <= limit]


KEY_COLUMNS = ("group", "trajectory")
"""The columns a table is read by with a filter (the dashboard reads one group's rows: ``group == g``): the
only ones whose minima and maxima per row group are written (what a filter prunes row groups by).
Statistics on every other column were a fifth of the time of writing the msd rows and serve no read of
ours."""


def encodings(df: pd.DataFrame) -> dict:
    """The ParquetWriter settings of a table whose first part is ``df``: zstd; the dictionary encoding of
    :func:`dictionary_columns`; the other float columns byte-stream split (the bytes of each position
    together, which zstd compresses ~10% better, and sooner); statistics (per row group) on
    :data:`KEY_COLUMNS` only."""
    dictionary = dictionary_columns(df)
    split = {name: "BYTE_STREAM_SPLIT" for name in df.columns
             if name not in dictionary and pd.api.types.is_float_dtype(df[name].dtype)}
    return {"compression": "zstd", "use_dictionary": dictionary, "column_encoding": split or None,
            "write_statistics": [c for c in KEY_COLUMNS if c in df.columns]}


def atomic_write_parquet(path: Path, parts) -> None:
    """Write a DataFrame, or an iterable of DataFrames with one schema (a part of at most
    :data:`ROW_GROUP_ROWS` rows is one row group, a larger one is split; a large table never needs to be
    in memory at once), to ``path`` atomically, with the :func:`encodings` of the first part."""
    parts = [parts] if isinstance(parts, pd.DataFrame) else parts
    with _atomic(path) as tmp:
        writer = None
        try:
            for df in parts:
                table = pa.Table.from_pandas(df, preserve_index=False, nthreads=1)  # a part is small: threads cost more
                if writer is None:
                    writer = pq.ParquetWriter(tmp, table.schema, **encodings(df))
                writer.write_table(table.cast(writer.schema), row_group_size=ROW_GROUP_ROWS)
            if writer is None:
                raise StoreError(f"{path.name}: nothing to write")
        finally:
            if writer is not None:
                writer.close()


CATALOGUE = ("study", "run_id", "label", "description", "status", "progress", "n_groups", "n_trajectories", "replicas",
             "arch", "precision", "integrator", "dt", "duration", "overrides", "started", "finished", "wall_s",
             "steps_per_s", "owner", "heartbeat", "size_bytes", "tables", "error")
CATALOGUE_FIELDS = ("study_name", "run_id", "label", None, "status", "progress", "n_groups", "n_trajectories", None,
                    "arch", "precision", "integrator", "dt", "duration", None, "started", "finished", "wall_s",
                    "steps_per_s", "owner", "heartbeat", None, None, "error")
"""Catalogue columns and the manifest field each comes from (None: computed from the study as run or the
run directory)."""


def _study_columns(m: "Manifest") -> dict:
    """The catalogue columns read from the study as run: its description, the replicas per group and
    the ``--set`` overrides it was run with (joined by "; ")."""
    return {"description": m.description, "replicas": m.replicas,
            "overrides": "; ".join(m.overrides) if m.overrides else None}


def _read_manifest(path: Path) -> Manifest:
    """Raises OSError, ValueError (bad JSON, not an object) or pydantic's ValidationError (a ValueError)."""
    raw = json.loads(path.read_text())
    if not isinstance(raw, dict):
        raise ValueError("manifest is not a JSON object")
    return Manifest.model_validate(raw)


def damage(error: BaseException) -> str:
    """One line saying why a file could not be read (the first problem of a validation error)."""
    if hasattr(error, "errors"):  # pydantic's ValidationError
        first = error.errors()[0]
        return f"{'.'.join(map(str, first['loc'])) or 'top level'}: {first['msg']}"
    text = str(error).splitlines()[0] if str(error) else ""
    return f"{type(error).__name__}: {text}" if text else type(error).__name__


def _tree_size(path: Path) -> int:
    """Bytes under path; files that vanish meanwhile (checkpoints removed at completion) count 0."""
    total = 0
    for root, _, files in os.walk(path):
        for name in files:
            try:
                total += os.stat(os.path.join(root, name)).st_size
            except FileNotFoundError:
                pass
    return total


class Store:
    """A results store rooted at ``root`` (default ./results)."""

    def __init__(self, root: str | Path = "results"):
        self.root = Path(root)

    # ------------------------------------------------------------------ paths, validated
    def run_dir(self, study: str, run_id: str) -> Path:
        """The directory of a run; refuses anything that is not a plain study name and run id, so no
        path outside the store can be named."""
        if not NAME.match(study or "") or study in (".", ".."):
            raise StoreError(f"not a study name: {study!r}")
        if not RUN_ID.match(run_id or ""):
            raise StoreError(f"not a run id: {run_id!r} (expected YYYYMMDD-HHMMSS-xxxxxx)")
        return self.root / study / run_id

    def new_run(self, study: str, prepare=None) -> tuple[str, Path]:
        """A fresh run directory ``STUDY/RUN_ID`` (the id never reused).  With ``prepare(path, run_id)``
        the directory is made visible whole: it is prepared under a hidden name (its manifest, study
        file and lock written by ``prepare``) and then renamed into place, so no reader ever sees a run
        without its manifest, nor an unlocked one that a --resume could take over."""
        self.run_dir(study, "20000101-000000-000000")  # the study name is one
        for _ in range(10):
            run_id = time.strftime("%Y%m%d-%H%M%S") + "-" + secrets.token_hex(3)
            path = self.run_dir(study, run_id)
            if prepare is None:
                try:
                    path.mkdir(parents=True, exist_ok=False)
                    return run_id, path
                except FileExistsError:
                    continue
            path.parent.mkdir(parents=True, exist_ok=True)
            hidden = Path(tempfile.mkdtemp(prefix=f".{run_id}.", dir=path.parent))
            try:
                prepare(hidden, run_id)
                if path.exists():
                    raise FileExistsError(path)
                os.rename(hidden, path)
                return run_id, path
            except FileExistsError:
                shutil.rmtree(hidden, ignore_errors=True)
                continue
            except BaseException:
                shutil.rmtree(hidden, ignore_errors=True)
                raise
        raise StoreError("could not create a fresh run directory")

    # ------------------------------------------------------------------ manifests
    def write_manifest(self, path: Path, manifest: Manifest) -> None:
        atomic_write_json(path / "manifest.json", manifest.to_json())

    def manifest(self, study: str, run_id: str) -> Manifest:
        path = self.run_dir(study, run_id) / "manifest.json"
        try:
            m = _read_manifest(path)
        except FileNotFoundError:
            if path.parent.is_dir():
                raise StoreError(f"run {study}/{run_id} is damaged: it has no manifest.json") from None
            raise StoreError(f"no run {study}/{run_id} in {self.root}") from None
        except (OSError, ValueError) as e:
            raise StoreError(f"run {study}/{run_id} is damaged: manifest.json: {damage(e)}") from None
        if (m.study_name, m.run_id) != (study, run_id):
            raise StoreError(f"run {study}/{run_id} is damaged: its manifest.json names run {m.study_name}/{m.run_id}")
        return m

    def run_dirs(self) -> list[Path]:
        """Every run directory of the store (``STUDY/RUN_ID`` by name), with a manifest or not; hidden
        folders (``.requests``, engine.requests) are not studies."""
        if not self.root.is_dir():
            return []
        return sorted(p for p in self.root.glob("*/*") if p.is_dir() and NAME.match(p.parent.name)
                      and not p.parent.name.startswith(".") and RUN_ID.match(p.name))

    def catalogue(self) -> pd.DataFrame:
        """One row per run directory: study, run_id (the directory's names), status, progress, sizes, arch,
        precision, timings.  A directory whose manifest is missing, unreadable or names another run is
        listed as damaged with the reason."""
        rows = []
        for run_dir in self.run_dirs():
            study, run_id = run_dir.parent.name, run_dir.name
            try:
                m = _read_manifest(run_dir / "manifest.json")
                if (m.study_name, m.run_id) != (study, run_id):
                    raise ValueError(f"it names run {m.study_name}/{m.run_id}, not this directory")
                row = {c: getattr(m, f) for c, f in zip(CATALOGUE, CATALOGUE_FIELDS) if f} | _study_columns(m)
                if m.status == "running" and not RunLock.held(run_dir):
                    row["status"] = STALE
            except FileNotFoundError:
                row = ({"study": study, "run_id": run_id, "status": "running", "progress": 0.0}  # starting
                       if RunLock.held(run_dir) else
                       {"study": study, "run_id": run_id, "status": DAMAGED, "progress": 0.0,
                        "error": "no manifest.json (the run was stopped before it wrote one, or it was removed)"})
            except (OSError, ValueError) as e:  # shown, with the reason, instead of hiding the run or the store
                row = {"study": study, "run_id": run_id, "status": DAMAGED, "progress": 0.0,
                       "error": f"manifest.json: {damage(e)}"}
            row.update(size_bytes=_tree_size(run_dir),
                       tables=",".join(t for t in TABLES if (run_dir / f"{t}.parquet").exists()))
            rows.append(row)
        return pd.DataFrame(rows, columns=list(CATALOGUE))

    def find_run(self, run: str) -> tuple[str, str]:
        """Resolve ``STUDY/RUN_ID``, a bare run id, or ``STUDY`` (its latest run) to (study, run_id)."""
        cat = self.catalogue()
        if "/" in run:
            study, run_id = run.split("/", 1)
            self.run_dir(study, run_id)
            hit = cat[(cat.study == study) & (cat.run_id == run_id)]
        elif RUN_ID.match(run):
            hit = cat[cat.run_id == run]
        else:
            hit = cat[cat.study == run].sort_values("run_id").tail(1)
        if hit.empty:
            raise StoreError(f"no run {run!r} in {self.root}")
        return hit.iloc[0].study, hit.iloc[0].run_id

    # ------------------------------------------------------------------ tables
    def write_table(self, path: Path, name: str, df, allow_empty: bool = False) -> None:
        """Write table ``name`` of the run at ``path``: a DataFrame, or an iterable of DataFrame parts
        (one row group each).  No parts at all is an error unless ``allow_empty`` (then nothing is written)."""
        if name not in TABLES:
            raise StoreError(f"unknown table {name!r}")
        parts = iter([df] if isinstance(df, pd.DataFrame) else df)
        first = next(parts, None)
        if first is None and allow_empty:
            return
        atomic_write_parquet(path / f"{name}.parquet", itertools.chain([first] if first is not None else [], parts))

    def table_path(self, study: str, run_id: str, name: str) -> Path:
        """Where table ``name`` of a run is (whether or not it exists yet)."""
        if name not in TABLES:
            raise StoreError(f"unknown table {name!r}; tables are {', '.join(TABLES)}")
        return self.run_dir(study, run_id) / f"{name}.parquet"

    def read_table(self, study: str, run_id: str, name: str, columns=None) -> pd.DataFrame:
        path = self.table_path(study, run_id, name)
        if not path.exists():
            raise StoreError(f"run {study}/{run_id} has no {name} table")
        return read_parquet(path, columns)


@contextmanager
def _reading(path: Path):
    """Reading a Parquet table of the store: a damaged file (truncated, not Parquet, unreadable) raises a
    StoreError naming it, never pyarrow's own error."""
    try:
        yield
    except (pa.ArrowException, OSError) as e:
        raise StoreError(f"{path.parent.parent.name}/{path.parent.name}: {path.name} is damaged ({damage(e)})") from None


def read_parquet_ends(path: Path, columns=None, rows: int = 5) -> tuple[pd.DataFrame, int]:
    """The first and last ``rows`` rows of a Parquet table of the store (index: their row numbers) and its
    row count, read from the row groups that hold them only (a 10^6-row summary is not decoded whole to
    show ten rows); a damaged file raises a StoreError naming it."""
    with _reading(path):
        f = pq.ParquetFile(path)
        n = f.metadata.num_rows
        bounds = np.cumsum([0] + [f.metadata.row_group(i).num_rows for i in range(f.num_row_groups)])
        wanted = [i for i in range(f.num_row_groups) if bounds[i] < rows or bounds[i + 1] > n - rows]
        df = f.read_row_groups(wanted, columns=list(columns) if columns else None).to_pandas()
    df.index = np.concatenate([np.arange(bounds[i], bounds[i + 1]) for i in wanted]) if wanted else []
    return (df if len(df) <= 2 * rows else pd.concat([df.iloc[:rows], df.iloc[-rows:]])), n


def read_parquet(path: Path, columns=None, filters=None) -> pd.DataFrame:
    """A Parquet table of the store; a damaged file raises a StoreError naming it (:func:`_reading`)."""
    with _reading(path):
        return pq.read_table(path, columns=list(columns) if columns else None, filters=filters).to_pandas()


def read_schema_names(path: Path) -> list[str]:
    """Column names of a Parquet table (its footer only); StoreError if the file is damaged."""
    with _reading(path):
        return list(pq.read_schema(path).names)
