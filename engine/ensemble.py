"""Device state of an ensemble of triangles, advanced in time slices by the ensemble kernel.

>>> import numpy as np
>>> from engine import Parameters, initial, Ensemble
>>> prm = Parameters()
>>> q, v = initial.shape_modes(prm, [[0.1, 0.1, 0.0]], [[0.0, np.pi / 2, 0.0]])
>>> ens = Ensemble(prm, q, v, dt=0.01)
>>> ens.advance(10_000)            # one slice of 10 000 steps
>>> ens.result().theta.shape
(1,)

An :class:`Ensemble` keeps everything on the device between slices, so a long integration is a loop
of :meth:`advance` calls (the runner checkpoints between them with :meth:`checkpoint`/:meth:`restore`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from . import backend
from .kernels.ensemble import DIAG_COLUMNS, NON_FINITE, UNDERSAMPLED, build_kernels
from .kernels.integrators import INTEGRATORS
from .model import Parameters


def default_lanes(arch: str) -> int:
    """Trajectories per outer-loop iteration: 16 on the CPU (the kernel's SIMD loop over lanes: four
    AVX2 vectors of doubles, two of floats), 1 on a GPU (one trajectory per thread)."""
    return 16 if arch == "cpu" else 1


CPU_BLOCK = 512
"""Outer iterations Taichi 1.7.4's CPU runtime hands a thread at a time (measured; see spread_factor)."""


def spread_factor(n_iter: int, threads: int, arch: str) -> int:
    """How far to stretch the outer loop so that every CPU thread gets work (engine.kernels.ensemble).

    Taichi's CPU scheduler splits a parallel loop into blocks of :data:`CPU_BLOCK` iterations, so
    ``n_iter`` below CPU_BLOCK x threads leaves cores idle.  Stretching the loop by ``spread`` (only every
    spread-th index works) gives about 16 blocks per thread; large ensembles and GPUs get 1.
    """
    if arch != "cpu":
        return 1
    return min(CPU_BLOCK, max(1, -(-16 * threads * CPU_BLOCK // n_iter)))


def _positive(name, value, integer=False):
    ok = isinstance(value, (int, np.integer)) if integer else isinstance(value, (int, float, np.floating, np.integer))
    if not ok or not math.isfinite(value) or value <= 0:
        kind = "a positive integer" if integer else "a finite number > 0"
        raise ValueError(f"{name} must be {kind}; got {value!r}")


@dataclass
class EnsembleResult:
    """What a run returns, as NumPy arrays over the N trajectories.

    ``status`` is 0 for a good trajectory, else a bit set of NON_FINITE (1) and UNDERSAMPLED (2);
    ``ok`` is ``status == 0``: only those trajectories enter statistics.
    """

    q: np.ndarray
    v: np.ndarray
    theta: np.ndarray
    energy0: np.ndarray
    energy_error_max: np.ndarray
    angular_momentum_max: np.ndarray
    linear_momentum_max: np.ndarray
    status: np.ndarray
    time: float
    steps: int
    samples: int

    @property
    def ok(self) -> np.ndarray:
        return self.status == 0


class Ensemble:
    """N triangles on the device, with the integrator, precision, arch and sampling fixed at creation.

    Parameters
    ----------
    params: masses, springs, rest lengths.
    q, v: initial positions and velocities, shape (N, 3, 2).
    dt: time step.  integrator: ``euler`` (the paper's), ``verlet`` or ``yoshida4``.
    precision: ``f64`` or ``f32`` (state and arithmetic; accumulators are always f64).
    arch: ``cpu``, ``cuda``, ``vulkan`` or ``auto``.
    sample_stride: steps between sample points (theta unwrap, observers).
    diag_every: sample points between evaluations of |E - E0|, |L|, |P| and finiteness (and at the end
        of every advance call); 1 checks at every sample point.
    lanes: trajectories per outer-loop iteration (compile-time; default 16 on CPU, 1 on GPU).
    block_dim: GPU threads per block.  (On the CPU, Taichi 1.7.4 hands each thread 512 outer iterations
        at a time whatever loop_config says -- measured; :func:`spread_factor` works around it.)
    observers: kernel observers (engine.kernels.observers) that accumulate statistics at samples.
    sections: an engine.observe.SectionsConfig to record Poincare crossings (engine.kernels.sections).
    """

    def __init__(self, params: Parameters, q, v, *, dt: float, integrator: str = "euler", precision: str = "f64",
                 arch: str = "cpu", sample_stride: int = 10, lanes: int | None = None, observers: tuple = (),
                 threads: int | None = None, block_dim: int = 128, seed: int = 0, diag_every: int = 100,
                 sections=None):
        _positive("dt", dt)
        _positive("sample_stride", sample_stride, integer=True)
        if integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {', '.join(INTEGRATORS)}; got {integrator!r}")
        backend.validate(arch, precision)
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        if q.ndim != 3 or q.shape[1:] != (3, 2) or v.shape != q.shape:
            raise ValueError(f"q and v must both have shape (N, 3, 2); got {q.shape} and {v.shape}")
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            raise ValueError("initial positions and velocities must be finite")
        self.arch = backend.ensure(arch, precision, threads)
        import taichi as ti

        self.params, self.dt, self.integrator, self.precision = params, float(dt), integrator, precision
        self.sample_stride = int(sample_stride)
        _positive("diag_every", diag_every, integer=True)
        self.diag_every = int(diag_every)
        self.lanes = int(lanes) if lanes is not None else default_lanes(self.arch)
        _positive("lanes", self.lanes, integer=True)
        self.observers = self._bind(observers)
        self.n = q.shape[0]
        self.n_iter = -(-self.n // self.lanes)
        pad = self.n_iter * self.lanes - self.n
        real = ti.f64 if precision == "f64" else ti.f32
        # host layout (n_iter, 12, lanes); padding repeats trajectory 0 and is dropped on output
        flat = np.concatenate([q.reshape(-1, 6), v.reshape(-1, 6)], axis=1)
        flat = np.concatenate([flat, np.repeat(flat[:1], pad, axis=0)])
        self._state = ti.ndarray(real, shape=(self.n_iter, 12, self.lanes))
        self._state.from_numpy(self._to_lanes(flat).astype(np.float64 if precision == "f64" else np.float32))
        self._theta = ti.ndarray(ti.f64, shape=(self.n_iter, self.lanes))
        self._diag = ti.ndarray(ti.f64, shape=(self.n_iter, len(DIAG_COLUMNS), self.lanes))
        self._status = ti.ndarray(ti.i32, shape=(self.n_iter, self.lanes))
        n_acc = max(1, sum(o.n_columns for o in self.observers))
        self._acc = ti.ndarray(ti.f64, shape=(self.n_iter, n_acc, self.lanes))
        self._prm = ti.ndarray(ti.f64, shape=(9,))
        self._prm.from_numpy(np.concatenate([1.0 / params.masses, params.stiffness, params.rest_lengths]))
        theta0 = np.arctan2(flat[:, 1] - flat[:, 3], flat[:, 0] - flat[:, 2])
        self._theta.from_numpy(self._to_lanes(theta0[:, None])[:, 0, :].copy())
        self._diag.fill(0.0)
        self._status.fill(0)
        start = SimpleNamespace(params=params, q=flat[:, :6].reshape(-1, 3, 2), v=flat[:, 6:].reshape(-1, 3, 2),
                                theta0=theta0, seed=seed)
        self._acc.from_numpy(self._initial_accumulators(start))
        self.sections = sections
        if sections is not None:
            from .observe import resolve_sections

            self.sections = resolve_sections(sections, params)
        cap = self.sections.capacity if self.sections is not None else 1
        self._points = ti.ndarray(ti.f64, shape=(cap, 8))
        self._counter = ti.ndarray(ti.i32, shape=(2,))
        self._counter.fill(0)
        self._staging = None  # host read-back of the filled part of the crossing buffer
        self.crossings: list[np.ndarray] = []
        self.crossings_dropped = 0
        self._initialise, self._advance = build_kernels(self.lanes, integrator, precision, self.observers, block_dim,
                                                        self.sections)
        self._initialise(self._state, self._diag, self._prm)
        self.spread = spread_factor(self.n_iter, ti.lang.impl.current_cfg().cpu_max_num_threads, self.arch)
        self.samples = 0

    # ------------------------------------------------------------------ layout helpers
    def _to_lanes(self, per_traj: np.ndarray) -> np.ndarray:
        """(n_iter * lanes, c) -> (n_iter, c, lanes)."""
        c = per_traj.shape[1]
        return np.ascontiguousarray(per_traj.reshape(self.n_iter, self.lanes, c).transpose(0, 2, 1))

    def _from_lanes(self, arr: np.ndarray) -> np.ndarray:
        """(n_iter, c, lanes) -> (n, c) or (n_iter, lanes) -> (n,)."""
        if arr.ndim == 2:
            return arr.reshape(-1)[: self.n]
        return arr.transpose(0, 2, 1).reshape(self.n_iter * self.lanes, -1)[: self.n]

    def _bind(self, observers) -> tuple:
        offset, bound = 0, []
        for obs in observers:
            bound.append(obs.bind(offset, self.lanes))
            offset += obs.n_columns
        if sum(o.is_lyapunov for o in bound) > 1:
            raise ValueError("at most one Lyapunov observer per ensemble")
        self.series = {id(o): [] for o in bound if o.needs_drain}
        return tuple(bound)

    def _initial_accumulators(self, start) -> np.ndarray:
        cols = [o.initial_columns(start) for o in self.observers]
        per_traj = np.concatenate(cols, axis=1) if cols else np.zeros((self.n_iter * self.lanes, 1))
        return self._to_lanes(per_traj)

    # ------------------------------------------------------------------ time stepping
    @property
    def steps(self) -> int:
        return self.samples * self.sample_stride

    @property
    def time(self) -> float:
        return self.steps * self.dt

    def advance(self, n_steps: int) -> None:
        """Integrate every trajectory by n_steps (a multiple of sample_stride) in one kernel launch."""
        _positive("n_steps", n_steps, integer=True)
        if n_steps % self.sample_stride:
            raise ValueError(f"n_steps ({n_steps}) must be a multiple of sample_stride ({self.sample_stride})")
        blocks = n_steps // self.sample_stride
        if self.samples + blocks >= 2**31:
            raise ValueError("more than 2^31 sample points in one ensemble; use a larger sample_stride")
        draining = [o for o in self.observers if o.needs_drain]
        per_launch = min([o.stride * o.capacity for o in draining], default=blocks)
        if self.sections is not None:  # launches short enough for the crossing buffer
            sec = self.sections
            per_launch = min(per_launch, max(1, sec.min_interval * sec.capacity // (self.n_iter * self.lanes)))
        while blocks > 0:
            todo = min(blocks, per_launch)
            self._advance(self._state, self._theta, self._diag, self._status, self._acc, self._prm,
                          todo, self.sample_stride, self.dt, self.samples, self.diag_every, self._points, self._counter,
                          self.spread, self.n)
            self.samples += todo
            blocks -= todo
            if draining:
                self._drain(draining)
            if self.sections is not None:
                self._drain_crossings()

    def _drain_crossings(self) -> None:
        """Move the launch's crossings to the host; count those that did not fit the buffer or the
        study's max_points (never silently truncated)."""
        count = int(self._counter.to_numpy()[0])
        if count == 0:
            return
        cap = self.sections.capacity
        pts = self._filled_points(min(count, cap))
        kept = sum(len(c) for c in self.crossings)
        room = max(0, self.sections.max_points - kept)
        self.crossings_dropped += max(0, count - cap) + max(0, len(pts) - room)
        if room:
            self.crossings.append(pts[:room])
        self._counter.fill(0)

    def _filled_points(self, n: int) -> np.ndarray:
        """The first n rows of the crossing buffer, through a staging array of at most 2n rows (reused)."""
        import taichi as ti

        from .kernels.sections import build_copy_rows

        if n == self._points.shape[0]:
            return self._points.to_numpy()
        rows = max(1024, 1 << (n - 1).bit_length())
        if self._staging is None or self._staging.shape[0] < n or self._staging.shape[0] > 2 * rows:
            self._staging = ti.ndarray(ti.f64, shape=(min(rows, self._points.shape[0]), self._points.shape[1]))
        build_copy_rows()(self._points, self._staging, n)
        return self._staging.to_numpy()[:n]

    def crossing_points(self) -> np.ndarray:
        """All crossings so far, rows (trajectory, time, w1, w2, w3, p1, p2, p3), ordered by trajectory
        and time."""
        pts = np.concatenate(self.crossings) if self.crossings else np.zeros((0, 8))
        return pts[np.lexsort((pts[:, 1], pts[:, 0]))]

    def _drain(self, draining) -> None:
        """Move the filled part of each draining observer's buffer to the host and reset its count."""
        acc = self._acc.to_numpy()
        for obs in draining:
            n = int(acc[:, obs.offset, :].max())
            if n:
                values = acc[:, obs.offset + 1: obs.offset + 1 + obs.width * n, :]
                self.series[id(obs)].append(self._from_lanes(values).reshape(self.n, n, obs.width))
            acc[:, obs.offset, :] = 0.0
        self._acc.from_numpy(acc)

    def series_of(self, observer) -> np.ndarray:
        """The strobed series of a Series observer so far, shape (N, points, 7): theta1, then x1, y1, x2,
        y2, x3, y3."""
        parts = self.series[id(observer)]
        return np.concatenate(parts, axis=1) if parts else np.zeros((self.n, 0, observer.width))

    # ------------------------------------------------------------------ read-out
    def accumulators(self) -> np.ndarray:
        """Observer accumulators, shape (N, n_columns), float64."""
        return self._from_lanes(self._acc.to_numpy())

    def result(self) -> EnsembleResult:
        state = self._from_lanes(self._state.to_numpy()).astype(np.float64)
        diag = self._from_lanes(self._diag.to_numpy())
        return EnsembleResult(
            q=state[:, :6].reshape(-1, 3, 2), v=state[:, 6:].reshape(-1, 3, 2),
            theta=self._from_lanes(self._theta.to_numpy()),
            energy0=diag[:, 0], energy_error_max=diag[:, 1], angular_momentum_max=diag[:, 2],
            linear_momentum_max=diag[:, 3], status=self._from_lanes(self._status.to_numpy()),
            time=self.time, steps=self.steps, samples=self.samples,
        )

    def checkpoint(self) -> dict[str, np.ndarray]:
        """Everything needed to continue bit-for-bit: device arrays and the sample counter."""
        return {"state": self._state.to_numpy(), "theta": self._theta.to_numpy(), "diag": self._diag.to_numpy(),
                "status": self._status.to_numpy(), "acc": self._acc.to_numpy(), "samples": np.array(self.samples)}

    def restore(self, ckpt: dict[str, np.ndarray]) -> None:
        for name in ("state", "theta", "diag", "status", "acc"):
            getattr(self, "_" + name).from_numpy(np.ascontiguousarray(ckpt[name]))
        self.samples = int(ckpt["samples"])


__all__ = ["Ensemble", "EnsembleResult", "NON_FINITE", "UNDERSAMPLED", "default_lanes", "spread_factor"]
