"""What every claim module shares: the :class:`Claim` row and its verdicts, the runs it reads
(:class:`Run`, :class:`Runs`), the registry of claim modules (:func:`register`) and small helpers for
intervals and numbers in text.

A claim module (one per paper study, in :mod:`reproduction.claims`) holds its criteria constants, the
features it extracts, ``claims(runs)`` and ``figures(runs)``, and ends with ``register(...)``; the report
(:mod:`reproduction.report`) evaluates every registered module in registration order.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from engine.store import Manifest, Store, StoreError

AGREES, DISAGREES, NO_DATA = "agrees", "disagrees", "no data"

STUDY_FILES = Path(__file__).resolve().parents[2] / "studies"
"""The repository's study files, against which a run changed by ``--set`` is measured (:attr:`Run.cut_down`)."""
SIZE_KEYS = ("initial.grid", "initial.energy", "initial.replicas", "initial.states_per_energy", "integrate.duration")
"""Overrides of these keys change how many initial conditions a run holds, or how long it runs."""


@dataclass
class Claim:
    """One row of the report: the paper's statement, our number with its interval, the criterion used to
    call it agreeing (stated, so a reader can disagree with it), the verdict and the runs behind it."""

    topic: str
    paper: str
    ours: str
    criterion: str
    verdict: str
    source: str = ""


def verdict(ok) -> str:
    return AGREES if ok else DISAGREES


@dataclass
class Run:
    """A stored run as the claims read it; tables are read once, a damaged one is reported as missing
    (an empty table: its claims say "no data") and named in ``problems``."""

    study: str
    run_id: str
    manifest: Manifest
    store: Store
    problems: list = field(default_factory=list)
    _tables: dict = field(default_factory=dict, repr=False)

    @property
    def ref(self) -> str:
        return self.manifest.ref

    @property
    def settings(self) -> str:
        """The manifest's settings line and the ``--set`` overrides the run was made with: a run cut down
        (or changed) from its study file says so wherever its claims are shown."""
        extra = self.manifest.overrides
        return self.manifest.settings + (f"; run with --set {' --set '.join(extra)}" if extra else "")

    @cached_property
    def cut_down(self) -> str | None:
        """A sentence when ``--set`` overrides made the run smaller than its study file as written: fewer
        trajectories, or a shorter T (each on its own: twice the replicas do not make up for half the
        length), measured against ``studies/<study>.toml``; where that file cannot be read, any override of
        the :data:`SIZE_KEYS` counts.  None otherwise.  Its claims then judge another ensemble than the one
        the study was written to answer the paper with.  Measured once per run (the report asks three times)."""
        keys = [o.split("=", 1)[0].strip() for o in self.manifest.overrides or []]
        sized = [k for k in keys if k.startswith(SIZE_KEYS)]
        if not sized:
            return None
        from engine import study as study_mod

        m = self.manifest
        try:
            written = study_mod.load(STUDY_FILES / f"{self.study}.toml")
            n, duration = written.n_groups() * written.initial.replicas, written.integrate.duration
        except (OSError, ValueError):
            return f"{self.ref} was run with --set {', '.join(sized)} (its study file could not be read to measure it)"
        if not (m.n_trajectories and m.duration) or (m.n_trajectories >= n and m.duration >= duration * (1 - 1e-12)):
            return None
        return (f"{self.ref} is cut down from studies/{self.study}.toml by --set {', '.join(sized)}: "
                f"{m.n_trajectories} of {n} trajectories, T = {m.duration:g} of {duration:g} "
                f"({m.n_trajectories * m.duration / (n * duration):.0%} of the study's trajectory-time)")

    def table(self, name: str) -> pd.DataFrame:
        """A copy of the run's table ``name`` (empty if it has none, or it is damaged)."""
        if name not in self._tables:
            try:
                self._tables[name] = self.store.read_table(self.study, self.run_id, name)
            except StoreError as e:
                if "damaged" in str(e):
                    self.problems.append(str(e))
                self._tables[name] = pd.DataFrame()
        return self._tables[name].copy()


class Runs:
    """The runs of a report by paper study (the ``_full`` suffix dropped), oldest first, with a memo for
    features that a module's claims and figures both need."""

    def __init__(self, by_study: dict[str, list[Run]]):
        self.by_study = by_study
        self._memo: dict = {}

    def all(self, study: str) -> list[Run]:
        return list(self.by_study.get(study, []))

    def latest(self, study: str) -> Run | None:
        runs = self.by_study.get(study)
        return runs[-1] if runs else None

    def every(self) -> list[Run]:
        return [r for rs in self.by_study.values() for r in rs]

    def keys(self):
        return self.by_study.keys()

    def memo(self, key, compute: Callable):
        """``compute()`` once per ``key`` for these runs."""
        if key not in self._memo:
            self._memo[key] = compute()
        return self._memo[key]


@dataclass(frozen=True)
class Home:
    """One claim module: the paper studies it reads, its claims and its figures ((title, Figure) pairs)."""

    name: str
    studies: tuple[str, ...]
    claims: Callable[[Runs], list[Claim]]
    figures: Callable[[Runs], list]


REGISTRY: list[Home] = []
"""The claim modules, in registration (report) order."""


def register(module: str, studies: tuple[str, ...], claims: Callable, figures: Callable) -> None:
    """Register a claim module (called at the end of the module: ``register(__name__, STUDIES, claims,
    figures)``)."""
    name = module.rsplit(".", 1)[-1]
    if any(h.name == name for h in REGISTRY):
        raise ValueError(f"claim module {name!r} is registered twice")
    REGISTRY.append(Home(name, tuple(studies), claims, figures))


def median_ci(values: np.ndarray, n_boot: int = 2000, seed: int = 0) -> tuple[float, float, float]:
    """Median and its 95% bootstrap interval (resampling the values, i.e. the initial conditions)."""
    values = np.asarray(values, float)
    values = values[np.isfinite(values)]
    if values.size == 0:
        return np.nan, np.nan, np.nan
    rng = np.random.default_rng(seed)
    boot = np.median(rng.choice(values, (n_boot, values.size)), axis=1)
    return float(np.median(values)), float(np.percentile(boot, 2.5)), float(np.percentile(boot, 97.5))


def fmt(x: float, lo: float | None = None, hi: float | None = None, digits: int = 3) -> str:
    """``x [lo, hi]`` to ``digits`` significant digits; "n/a" for a number that is not finite."""
    if not np.isfinite(x):
        return "n/a"
    s = f"{x:.{digits}g}"
    if lo is not None and hi is not None and np.isfinite(lo) and np.isfinite(hi):
        s += f" [{lo:.{digits}g}, {hi:.{digits}g}]"
    return s


def combined(lo: float, hi: float, sys: float) -> tuple[float, float]:
    """A 95% interval widened by a systematic on each side (linear addition: conservative)."""
    sys = sys if np.isfinite(sys) else 0.0
    return lo - sys, hi + sys
