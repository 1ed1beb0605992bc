"""Device state of an ensemble of triangles, advanced in time slices by the ensemble kernel.

>>> import numpy as np
>>> from engine import Parameters, initial, Ensemble, observables as ob
>>> prm = Parameters()
>>> q, v = initial.shape_modes(prm, [[0.1, 0.1, 0.0]], [[0.0, np.pi / 2, 0.0]])
>>> ens = Ensemble(prm, q, v, dt=0.01, observe=ob.ObserveConfig(lyapunov=ob.LyapunovConfig()))
>>> ens.advance(10_000)            # one slice of 10 000 steps
>>> ens.result().theta.shape
(1,)

An :class:`Ensemble` keeps everything on the device between slices, so a long integration is a loop
of :meth:`advance` calls (the runner checkpoints between them with :meth:`checkpoint`/:meth:`restore`).
What it returns is plain NumPy data (engine.results).
"""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from . import backend
from .kernels.advance import bind, build_kernels
from .kernels.readback import fill, from_host, host_view, to_host
from .kernels.schedule import resolve_schedule
from .integration import Integration
from .model import Parameters
from .observables import ObserveConfig, Observers, assign_offsets
from .results import (CROSSING_COLUMNS, DIAG_COLUMNS, DIAG_EVERY, Checkpoint, EnsembleResult, LaneLayout,
                      block_iterations, default_lanes)


STATE_BLOCK = 4096
"""Lane rows of the initial state laid out at a time on the CPU arch (4096 x 16 lanes x 12 columns of f64:
6 MB, where the whole state's lane-ordered copy was 96 MB of a 10^6-cell map's peak)."""

INITIAL_BLOCK = 1 << 16
"""Trajectories per block of the accumulators' initial columns (engine.ensemble.DeviceEnsemble._allocate):
whole multiples of the Lyapunov shadows' marks (engine.initial.DIRECTION_MARK) for power-of-two lanes, so
no block starts its random directions between marks, and four row blocks of shadow work for the cores."""

CPU_BLOCK = 512
"""Outer iterations Taichi 1.7.4's CPU runtime hands a thread at a time (measured; see spread_factor)."""


def spread_factor(n_iter: int, threads: int, arch: str) -> int:
    """How far to stretch the outer loop so that every CPU thread gets work (engine.kernels.advance).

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


def _start_rows(start: SimpleNamespace, rows: slice, n: int) -> SimpleNamespace:
    """What the kernel parts' initial columns are computed from (``start``: the padded ensemble's
    per-trajectory arrays, leading axis ``n``, alone or in tuples, and its settings), at the
    trajectories ``rows``, with ``first`` (rows.start) and ``total`` (n) saying where they lie in the
    ensemble (the Lyapunov shadows' random stream: engine.initial.shadow)."""
    def at_rows(x):
        if isinstance(x, tuple):
            return tuple(at_rows(y) for y in x)
        return x[rows] if isinstance(x, np.ndarray) and x.ndim and x.shape[0] == n else x
    return SimpleNamespace(**{name: at_rows(x) for name, x in vars(start).items()}, first=rows.start, total=n)


class DeviceEnsemble:
    """What the two models' ensembles share once built (engine.ensemble.Ensemble in the plane,
    engine.sphere_ensemble.SphereEnsemble on the sphere): time stepping in kernel launches, the drains,
    the read-back of the accumulators and checkpoints.  A subclass's constructor allocates the device
    arrays ``_state``, ``_theta``, ``_diag``, ``_status``, ``_acc``, sets ``layout``, ``n_iter``,
    ``sample_stride``, ``dt``, ``observers``, ``drains`` (name -> engine.kernels.observers.Drain) and
    ``_launch(n_blocks, sample0)``, and starts ``samples`` at 0; it defines ``result()``."""

    # ------------------------------------------------------------------ time stepping
    @property
    def sample_dt(self) -> float:
        """Time between two sample points, dt * sample_stride."""
        return self.dt * self.sample_stride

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
        per_launch = min((d.launch_limit() for d in self.drains.values() if d.launch_limit() is not None), default=None)
        while blocks > 0:
            # launches end at whole multiples of per_launch samples, wherever the call starts: the end of a
            # launch checks the diagnostics, so this keeps them independent of how a run is sliced
            todo = blocks if per_launch is None else min(blocks, per_launch - self.samples % per_launch)
            self._launch(todo, self.samples)
            self.samples += todo
            blocks -= todo
            for drain in self.drains.values():
                drain.drain()

    def points(self, name: str) -> np.ndarray:
        """What the draining observable ``name`` (one that is on) recorded so far, its Drain's points:
        for ``series`` (N, points, 7), theta1 then x1, y1, x2, y2, x3, y3; for ``poincare`` rows
        (trajectory, time, w1, w2, w3, p1, p2, p3) ordered by trajectory and time."""
        return self.drains[name].points()

    def dropped(self, name: str) -> int:
        """Records the draining observable ``name`` did not keep (0 if it is off or drops none)."""
        drain = self.drains.get(name)
        return int(drain.dropped or 0) if drain is not None else 0

    # ------------------------------------------------------------------ read-out
    def accumulators(self) -> np.ndarray:
        """Observer accumulators, shape (N, n_columns), float64."""
        return self.layout.from_lanes(to_host(self._acc))

    def copy_into(self, arrays, trajectories: np.ndarray, columns: np.ndarray | None = None) -> None:
        """Copy the device state into an engine.results.RunArrays, block by block of iterations
        (engine.results.COPY_BLOCK_BYTES each; the host never holds a second full copy); ensemble
        trajectory i is run trajectory trajectories[i].  On the CPU the blocks are read in place
        (engine.kernels.readback.host_view: 1e6 trajectories in 0.5 s instead of 2.7 s through staging
        arrays, on the 2-core EPYC); on a GPU each block is copied to a staging array on the device and
        read back."""
        import taichi as ti

        from .kernels.layout import build_copy_block

        device = {name: getattr(self, "_" + name) for name in Checkpoint.DEVICE}
        step = max(1, min(self.n_iter, block_iterations(device)))
        views = self.host_arrays()
        if views is not None:
            for it0 in range(0, self.n_iter, step):
                arrays.add_block(trajectories, it0, {name: v[it0:it0 + step] for name, v in views.items()}, columns)
            return
        staging = {name: ti.ndarray(a.dtype, shape=(step,) + tuple(a.shape[1:])) for name, a in device.items()}
        for it0 in range(0, self.n_iter, step):
            b = min(step, self.n_iter - it0)
            block = {}
            for name, a in device.items():
                dst = staging[name] if b == step else ti.ndarray(a.dtype, shape=(b,) + tuple(a.shape[1:]))
                build_copy_block(a.dtype, len(a.shape))(a, dst, it0)
                block[name] = dst.to_numpy()
            arrays.add_block(trajectories, it0, block, columns)

    def _allocate(self, parts: tuple, real, theta0: np.ndarray, n_diag: int, kernels, start) -> None:
        """The device arrays of a new ensemble: ``_state`` (n_iter, columns, lanes) in precision ``real``
        from the padded per-trajectory arrays ``parts`` ((padded, c_i) each, their columns side by side),
        ``_theta`` from ``theta0`` (padded,), ``_diag`` (n_diag columns), ``_status`` and ``_acc`` zero but
        the accumulator columns the kernel parts start elsewhere (``initial_columns(start)``).  On the CPU
        arch they are written in place (engine.kernels.readback), the state :data:`STATE_BLOCK` lane rows
        at a time; elsewhere through Taichi's copies and a column kernel.

        The order bounds the host memory of a large ensemble: no whole copy of the state is made on the
        CPU, and the initial columns (the Lyapunov shadows, drawn with their temporaries) are computed
        and written :data:`INITIAL_BLOCK` trajectories at a time (:func:`_start_rows`: the same bits as all
        rows at once), so none of them is held whole beside the accumulators on the CPU (elsewhere each
        is gathered whole, then set by a column kernel)."""
        import taichi as ti

        from .kernels.layout import build_set_column

        lanes, n_iter = self.lanes, self.n_iter
        self._state = ti.ndarray(real, shape=(n_iter, sum(p.shape[1] for p in parts), lanes))
        state = host_view(self._state)
        if state is None:
            from_host(self._state, self.layout.to_lanes(np.concatenate(parts, axis=1)).astype(
                np.float64 if real == ti.f64 else np.float32, copy=False))
        else:  # cast to the state's precision on assignment, as astype does
            for a in range(0, n_iter, STATE_BLOCK):
                rows = slice(a * lanes, min(n_iter, a + STATE_BLOCK) * lanes)
                state[a: a + STATE_BLOCK] = self.layout.to_lanes(np.concatenate([p[rows] for p in parts], axis=1))
        self._theta = ti.ndarray(ti.f64, shape=(n_iter, lanes))
        from_host(self._theta, theta0.reshape(n_iter, lanes))  # one column: trajectory it * lanes + l is [it, l]
        self._diag = ti.ndarray(ti.f64, shape=(n_iter, n_diag, lanes))
        fill(self._diag, 0.0)
        self._status = ti.ndarray(ti.i32, shape=(n_iter, lanes))
        fill(self._status, 0)
        self._acc = ti.ndarray(ti.f64, shape=(n_iter, max(1, self.observers.n_columns), lanes))
        fill(self._acc, 0.0)
        acc, whole = host_view(self._acc), {}
        step = max(1, INITIAL_BLOCK // lanes)
        for a in range(0, n_iter, step):  # the columns that do not start at 0, a block of trajectories at a time
            b = min(n_iter, a + step)
            part = _start_rows(start, slice(a * lanes, b * lanes), n_iter * lanes)
            for k in kernels:
                for c, values in k.initial_columns(part).items():
                    values = np.asarray(values, float).reshape(b - a, lanes)
                    if acc is not None:
                        acc[a:b, k.offset + c, :] = values
                        continue
                    if k.offset + c not in whole:
                        whole[k.offset + c] = np.empty((n_iter, lanes))
                    whole[k.offset + c][a:b] = values
        column = ti.ndarray(ti.f64, shape=(n_iter, lanes)) if whole else None
        for c, values in whole.items():  # elsewhere a column at a time, through a column kernel
            column.from_numpy(values)
            build_set_column()(self._acc, c, column)

    def host_arrays(self) -> dict | None:
        """The device arrays (the names of Checkpoint.DEVICE, in the lane layout) as NumPy views of their
        own memory where that is host memory (the CPU arch: engine.kernels.readback.host_view), else None.
        A view keeps its array alive; writing to it writes the device state."""
        views = {name: host_view(getattr(self, "_" + name)) for name in Checkpoint.DEVICE}
        return views if all(v is not None for v in views.values()) else None

    def checkpoint(self) -> Checkpoint:
        """Everything needed to continue bit-for-bit: device arrays, the sample counter, and what the
        host drained."""
        return Checkpoint(state=to_host(self._state), theta=to_host(self._theta), diag=to_host(self._diag),
                          status=to_host(self._status), acc=to_host(self._acc), samples=self.samples,
                          drained={n: d.points() for n, d in self.drains.items()},
                          dropped={n: d.dropped for n, d in self.drains.items() if d.dropped is not None})

    def restore(self, ckpt: Checkpoint) -> None:
        for name in Checkpoint.DEVICE:
            from_host(getattr(self, "_" + name), getattr(ckpt, name))
        self.samples = int(ckpt.samples)
        for name, drain in self.drains.items():
            drain.restore(ckpt.drained.get(name), ckpt.dropped.get(name, 0))


class Ensemble(DeviceEnsemble):
    """N triangles on the device, with the integrator, precision, arch and sampling fixed at creation.

    Parameters
    ----------
    params: masses, springs, rest lengths.
    q, v: initial positions and velocities, shape (N, 3, 2).
    integration: dt, integrator, precision, arch, sample stride and the force's form in one
        (engine.integration.Integration; its force ``auto`` is resolved here, by
        engine.calibration.fastest_force), or else given one by one (the force then ``divide``): dt (time step); integrator ``euler`` (the paper's), ``verlet`` or
        ``yoshida4``; precision ``f64`` or ``f32`` (state and arithmetic; accumulators are always f64);
        arch ``cpu``, ``cuda``, ``vulkan`` or ``auto``; sample_stride, the steps between sample points
        (theta unwrap, observers).
    observe: what to record (engine.observables.ObserveConfig, or kernel parts already built from one:
        Observers); None records nothing but theta1 and the diagnostics.
    diag_every: sample points between evaluations of |E - E0|, |L|, |P| and finiteness (and at the end
        of every launch: advance calls of a multiple of diag_every samples keep the maxima independent of
        the slicing); 1 checks at every sample point.
    lanes: trajectories per outer-loop iteration (compile-time; default 16 on CPU, 1 on GPU).
    schedule: the order of the lanes' steps (engine.kernels.schedule): ``pipelined`` interleaves the two
        halves of the lanes, ``sequential`` steps them in turn; the numbers are the same to the bit.
        None: on the CPU, the one measured faster on this machine for the precision, integrator,
        lanes and threads (engine.calibration: measured once for an ensemble of 16384 trajectories or
        more, then cached; pipelined before that), sequential for an odd number of lanes and on a GPU.
    block_dim: GPU threads per block.  (On the CPU, Taichi 1.7.4 hands each thread 512 outer iterations
        at a time whatever loop_config says -- measured; :func:`spread_factor` works around it.)
    seed: of the Lyapunov shadow's random direction.
    shadow: (q, v) of each trajectory's Lyapunov shadow, given instead of drawn (a replayed trajectory
        keeps the one its run drew for it: engine.orbit_replay).
    """

    def __init__(self, params: Parameters, q, v, *, integration: Integration | None = None, dt: float | None = None,
                 integrator: str = "euler", precision: str = "f64", arch: str = "cpu", sample_stride: int = 10,
                 observe: ObserveConfig | Observers | None = None, lanes: int | None = None, threads: int | None = None,
                 block_dim: int = 128, seed: int = 0, diag_every: int = DIAG_EVERY, schedule: str | None = None,
                 shadow: tuple | None = None):
        if integration is None:
            integration = Integration(dt, integrator, precision, arch, sample_stride)
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        if q.ndim != 3 or q.shape[1:] != (3, 2) or v.shape != q.shape:
            raise ValueError(f"q and v must both have shape (N, 3, 2); got {q.shape} and {v.shape}")
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            raise ValueError("initial positions and velocities must be finite")
        self.arch = backend.ensure(integration.arch, integration.precision, threads)
        self.integration = integration = integration.with_force(threads=threads)
        import taichi as ti

        self.params, self.dt, self.integrator = params, integration.dt, integration.integrator
        self.precision, self.sample_stride = integration.precision, integration.sample_stride
        integrator, precision = self.integrator, self.precision
        _positive("diag_every", diag_every, integer=True)
        self.diag_every = int(diag_every)
        lanes = int(lanes) if lanes is not None else default_lanes(self.arch)
        _positive("lanes", lanes, integer=True)
        # only where the CPU was asked for: the calibration's ensembles then run on the same Taichi settings
        if schedule is None and integration.arch == "cpu" and lanes >= 2 and lanes % 2 == 0:
            from .calibration import fastest_schedule

            schedule = fastest_schedule(precision, integrator, lanes, threads, q.shape[0])
        self.schedule = resolve_schedule(schedule, lanes)
        if not isinstance(observe, Observers):
            observe = (observe if observe is not None else ObserveConfig(msd=None)).build(self.sample_dt, params)
        if observe["swim"] is not None:
            raise ValueError("observe.swim measures the swim on a sphere; the planar model's centre of mass stays at "
                             "rest (engine.sphere_ensemble.SphereEnsemble runs the spherical model)")
        self.observers = observe
        kernels = assign_offsets(self.observers.all(), lanes)
        self.n = q.shape[0]
        self.layout = LaneLayout(self.n, lanes)
        self.lanes, self.n_iter = lanes, self.layout.n_iter
        real = ti.f64 if precision == "f64" else ti.f32
        q, v = self.layout.pad(q), self.layout.pad(v)  # the arrays themselves where N fills the lanes
        theta0 = np.arctan2(q[:, 0, 1] - q[:, 1, 1], q[:, 0, 0] - q[:, 1, 0])
        if shadow is not None:
            shadow = tuple(self.layout.pad(np.asarray(x, dtype=float).reshape(-1, 3, 2)) for x in shadow)
        start = SimpleNamespace(params=params, q=q, v=v, theta0=theta0, seed=seed, shadow=shadow)
        self._allocate((q.reshape(-1, 6), v.reshape(-1, 6)), real, theta0, len(DIAG_COLUMNS), kernels, start)
        self._prm = ti.ndarray(ti.f64, shape=(9,))
        self._prm.from_numpy(np.concatenate([1.0 / params.masses, params.stiffness, params.rest_lengths]))
        crossings = self.observers["poincare"]  # the kernel always takes a crossing buffer and its counter
        self._points = ti.ndarray(ti.f64, shape=(crossings.capacity if crossings else 1, len(CROSSING_COLUMNS)))
        self._counter = ti.ndarray(ti.i32, shape=(2,))
        fill(self._counter, 0)
        self.drains = {name: k.drain(self) for name, k in self.observers.kernels.items() if k.needs_drain}
        """The host sides of the observers that drain (engine.kernels.observers.Drain), by name."""
        initialise, advance = build_kernels(lanes, integrator, precision, kernels, block_dim, self.schedule,
                                            integration.force)
        initialise(self._state, self._diag, self._prm)
        self.spread = spread_factor(self.n_iter, ti.lang.impl.current_cfg().cpu_max_num_threads, self.arch)
        device = SimpleNamespace(state=self._state, theta=self._theta, diag=self._diag, status=self._status, acc=self._acc,
                                 prm=self._prm, points=self._points, counter=self._counter)
        self._launch = bind(advance, device, self.sample_stride, self.dt, self.diag_every, self.spread, self.n)
        self.samples = 0

    def result(self) -> EnsembleResult:
        return EnsembleResult.from_arrays(self.layout.from_lanes(to_host(self._state)),
                                          self.layout.from_lanes(to_host(self._theta)),
                                          self.layout.from_lanes(to_host(self._diag)),
                                          self.layout.from_lanes(to_host(self._status)),
                                          self.samples, self.sample_stride, self.dt)


__all__ = ["DeviceEnsemble", "Ensemble", "EnsembleResult", "default_lanes", "spread_factor"]
