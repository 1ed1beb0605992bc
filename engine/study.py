"""Study files: TOML read with tomllib, validated with pydantic, expanded into groups of initial conditions.

Every key is documented in docs/study-format.md.  Unknown keys, wrong types and out-of-range values
raise :class:`StudyError` with one line naming the file, the key and what is allowed; nothing runs.
"""
from __future__ import annotations

import hashlib
import json
import math
import re
from pathlib import Path
from typing import ClassVar, Literal

import numpy as np
import pandas as pd
from pydantic import Field, ValidationError, create_model, field_validator, model_validator

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from .errors import StudyError  # noqa: F401 (raised here, re-exported)
from .integration import ARCHES, FORCE_SETTINGS, INTEGRATORS, PRECISIONS, Integration
from .observables import REGISTRY, MSDConfig, ObserveConfig, RotationConfig
from .observables.base import Strict as _Strict
from .observables.base import check_sample_count
from .observables.base import finite as _finite


class StudySection(_Strict):
    name: str = Field(pattern=r"^[A-Za-z0-9_-][A-Za-z0-9_.-]*$", max_length=100, description="study name: letters, "
                      "digits, _ . -, not starting with a dot (at most 100: it names a directory)")
    description: str = ""


class ModelSection(_Strict):
    quiet_defaults: ClassVar[tuple[str, ...]] = ("geometry", "radius")
    masses: list[float] = Field(default=[1.0, 1.0, 1.0], min_length=3, max_length=3)
    stiffness: list[float] = Field(default=[1.0, 1.0, 1.0], min_length=3, max_length=3)
    rest_lengths: list[float] = Field(default=[2.0, 2.0, 2.0], min_length=3, max_length=3)
    geometry: Literal["plane", "sphere"] = Field(default="plane", description="the plane, or a sphere of radius "
                                                 "`radius` (docs/physics.md, \"On a sphere\")")
    radius: float | None = Field(default=None, gt=0, description="sphere: its radius R")

    @model_validator(mode="after")
    def _geometry(self):
        _finite([self.radius])
        if (self.geometry == "sphere") != (self.radius is not None):
            raise ValueError("a sphere needs its radius (model.radius = R > 0), and only a sphere has one")
        if self.geometry == "sphere" and min(self.rest_lengths) <= 0:
            raise ValueError("the spherical model needs rest lengths > 0")
        return self

    @field_validator("masses", "stiffness")
    @classmethod
    def _positive(cls, v):
        _finite(v)
        if any(x <= 0 for x in v):
            raise ValueError("every entry must be > 0")
        return v

    @field_validator("rest_lengths")
    @classmethod
    def _lengths(cls, v):
        _finite(v)
        if any(x < 0 for x in v) or (0 in v and any(v)):
            raise ValueError("every entry must be > 0, or all three 0 (zero rest length: the integrable limit)")
        return v


MAX_GROUPS = 10**8
MAX_TRAJECTORIES = 10**9
"""Bounds of one study (trajectory indices stay well inside int32 on the device)."""

RANDOM_FAMILIES = ("energy_shell", "microcanonical")
"""Families that draw states_per_energy random states at each energy (no amplitudes or phases given)."""

GRID_PARAMETER = re.compile(r"^(energy|amplitudes\[[0-2]\]|phases\[[0-2]\]|phase_difference|amplitude_ratio|J1_over_J2|psi1"
                            r"|angular_momentum)$")
SECTION_AXES = ("J1_over_J2", "psi1")
"""The grid axes of the ``section`` family: Birkhoff coordinates on the section dw3 = 0."""


class GridAxis(_Strict):
    """One axis of a 1- or 2-D grid: values, or start/stop/num (linspace)."""

    parameter: str
    values: list[float] | None = None
    start: float | None = None
    stop: float | None = None
    num: int | None = Field(default=None, ge=1, le=100_000)

    @field_validator("parameter")
    @classmethod
    def _known(cls, v):
        if not GRID_PARAMETER.match(v):
            raise ValueError("must be one of energy, amplitudes[0..2], phases[0..2], phase_difference "
                             "(phases[1] - phases[2] for normal_modes, phases[0] - phases[1] for shape_modes), "
                             "amplitude_ratio (amplitudes[1] / amplitudes[0]), angular_momentum, and for the "
                             "section family J1_over_J2 and psi1")
        return v

    @field_validator("values", "start", "stop")
    @classmethod
    def _fin(cls, v):
        return _finite(v)

    @model_validator(mode="after")
    def _one_form(self):
        if (self.values is None) == (self.num is None):
            raise ValueError("give either values = [...] or start, stop and num")
        if self.num is not None and (self.start is None or self.stop is None):
            raise ValueError("start, stop and num go together")
        return self

    def points(self) -> np.ndarray:
        if self.values is not None:
            return np.asarray(self.values, float)
        return np.linspace(self.start, self.stop, self.num)


class InitialSection(_Strict):
    quiet_defaults: ClassVar[tuple[str, ...]] = ("angular_momentum", "states", "shadows", "energy_along_ray")
    family: Literal["normal_modes", "shape_modes", "energy_shell", "microcanonical", "section", "explicit"] = "normal_modes"
    amplitudes: list[float] = Field(default=[1.3, 1.3, 1.3], min_length=3, max_length=3)
    phases: list[float] = Field(default=[0.0, math.pi / 8, 0.0], min_length=3, max_length=3)
    energy: list[float] | None = Field(default=None, description="rescale to these exact energies (a sweep)")
    states_per_energy: int = Field(default=1, ge=1, le=10**8, description="energy_shell, microcanonical: random "
                                   "states per energy")
    replicas: int = Field(default=10, ge=1, le=10_000)
    perturbation: float = Field(default=1e-8, ge=0)
    seed: int = Field(default=0, ge=0, le=2**32 - 1)
    allow_collisions: bool = Field(default=False, description="allow E >= 2, where two masses can collide")
    pair_share: float = Field(default=0.5, gt=0, le=1, description="section: linearised share of E in the "
                              "degenerate pair (omega J2 = pair_share E)")
    psi2: float = Field(default=0.0, description="section: the fixed angle psi2")
    angular_momentum: float = Field(default=0.0, description="L of every state (a rigid rotation; normal_modes, "
                                    "shape_modes, microcanonical): docs/physics.md, \"Angular momentum\"")
    energy_along_ray: Literal["built", "closed_form"] = Field(
        default="built", description="normal_modes, energy_shell: how the exact-energy rescale evaluates E(s) "
        "along an amplitude ray: by building each trial state (the paper studies' bits), or in closed form "
        "(the rescale of 10^6 map cells 6.2 -> 1.9 s; the same energies to round-off, the scales a few units in "
        "the last place apart): docs/physics.md, \"Initial conditions\"")
    grid: list[GridAxis] = Field(default_factory=list, max_length=2)
    states: list[list[float]] | None = Field(default=None, max_length=10_000, description="explicit: one state per "
                                             "group, x1 y1 x2 y2 x3 y3 then the six velocity components")
    shadows: list[list[float]] | None = Field(default=None, max_length=10_000, description="explicit: each state's "
                                              "Lyapunov shadow, in the same order (default: drawn as for any family)")

    @field_validator("amplitudes", "phases", "perturbation", "pair_share", "psi2", "angular_momentum")
    @classmethod
    def _fin(cls, v):
        return _finite(v)

    @field_validator("states", "shadows")
    @classmethod
    def _twelve(cls, v):
        if v is not None:
            if not v or any(len(row) != 12 for row in v):
                raise ValueError("each state is 12 numbers: x1 y1 x2 y2 x3 y3, then the six velocity components")
            _finite([x for row in v for x in row])
        return v

    @model_validator(mode="after")
    def _closed_form_rescales(self):
        if self.energy_along_ray != "closed_form":
            return self
        if self.family not in ("normal_modes", "energy_shell"):
            raise ValueError(f"energy_along_ray = \"closed_form\" is for the normal_modes and energy_shell "
                             f"families, whose states are linear in the amplitude scale; family {self.family!r} is not")
        if self.family == "normal_modes" and self.energy is None and not any(ax.parameter == "energy" for ax in self.grid):
            raise ValueError("energy_along_ray = \"closed_form\" changes only the rescale to exact energies, "
                             "and this study asks for none (no initial.energy, no energy grid axis)")
        return self

    @model_validator(mode="after")
    def _explicit(self):
        if self.family != "explicit":
            if self.states is not None or self.shadows is not None:
                raise ValueError("states and shadows belong to the explicit family")
            return self
        if self.states is None:
            raise ValueError("the explicit family needs states = [[x1, y1, x2, y2, x3, y3, vx1, ...], ...]")
        if self.shadows is not None and len(self.shadows) != len(self.states):
            raise ValueError(f"{len(self.shadows)} shadows for {len(self.states)} states: give one per state")
        if self.replicas != 1 or self.energy is not None or self.grid or self.angular_momentum != 0:
            raise ValueError("the explicit family runs its states as given: replicas = 1, and no energy, grid or "
                             "angular_momentum (each state carries its own)")
        return self

    @field_validator("energy")
    @classmethod
    def _energies(cls, v):
        if v is not None:
            _finite(v)
            if not v or any(e <= 0 for e in v):
                raise ValueError("energies must be a non-empty list of numbers > 0")
        return v


class IntegrateSection(_Strict):
    quiet_defaults: ClassVar[tuple[str, ...]] = ("force",)
    dt: float = Field(default=0.01, gt=0)
    duration: float = Field(default=1e4, gt=0)
    integrator: Literal[INTEGRATORS] = "euler"
    precision: Literal[PRECISIONS] = "f64"
    arch: Literal[ARCHES] = "cpu"
    sample_stride: int = Field(default=10, ge=1, le=10**6)
    slice_steps: int | None = Field(default=None, ge=1, le=2**40, description="steps per time slice (checkpoint); auto")
    force: Literal[FORCE_SETTINGS] = Field(default="divide", description="the springs' L / r: divide, rsqrt (no "
                                           "division), or auto (the faster here, measured; recorded in the manifest)")

    @field_validator("dt", "duration")
    @classmethod
    def _fin(cls, v):
        return _finite(v)

    @model_validator(mode="after")
    def _whole(self):
        n = round(self.duration / self.dt)
        if abs(n * self.dt - self.duration) > 1e-9 * self.duration or n % self.sample_stride:
            raise ValueError(f"duration / dt = {self.duration / self.dt:g} must be a whole multiple of "
                             f"sample_stride = {self.sample_stride}")
        if self.slice_steps is not None and self.slice_steps % self.sample_stride:
            raise ValueError("slice_steps must be a multiple of sample_stride")
        check_sample_count(self.duration, self.sample_dt)
        return self

    @property
    def n_steps(self) -> int:
        return round(self.duration / self.dt)

    @property
    def sample_dt(self) -> float:
        """Time between two sample points (observers, theta1 unwrapping): dt * sample_stride."""
        return self.integration.sample_dt

    @property
    def integration(self) -> Integration:
        return Integration(self.dt, self.integrator, self.precision, self.arch, self.sample_stride, self.force)


def _observe_field(name: str, cls):
    """The MSD is on by default; every other observable is off unless its section is present."""
    return (cls | None, Field(default_factory=cls) if name == "msd" else None)


class _ObserveBase(_Strict):
    def to_config(self) -> ObserveConfig:
        return ObserveConfig(**{name: getattr(self, name) for name in type(self).model_fields})


ObserveSection = create_model("ObserveSection", __base__=_ObserveBase,
                              **{name: _observe_field(name, cls) for name, cls in REGISTRY.items()})
ObserveSection.quiet_defaults = tuple(name for name, cls in REGISTRY.items() if cls.quiet_when_off)
"""``[observe]``: one optional sub-section per observable registered when this module is imported
(engine.observables), each its config."""


class RunSection(_Strict):
    chunk_size: int = Field(default=65536, ge=1, le=1 << 27, description="trajectories per chunk (a Dask task, one "
                            "ensemble on the device)")
    n_boot: int = Field(default=200, ge=0, le=100_000)
    checkpoint_every: float = Field(default=300.0, gt=0, description="seconds of wall time between checkpoints")


class Study(_Strict):
    study: StudySection
    model: ModelSection = Field(default_factory=ModelSection)
    initial: InitialSection = Field(default_factory=InitialSection)
    integrate: IntegrateSection = Field(default_factory=IntegrateSection)
    observe: ObserveSection = Field(default_factory=ObserveSection)
    run: RunSection = Field(default_factory=RunSection)

    # ------------------------------------------------------------------ derived
    def fingerprint(self) -> str:
        """Hash of the study content, used to match a run for --resume."""
        return hashlib.sha256(json.dumps(self.model_dump(mode="json"), sort_keys=True).encode()).hexdigest()[:16]

    def observe_config(self) -> ObserveConfig:
        """The observables of the run: ``[observe]``, and for a study that carries angular momentum
        (:attr:`turns`) the ``rotation`` observable on the MSD's and the bouts' settings unless it is
        configured."""
        cfg = self.observe.to_config()
        if self.turns and cfg.rotation is None:
            msd = cfg.msd or MSDConfig()
            cfg = cfg.replace(rotation=RotationConfig(segment=msd.segment, n_lags=msd.n_lags, window=msd.window,
                                                      bouts=cfg.bouts))
        return cfg

    @property
    def turns(self) -> bool:
        """Whether some state carries angular momentum (``initial.angular_momentum`` or its grid axis)."""
        return self.initial.angular_momentum != 0 or any(ax.parameter == "angular_momentum" for ax in self.initial.grid)

    def fit_settings(self) -> dict:
        """What the run's fits use, resolved (a run's manifest keeps it as ``fits``, so that the run reads
        the same after the code changes): each observable's settings on the sample grid (the MSD's lags,
        fit window and the windows of its systematic; the bouts' smoothing window and cutoff rule), the
        bootstrap, the motion classes and the flags' thresholds."""
        from . import analysis, regimes
        from .results import ENERGY_LIMIT, MOMENTUM_LIMIT

        return {"observe": self.observe_config().resolved(self.integrate.sample_dt),
                "bootstrap": {"n_boot": self.run.n_boot, "seed": self.initial.seed, "interval": 0.95,
                              "over": "trajectories of a group"},
                "classes": {"ballistic_from": regimes.BALLISTIC_FROM, "diffusive_within": regimes.DIFFUSIVE_WITHIN,
                            "systematic_scales": list(analysis.SYSTEMATIC_SCALES)},
                "flags": {"energy_error": ENERGY_LIMIT, "momentum_drift": MOMENTUM_LIMIT}}

    SPHERE_FAMILIES: ClassVar[tuple[str, ...]] = ("normal_modes", "microcanonical")
    """The initial-condition families of the spherical model: the paper's modes carried onto the sphere
    (engine.sphere.normal_modes) and the exact measure at J = 0 (engine.sphere_microcanonical)."""

    def _check_sphere(self, axes: dict) -> None:
        """What the spherical model does not run (ValueError, naming the key)."""
        from .integration import SPHERE_INTEGRATORS
        from .observables.swim import refuse_planar_only

        ini = self.initial
        if ini.family not in self.SPHERE_FAMILIES:
            raise ValueError(f"initial.family = {ini.family!r} is planar; on a sphere: {', '.join(self.SPHERE_FAMILIES)}")
        if ini.family == "normal_modes" and "energy" in axes:
            raise ValueError("on a sphere the normal modes are not rescaled to an energy; draw states at energies "
                             "with family = \"microcanonical\"")
        if self.turns:
            raise ValueError("angular_momentum: the spherical model runs at zero total angular momentum J = 0")
        if self.integrate.integrator not in SPHERE_INTEGRATORS:
            raise ValueError(f"integrate.integrator = {self.integrate.integrator!r} has no constrained form on the "
                             f"sphere; use {' or '.join(SPHERE_INTEGRATORS)} (RATTLE)")
        refuse_planar_only(name for name in type(self.observe).model_fields if getattr(self.observe, name) is not None)

    @property
    def radius(self) -> float | None:
        """The sphere's radius R, None in the plane."""
        return self.model.radius

    def params(self):
        from .model import Parameters

        return Parameters(self.model.masses, self.model.stiffness, self.model.rest_lengths)

    def axes(self) -> list[tuple[str, np.ndarray]]:
        """The sweep's axes (the energies, then the grid axes) with their values, checked: no parameter
        twice, none empty."""
        ini = self.initial
        axes = [("energy", np.asarray(ini.energy, float))] if ini.energy else []
        axes += [(ax.parameter, ax.points()) for ax in ini.grid]
        names = [n for n, _ in axes]
        if len(set(names)) != len(names):
            raise ValueError(f"a parameter appears twice among energy and the grid axes: {names}")
        if any(pts.size == 0 for _, pts in axes):
            raise ValueError(f"an axis has no values: {[n for n, pts in axes if pts.size == 0]}")
        return axes

    def n_groups(self) -> int:
        """How many groups the study has, from the axes' lengths alone (nothing is built)."""
        ini = self.initial
        if ini.family == "explicit":
            return len(ini.states)
        return math.prod(pts.size for _, pts in self.axes()) * (ini.states_per_energy if ini.family in RANDOM_FAMILIES else 1)

    def energy_targets(self) -> np.ndarray:
        """The distinct energies groups are rescaled to (from the energy axis), empty if none."""
        return np.unique(np.concatenate([pts for name, pts in self.axes() if name == "energy"] or [np.zeros(0)]))

    def check_groups(self) -> None:
        """Everything :meth:`groups` would refuse, from the axes alone (ValueError), so that a study too
        large to build is refused without building it."""
        ini = self.initial
        axes = dict(self.axes())
        count = self.n_groups()
        if count > MAX_GROUPS or count * ini.replicas > MAX_TRAJECTORIES:
            raise ValueError(f"{count} groups x {ini.replicas} replicas is more than this engine runs in one study "
                             f"({MAX_GROUPS:.0e} groups, {MAX_TRAJECTORIES:.0e} trajectories); split it into studies")
        if ini.family == "section":
            if not set(SECTION_AXES) <= set(axes) or "energy" not in axes:
                raise ValueError("the section family needs grid axes J1_over_J2 and psi1 and an energy")
            if ((axes["J1_over_J2"] < 0) | (axes["J1_over_J2"] > 1)).any():
                raise ValueError("J1_over_J2 must lie in [0, 1]")
        elif set(SECTION_AXES) & set(axes):
            raise ValueError("grid axes J1_over_J2 and psi1 belong to the section family")
        if ini.angular_momentum != 0 and "angular_momentum" in axes:
            raise ValueError("angular_momentum is set both as a number and as a grid axis; give one")
        if self.model.geometry == "sphere":
            self._check_sphere(axes)
        elif self.observe.swim is not None:
            raise ValueError("observe.swim measures the swim on a sphere (model.geometry = \"sphere\"); in the plane "
                             "the centre of mass stays at rest")
        if self.turns and ini.family in ("energy_shell", "section"):
            raise ValueError(f"angular_momentum is not available for the {ini.family} family; use microcanonical "
                             "(the exact measure at fixed E and L), normal_modes or shape_modes")

        if ini.family in RANDOM_FAMILIES and "energy" not in axes:
            raise ValueError(f"{ini.family} needs energies: set initial.energy or an energy grid axis")

    def groups(self) -> pd.DataFrame:
        """One row per group (initial condition): amplitude_1..3, phase_1..3, energy_target (NaN = as
        given), ``angular_momentum`` in a study that :attr:`turns`, plus a column per grid axis.  Groups of
        the random families (energy_shell, microcanonical) carry their sample index ``shell_sample``."""
        self.check_groups()
        ini = self.initial
        base = {f"amplitude_{i + 1}": a for i, a in enumerate(ini.amplitudes)}
        base.update({f"phase_{i + 1}": p for i, p in enumerate(ini.phases)})
        axes = self.axes()
        values = np.meshgrid(*[pts for _, pts in axes], indexing="ij") if axes else []  # product order
        n = values[0].size if axes else self.n_groups()
        cols = {k: np.full(n, float(v)) for k, v in base.items()}
        cols["energy_target"] = np.full(n, np.nan)
        if self.turns:
            cols["angular_momentum"] = np.full(n, ini.angular_momentum)
        for (name, _), v in zip(axes, values):
            cols[name if name != "energy" else "energy_target"] = v.reshape(-1).astype(float)
            _apply(cols, name, v.reshape(-1).astype(float), ini.family)
        df = pd.DataFrame(cols)
        if ini.family in RANDOM_FAMILIES:
            df = df.loc[df.index.repeat(ini.states_per_energy)].reset_index(drop=True)
            df["shell_sample"] = np.tile(np.arange(ini.states_per_energy), len(df) // ini.states_per_energy)
        df.index.name = "group"
        return df


def _apply(row: dict, name: str, value, family: str) -> None:
    """Set the initial-condition columns that grid axis ``name`` at ``value`` (arrays) determines."""
    m = re.match(r"(amplitudes|phases)\[(\d)\]", name)
    if m:
        key = ("amplitude_" if m.group(1) == "amplitudes" else "phase_") + str(int(m.group(2)) + 1)
        row[key] = value
    elif name == "phase_difference":
        if family == "shape_modes":
            row["phase_1"] = row["phase_2"] + value  # psi = phi1 - phi2 of the degenerate shape modes
        else:
            row["phase_2"] = row["phase_3"] + value  # u2, u3 are the Cartesian degenerate pair
    elif name == "amplitude_ratio":
        row["amplitude_2"] = row["amplitude_1"] * value


def _location(err: dict) -> str:
    parts = [str(p) for p in err["loc"] if not str(p).startswith(("function-after", "tagged"))]
    if not parts:
        return "(top level)"
    head, rest = parts[0], parts[1:]
    return f"[{head}] " + ".".join(rest) if rest else f"[{head}]"


MAX_STUDY_BYTES = 1 << 20
"""A study file is a page of TOML; anything larger (or a device such as /dev/zero) is not read."""


def read_text(path: str | Path) -> str:
    """The text of a study file: a regular file of at most MAX_STUDY_BYTES, UTF-8 (a byte-order mark
    allowed); StudyError with one line otherwise."""
    path = Path(path)
    try:
        if path.is_dir():
            raise StudyError(f"{path}: is a directory, not a study file")
        if not path.exists():
            raise StudyError(f"{path}: no such study file")
        if not path.is_file():
            raise StudyError(f"{path}: not a regular file (a study file is UTF-8 TOML)")
        if path.stat().st_size > MAX_STUDY_BYTES:
            raise StudyError(f"{path}: {path.stat().st_size} bytes is not a study file (at most {MAX_STUDY_BYTES})")
        return path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise StudyError(f"{path}: not a text file (a study file is UTF-8 TOML)") from None
    except PermissionError:
        raise StudyError(f"{path}: cannot be read (permission denied)") from None


def load(path: str | Path, overrides: list[str] | tuple = ()) -> Study:
    """Read and validate a study file, after applying ``overrides`` (``section.key=value``, see
    :func:`apply_overrides`); any problem raises StudyError with one line."""
    path = Path(path)
    try:
        raw = tomllib.loads(read_text(path))
    except tomllib.TOMLDecodeError as e:
        raise StudyError(f"{path}: not valid TOML: {e}") from None
    return parse(apply_overrides(raw, overrides, source=str(path)), source=str(path))


def apply_overrides(raw: dict, overrides, source: str = "<study>") -> dict:
    """Set ``section.key=value`` entries (``threebody run --set``) in a study's raw TOML table.

    The value is read as a TOML value (``0.005``, ``"verlet"``, ``[0.2, 0.5]``, ``true``); a bare word that
    is not valid TOML is taken as a string, so ``integrate.integrator=verlet`` works unquoted.  Keys are
    dotted paths (``observe.msd.segment``); missing tables are created and the result is validated like
    the file itself, so a misspelt key is still an error.
    """
    raw = json.loads(json.dumps(raw))  # a deep copy (TOML values are JSON values)
    for item in overrides:
        if any(ord(c) < 32 for c in item):
            raise StudyError(f"{source}: --set {item!r}: control characters (a newline?) are not allowed in an override")
        key, sep, text = item.partition("=")
        path = key.strip().split(".")
        if not sep or len(path) < 2 or not all(path):
            raise StudyError(f"{source}: --set {item!r}: expected SECTION.KEY=VALUE, e.g. integrate.dt=0.005")
        try:
            value = tomllib.loads(f"v = {text.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = text.strip()
        table = raw
        for part in path[:-1]:
            table = table.setdefault(part, {})
            if not isinstance(table, dict):
                raise StudyError(f"{source}: --set {item!r}: {part} is a value, not a table")
        table[path[-1]] = value
    return raw


def parse(raw: dict, source: str = "<study>") -> Study:
    """Validate a study's raw table (from TOML) with strict types: a number where a number is asked for
    (an integer for counts: ``1e3`` is refused, ``1000`` taken), a boolean for a switch, text for text;
    nothing is coerced (``replicas = true`` or ``dt = "0.01"`` are errors).  StudyError, one line."""
    try:
        text = json.dumps(raw, allow_nan=True)
    except TypeError:
        raise StudyError(f"{source}: a date or time value is not a study value (numbers, text, booleans, lists, "
                         "tables)") from None
    try:
        study = Study.model_validate_json(text, strict=True)
    except ValidationError as e:
        err = e.errors()[0]
        msg = err["msg"].removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            msg = "unknown key (see docs/study-format.md for the keys allowed here)"
        got = "" if err["type"] == "extra_forbidden" or "input" not in err else f" (got {err['input']!r})"
        more = f"; and {len(e.errors()) - 1} more problem(s)" if len(e.errors()) > 1 else ""
        raise StudyError(f"{source}: {_location(err)}: {msg}{got}{more}") from None
    try:
        study.check_groups()
        study.params()
    except ValueError as e:
        raise StudyError(f"{source}: [initial]: {e}") from None
    collision = study.params().collision_energy
    if not study.initial.allow_collisions:
        targets = study.energy_targets()
        if (targets >= collision).any():
            raise StudyError(f"{source}: [initial] energy: {targets.max():g} is at or above the pair-collision "
                             f"threshold E = {collision:g}, where theta1 is undefined; set "
                             "initial.allow_collisions = true to run it anyway")
    try:
        study.observe_config().check_run(study.integrate.duration, study.integrate.sample_dt)
    except ValueError as e:
        raise StudyError(f"{source}: [observe] {e}") from None
    if study.params().zero_rest_length and study.initial.family != "microcanonical":
        raise StudyError(f"{source}: [initial] family: zero rest length has no equilibrium triangle, so no normal "
                         f"modes ({study.initial.family!r}); use family = \"microcanonical\"")
    return study
