"""Store access for the dashboard: validated run references, cached table reads, server-side reduction.

A run is referenced as ``STUDY/RUN_ID``; :func:`parse_run_ref` accepts nothing else, so no URL or
input can name a path outside the store.  Tables are cached by (path, mtime), so polling is cheap and
a table rewritten by a running study is picked up.
"""
from __future__ import annotations

import time
from functools import lru_cache
from pathlib import Path

import pandas as pd

from engine.store import RUN_ID, NAME, Store, StoreError, read_parquet, read_schema_names

KEY_COLUMNS = {"summary": ("group", "energy"), "trajectories": ("group", "replica"), "msd": ("group", "lag"),
               "bouts": ("group", "t_lo"), "poincare": ("trajectory", "energy"), "series": ("trajectory", "time"),
               "lyapunov_time": ("group", "time"), "ergodicity": ("group", "lag"),
               "propagator": ("group", "lag", "u_lo"), "ageing": ("group", "age", "lag")}
"""Columns every stored table of each kind has: a file without them is another table, not a damaged read."""


def parse_run_ref(ref: str) -> tuple[str, str]:
    """'STUDY/RUN_ID' -> (study, run_id); StoreError for anything else (.., slashes, absolute paths)."""
    if not isinstance(ref, str) or ref.count("/") != 1:
        raise StoreError(f"not a run reference: {ref!r}")
    study, run_id = ref.split("/")
    if not NAME.match(study) or study in (".", "..") or not RUN_ID.match(run_id):
        raise StoreError(f"not a run reference: {ref!r}")
    return study, run_id


class Data:
    def __init__(self, root: str | Path):
        self.store = Store(root)

    def catalogue(self) -> pd.DataFrame:
        return self.store.catalogue()

    def _path(self, ref: str, name: str) -> Path | None:
        """Where a run's table is, None if it has none (yet); StoreError if it is not a table file of
        that kind (a directory in its place, another table's columns)."""
        path = self.store.table_path(*parse_run_ref(ref), name)
        if not path.exists():
            return None
        if not path.is_file():
            raise StoreError(f"{ref}: {path.name} is damaged (not a file)")
        missing = [c for c in KEY_COLUMNS.get(name, ()) if c not in read_schema_names(path)]
        if missing:
            raise StoreError(f"{ref}: {path.name} is damaged (it has no {', '.join(missing)} column: another table?)")
        return path

    def table(self, ref: str, name: str, columns: tuple | None = None) -> pd.DataFrame | None:
        """The table of a run (only ``columns``, if given), or None if the run has none (yet)."""
        path = self._path(ref, name)
        if path is None:
            return None
        if columns:  # those the table has
            have = set(read_schema_names(path))
            columns = tuple(c for c in columns if c in have)
        return _read(str(path), path.stat().st_mtime_ns, tuple(columns) if columns else None).copy()

    def has_table(self, ref: str, name: str) -> bool:
        """Whether the run has table ``name`` (StoreError if it is damaged)."""
        return self._path(ref, name) is not None

    def group_rows(self, ref: str, name: str, group: int) -> pd.DataFrame | None:
        """The rows of one group of a per-group table (msd, bouts), read with a Parquet filter so a
        million-group run is not loaded whole; None if the run has no such table."""
        path = self._path(ref, name)
        if path is None:
            return None
        return read_parquet(path, filters=[("group", "==", int(group))])

    def fit_window(self, ref: str) -> tuple[float, float] | None:
        """The fit window (time) the run's alpha was fitted on, as the run stored it (Manifest.fit_window)."""
        return self.manifest(ref).fit_window

    def params(self, ref: str):
        """The run's model parameters from its manifest (the paper's if the manifest has none)."""
        return self.manifest(ref).parameters()

    def manifest(self, ref: str):
        """The run's engine.store.Manifest."""
        return self.store.manifest(*parse_run_ref(ref))

    def columns(self, ref: str, name: str) -> list[str]:
        """Column names of a run's table (from the Parquet schema; nothing else is read); [] if none."""
        path = self._path(ref, name)
        return read_schema_names(path) if path is not None else []

    def settled(self, refs, seconds: float) -> bool:
        """Whether every run in refs completed more than ``seconds`` ago (its manifest's ``finished``, read
        on this machine's clock): its tables will not change, and a page that drew it while it ran has
        had its polls to draw the final tables.  A completed run without a readable time is settled."""
        try:
            manifests = [self.manifest(ref) for ref in refs]
        except StoreError:
            return False
        return bool(refs) and all(m.status == "complete" and finished_ago(m.finished) > seconds for m in manifests)

    def tables(self, refs, name: str, columns: tuple | None = None) -> pd.DataFrame:
        """The named table of several runs, concatenated with a ``run`` column (the reference) and a
        ``label`` column (the run's label, or its reference: the legend text); empty if none has it."""
        parts = []
        for ref in refs or []:
            df = self.table(ref, name, columns)
            if df is not None and len(df):
                parts.append(df.assign(run=ref, label=self.manifest(ref).label or ref))
        return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()


@lru_cache(maxsize=64)
def _read(path: str, mtime_ns: int, columns: tuple | None = None) -> pd.DataFrame:
    return read_parquet(Path(path), columns)


def finished_ago(finished: str | None) -> float:
    """Seconds since a manifest's ``finished`` time (local, as the runner writes it); inf if unreadable."""
    try:
        return time.time() - time.mktime(time.strptime(finished, "%Y-%m-%dT%H:%M:%S"))
    except (TypeError, ValueError):
        return float("inf")
