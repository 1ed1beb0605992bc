"""Planning a run: from a validated study to initial states, chunks and a memory estimate; nothing runs.

A *chunk* is a fixed set of trajectories (``run.chunk_size``) integrated as one ensemble; the
trajectories that keep a theta series (the first ``observe.series.replicas`` replicas of the first
``observe.series.groups`` groups) form chunk 0, the only one with the series observable on.  Chunking
is fixed by the study, so every executor and worker count gives the same numbers.  engine.runner executes the plan.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import pandas as pd

from . import initial, microcanonical, model, rowblocks, sphere
from .groups import unique_rows
from .integration import Integration
from .observables import ObserveConfig
from .observables.poincare import BYTES_PER_CROSSING
from .study import Study, StudyError


@dataclass
class ChunkSpec:
    """Everything a worker needs to advance one chunk; picklable, no Taichi objects."""

    index: int
    trajectories: np.ndarray  # indices into the run's trajectory list
    q: np.ndarray | None  # None once released (Plan.release_initial_states)
    v: np.ndarray | None
    params: tuple
    integration: Integration
    observe: ObserveConfig
    seed: int
    shadow: tuple | None = None  # (q, v) of each trajectory's Lyapunov shadow, given (the explicit family); else drawn
    radius: float | None = None  # the sphere's R (q, v then (n, 3, 3)); None in the plane


@dataclass
class Plan:
    """The expanded study: one row per group, the initial state of every trajectory and its group,
    replica and energy, and the chunks."""

    study: Study
    groups: pd.DataFrame
    q: np.ndarray | None  # None once every chunk's live ensemble holds its state (release_initial_states)
    v: np.ndarray | None
    group: np.ndarray
    replica: np.ndarray
    energy: np.ndarray
    chunks: list[ChunkSpec]
    series_trajectories: np.ndarray
    integration: Integration
    """The study's integration, its force resolved (``auto``: engine.integration.Integration.with_force)."""

    @property
    def n_trajectories(self) -> int:
        return self.group.size

    def release_initial_states(self, index: int) -> None:
        """Let chunk ``index``'s initial states go, its state now held by a live ensemble that is never
        lost (engine.executors.LocalExecutor) or by a finished checkpoint; once every chunk's have gone,
        the run's own go too, and ``q`` and ``v`` are None.  The chunk's spec is changed in place, so
        whoever holds it (a slice's task) holds the states no longer.  A chunk's states are a view of the
        run's where its trajectories are consecutive, so the memory is freed only then: a run of one chunk
        (the 10^6-cell map: 96 MB through the integration, the fits and the store) once its ensemble is
        built, a run of several chunks, which the local executor runs one after another, at the last one's."""
        chunk = self.chunks[index]
        chunk.q = chunk.v = chunk.shadow = None
        if all(c.q is None for c in self.chunks):
            self.q = self.v = None


def plan(study: Study, source: str = "<study>", memory_check: bool = True, force: str | None = None) -> Plan:
    """Expand the study into initial states and chunks; refuse energies past the collision threshold
    and, with ``memory_check``, studies too large for this machine's memory (StudyError, one line).  The
    memory check sizes the kernel parts, so it loads Taichi: a plan rebuilt only for its states
    (engine.orbit_replay, in the dashboard's process) goes without it.

    ``integrate.force = "auto"`` is resolved here, once for every chunk: to ``force`` where given (the
    form a run recorded: a resume, a replay), else to the form measured faster on this machine
    (engine.calibration.fastest_force, which loads Taichi)."""
    params = study.params()
    ini = study.initial
    cfg = study.observe_config()
    if memory_check:
        check_memory(study, cfg, study.n_groups(), source)  # from the counts, before the groups or any state is built
    groups = study.groups()
    radius = study.radius
    model_energy = model.energy if radius is None else sphere.energy

    def energy_of(params, q, v):  # in row blocks on all cores: the same bits
        return rowblocks.map_rows(lambda rows: model_energy(params, q[rows], v[rows]), q.shape[0])
    with np.errstate(over="ignore", invalid="ignore"):  # absurd amplitudes overflow: refused just below
        q, v = _initial_states(study, groups, source) if radius is None else _sphere_states(study, groups, source)
        groups["energy"] = energy_of(params, q, v)
    collision = np.inf if ini.allow_collisions else params.collision_energy
    check_energies(groups["energy"].to_numpy(), groups["energy_target"].to_numpy(), collision, source,
                   "an initial condition")
    with np.errstate(over="ignore", invalid="ignore"):
        if ini.family == "explicit":  # as given, to the bit: no replicas, no rest frame restored again
            qq, vv, group, replica = q, v, np.arange(len(groups)), np.zeros(len(groups), dtype=int)
        elif radius is not None:
            qq, vv, group, replica = sphere.replicas(params, q, v, ini.replicas, ini.perturbation, ini.seed, radius)
        else:
            qq, vv, group, replica = initial.replicas(params, q, v, ini.replicas, ini.perturbation, ini.seed,
                                                      _angular_momenta(groups))
        energy = energy_of(params, qq, vv)
    check_energies(energy, groups["energy"].to_numpy()[group], collision, source,
                   f"a replica (initial.perturbation = {ini.perturbation:g})", REPLICA_ENERGY_TOLERANCE)
    del groups["energy"]  # checked: the summary's energy is its trajectories' mean (8 MB less at 10^6 groups)
    # chunks: the series-keeping trajectories first (their own chunk), then chunk_size at a time
    series_groups, series_replicas = (cfg.series.groups, cfg.series.replicas) if cfg.series else (0, 0)
    keep = np.flatnonzero((replica < series_replicas) & (group < series_groups))
    rest = np.ones(qq.shape[0], bool)
    rest[keep] = False
    rest = np.flatnonzero(rest)
    spans = ([keep] if keep.size else []) + [rest[i: i + study.run.chunk_size]
                                              for i in range(0, rest.size, study.run.chunk_size)]
    integration = study.integrate.integration.with_force(force)
    prm = (tuple(params.masses), tuple(params.stiffness), tuple(params.rest_lengths))
    shadows = explicit_states(ini.shadows) if ini.shadows is not None else None
    chunks = [ChunkSpec(idx, members, qq[rows], vv[rows], prm, integration,
                        cfg if keep.size and idx == 0 else cfg.replace(series=None), ini.seed,
                        None if shadows is None else (shadows[0][rows], shadows[1][rows]), radius)
              for idx, members in enumerate(spans) for rows in [_as_slice(members)]]
    return Plan(study, groups, qq, vv, group, replica, energy, chunks, keep, integration)


def _as_slice(members: np.ndarray):
    """``members`` (sorted indices) as a slice where they are consecutive, so that a chunk's states are a
    view of the run's, not a copy (the 1e6-cell map: 96 MB), else as they are."""
    if members.size and members[-1] - members[0] == members.size - 1:
        return slice(int(members[0]), int(members[-1]) + 1)
    return members


def _initial_states(study: Study, groups: pd.DataFrame, source: str):
    """Initial (q, v) of every group; energy_shell and rescaled groups get their amplitudes (and phases)
    written back into ``groups`` (microcanonical and section groups NaN: their states are not built from
    mode amplitudes),
    rescaled groups their ``amplitude_scale`` and ``branch`` (maxima of E
    along the amplitude ray below their start: 0 is the first rising branch) and ``branch_changed``
    (:func:`branch_changed`), every group ``w3_0`` (w3 at t = 0: negative for an inverted triangle)."""
    params, ini = study.params(), study.initial
    amps = groups[[f"amplitude_{i}" for i in (1, 2, 3)]].to_numpy(copy=True)
    phases = groups[[f"phase_{i}" for i in (1, 2, 3)]].to_numpy(copy=True)
    target = groups["energy_target"].to_numpy()
    ang = _angular_momenta(groups)
    q = np.empty((len(groups), 3, 2))
    v = np.empty_like(q)
    try:
        if ini.family in ("microcanonical", "section", "explicit"):  # no mode amplitudes: the columns stay NaN
            groups[[f"amplitude_{i}" for i in (1, 2, 3)] + [f"phase_{i}" for i in (1, 2, 3)]] = np.nan
        if ini.family == "explicit":
            q[:], v[:] = explicit_states(ini.states)
        elif ini.family == "microcanonical":
            for (e, L), rows in _cells(target, ang):
                q[rows], v[rows] = microcanonical.sample(params, e, rows.size, seed=_seed(ini.seed, e, L), angular_momentum=L)
        elif ini.family == "section":
            for e in np.unique(target):
                rows = np.flatnonzero(target == e)
                q[rows], v[rows], ok = initial.section_states(params, e, groups.J1_over_J2.to_numpy()[rows],
                                                              groups.psi1.to_numpy()[rows], ini.pair_share, ini.psi2)
                if not ok.all():
                    raise ValueError(f"{(~ok).sum()} section cells at E = {e:g} cannot be reached with pair_share = "
                                     f"{ini.pair_share:g} (the pair alone exceeds E); use a smaller pair_share")
        elif ini.family == "energy_shell":
            for e in np.unique(target):
                rows = np.flatnonzero(target == e)
                qq, vv, a, ph = initial.energy_shell(params, e, rows.size, seed=ini.seed + int(1e6 * e),
                                                     energy_along_ray=ini.energy_along_ray)
                q[rows], v[rows] = qq, vv
                amps[rows], phases[rows] = a, ph
            groups[[f"amplitude_{i}" for i in (1, 2, 3)]] = amps
            groups[[f"phase_{i}" for i in (1, 2, 3)]] = phases
        else:
            rescale = ~np.isnan(target)
            if (~rescale).any():
                q[~rescale], v[~rescale] = initial.family(ini.family)(params, amps[~rescale], phases[~rescale],
                                                                      angular_momentum=ang[~rescale])
            if rescale.any():
                q[rescale], v[rescale], scaled, found = initial.rescale_to_energy(
                    params, ini.family, amps[rescale], phases[rescale], target[rescale], return_info=True,
                    angular_momentum=ang[rescale], energy_along_ray=ini.energy_along_ray)
                for i in range(3):
                    groups.loc[rescale, f"amplitude_{i + 1}"] = scaled[:, i]
                groups["amplitude_scale"], groups["branch"] = np.nan, np.nan
                groups.loc[rescale, "amplitude_scale"] = found.scale
                groups.loc[rescale, "branch"] = found.branch
                groups["branch_changed"] = branch_changed(np.hstack([amps, phases]), target, groups["branch"].to_numpy())
    except ValueError as e:
        raise StudyError(f"{source}: [initial]: {e}") from None
    groups["w3_0"] = rowblocks.map_rows(lambda rows: model.cartesian_to_shape(params, q[rows], v[rows]).w[:, 2], len(q))
    return q, v


def _sphere_states(study: Study, groups: pd.DataFrame, source: str):
    """Initial (x, v), each (N, 3, 3), of every group on the sphere (model.geometry = "sphere"): the
    normal modes carried onto it (engine.sphere.normal_modes) or the exact measure at J = 0 and each
    target energy (engine.sphere_microcanonical, seeded as the planar sampler is)."""
    from . import sphere_microcanonical

    params, ini, radius = study.params(), study.initial, study.radius
    target = groups["energy_target"].to_numpy()
    try:
        if ini.family == "microcanonical":
            groups[[f"amplitude_{i}" for i in (1, 2, 3)] + [f"phase_{i}" for i in (1, 2, 3)]] = np.nan
            x = np.empty((len(groups), 3, 3))
            v = np.empty_like(x)
            for e in np.unique(target):
                rows = np.flatnonzero(target == e)
                x[rows], v[rows] = sphere_microcanonical.sample(params, e, rows.size, radius, seed=_seed(ini.seed, e, 0.0))
            return x, v
        amps = groups[[f"amplitude_{i}" for i in (1, 2, 3)]].to_numpy()
        phases = groups[[f"phase_{i}" for i in (1, 2, 3)]].to_numpy()
        return sphere.normal_modes(params, amps, phases, radius)
    except ValueError as e:
        raise StudyError(f"{source}: [initial]: {e}") from None


def explicit_states(rows) -> tuple[np.ndarray, np.ndarray]:
    """(q, v), each (N, 3, 2), of the explicit family's rows of 12 numbers (x1 y1 x2 y2 x3 y3, then the
    velocities)."""
    a = np.asarray(rows, dtype=float).reshape(-1, 2, 3, 2)
    return a[:, 0].copy(), a[:, 1].copy()


def _angular_momenta(groups: pd.DataFrame) -> np.ndarray:
    """L of each group: its ``angular_momentum`` column, 0 where a study has none."""
    if "angular_momentum" in groups:
        return groups["angular_momentum"].to_numpy(dtype=float)
    return np.zeros(len(groups))


def _cells(target: np.ndarray, ang: np.ndarray):
    """((E, L), rows) for each distinct pair of target energy and angular momentum."""
    for e in np.unique(target):
        at_e = np.flatnonzero(target == e)
        for L in np.unique(ang[at_e]):
            yield (float(e), float(L)), at_e[ang[at_e] == L]


def _seed(seed: int, energy: float, L: float):
    """The sampler's seed of cell (E, L): ``seed + int(1e6 E)`` at L = 0 (as before L existed); at L != 0
    that with the sign and micro-units of L appended (a numpy SeedSequence entropy list)."""
    base = seed + int(1e6 * energy)
    return base if L == 0 else [base, int(L < 0), int(round(1e6 * abs(L)))]


TARGET_ENERGY_TOLERANCE = 1e-9
"""Relative error allowed between an initial state's energy and the energy it was rescaled to."""
REPLICA_ENERGY_TOLERANCE = 0.1
"""Relative energy change a replica's perturbation may make (1e-8 kicks change E by ~1e-8)."""


def check_energies(energy: np.ndarray, reference: np.ndarray, collision_energy: float, source: str, what: str,
                   tolerance: float = TARGET_ENERGY_TOLERANCE) -> None:
    """Refuse states whose energy is not finite, is off its target (NaN target: not checked) by more than
    ``tolerance`` relative, or reaches ``collision_energy`` (inf: collisions allowed; StudyError)."""
    bad = ~np.isfinite(energy)
    if bad.any():
        raise StudyError(f"{source}: [initial]: {what} has a non-finite energy (amplitudes too large?)")
    with np.errstate(invalid="ignore"):
        off = np.abs(energy - reference) > tolerance * np.abs(reference)
    if off.any():
        i = int(np.flatnonzero(off)[0])
        raise StudyError(f"{source}: [initial]: {what} has E = {energy[i]:.6g} instead of {reference[i]:.6g} "
                         f"({off.sum()} such states); the family cannot reach that energy accurately, or the "
                         "perturbation is too large")
    if (energy >= collision_energy).any():
        raise StudyError(f"{source}: [initial]: {what} has E = {energy.max():.4g} >= {collision_energy:g} (pair "
                         "collisions possible); set initial.allow_collisions = true")


def branch_changed(ray: np.ndarray, energy: np.ndarray, branch: np.ndarray) -> np.ndarray:
    """True for a group whose start is on another branch than that of the next lower energy on the same
    ray (the same unscaled amplitudes and phases, rows of ``ray``): an energy sweep that crossed a maximum
    of E along the ray, so neighbouring energies start from different kinds of triangle.  NaN energies
    (not rescaled) are never flagged."""
    out = np.zeros(energy.size, bool)
    rescaled = np.flatnonzero(np.isfinite(energy))
    if rescaled.size == 0:
        return out
    rows = ray if rescaled.size == energy.size else ray[rescaled]
    varying = [j for j in range(rows.shape[1]) if not np.all(rows[:, j] == rows[0, j])]  # a map's rays: one of six
    family = unique_rows(np.round(rows[:, varying], 12))[1]  # a constant column, rounded or not, orders nothing
    order = np.lexsort((energy[rescaled], family.ravel()))
    fam, br = family.ravel()[order], branch[rescaled][order]
    changed = np.r_[False, (fam[1:] == fam[:-1]) & (br[1:] != br[:-1])]
    out[rescaled[order]] = changed
    return out


def memory_needed(study: Study, cfg: ObserveConfig, n_groups: int) -> tuple[int, str]:
    """Host bytes a run of ``n_groups`` groups needs at most (from the counts alone: nothing is built), and
    a note of what besides the per-trajectory arrays counts: device state and accumulators of every
    trajectory x3 (checkpoints and tables) plus two live chunks, the initial states, the kept series and
    the section crossings."""
    n = n_groups * study.initial.replicas
    try:
        per_traj = cfg.standard().build(study.integrate.sample_dt, study.params()).bytes_per_trajectory()
    except ValueError as e:
        raise StudyError(f"[observe]: {e}") from None
    need = (n * per_traj * 3 + min(n, study.run.chunk_size) * per_traj * 2 + n * INITIAL_STATE_BYTES
            + n_groups * GROUP_ROW_BYTES)
    kept = ""
    if cfg.series:
        n_keep = min(cfg.series.groups, n_groups) * min(cfg.series.replicas, study.initial.replicas)
        series_bytes = n_keep * cfg.series.point_bytes(study.integrate.duration)
        need += series_bytes
        kept += f" + {series_bytes / 2**30:.1f} GiB of kept series"
    if cfg.poincare:  # up to max_points crossings per chunk, host copy + table
        n_chunks = -(-n // study.run.chunk_size)
        crossing_bytes = min(cfg.poincare.max_points, n * study.integrate.n_steps) * BYTES_PER_CROSSING * n_chunks
        need += crossing_bytes
        kept += f" + {crossing_bytes / 2**30:.1f} GiB of section crossings (at most)"
    return need, f"{n} trajectories x {per_traj} B, x3 for checkpoints and tables{kept}"


INITIAL_STATE_BYTES = 4 * 12 * 8
"""Host bytes per trajectory of the initial states while they are built (q and v, and copies of them
for the replicas and the chunks)."""
GROUP_ROW_BYTES = 3 * 16 * 8
"""Host bytes per group of the groups table while it is built: about 16 float64 columns (parameters,
grid axes, the rescale's results), three copies at once (the meshgrid, the columns, the DataFrame)."""


def check_memory(study: Study, cfg: ObserveConfig, n_groups: int, source: str) -> None:
    try:
        need, what = memory_needed(study, cfg, n_groups)
    except StudyError as e:
        raise StudyError(f"{source}: {e}") from None
    have = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    if need > 0.8 * have:
        raise StudyError(f"{source}: study needs about {need / 2**30:.1f} GiB ({what}) but this machine has "
                         f"{have / 2**30:.1f} GiB; split it into smaller studies, keep less (observe.series.stride, "
                         "observe.poincare.max_points) or use a cluster")
