"""The ensemble kernel: N independent triangles, trajectories in the outer parallel loop, time inside.

Device arrays (Taichi ndarrays, owned by :class:`engine.ensemble.Ensemble`), with ``n_iter`` outer
iterations of ``lanes`` trajectories each (lanes innermost, so one iteration touches contiguous memory):

* ``state``  (n_iter, 12, lanes), working precision: x1, y1, x2, y2, x3, y3, then the velocities;
* ``theta``  (n_iter, lanes) f64: the unwrapped orientation theta1 of r12 = r1 - r2;
* ``diag``   (n_iter, 7, lanes) f64: E0, max |E - E0|, max |L - L0|, max |P - P0| over the checks, then
  L0 and P0 (engine.results.DIAG_COLUMNS);
* ``status`` (n_iter, lanes) i32: bit flags NON_FINITE, UNDERSAMPLED (engine.results.Status);
* ``acc``    (n_iter, n_columns, lanes) f64: the observers' accumulators (see engine.kernels.observers);
* ``prm``    (9,) f64: inverse masses, stiffness, rest lengths;
* ``points`` (capacity, 8) f64 and ``counter`` (2,) i32: the Poincare crossing buffer (engine.kernels.poincare).

Inside an outer iteration the ``lanes`` trajectories live in local (6, lanes) arrays and every step is
a *runtime* loop over the lanes, innermost: LLVM's loop vectoriser turns it into SIMD across
trajectories (4 doubles or 8 floats per AVX2 instruction), which unrolled per-lane code does not get
(the SLP vectoriser packs such code two-wide at best; benchmarks/RESULTS.md has the comparison).  The
steps between two sample points run in the order engine.kernels.schedule gives: on the CPU the two
halves of the lanes interleaved (one half's divisions beside the other half's arithmetic) or in turn,
whichever engine.calibration measured faster on the machine.  On a GPU ``lanes`` is 1 and the loop
disappears.

Taichi 1.7.4's CPU runtime hands a thread blocks of 512 outer iterations whatever ``block_dim`` says,
so an ensemble of fewer than 512 x threads iterations would run on one core.  ``advance`` therefore
takes ``spread``: the outer loop runs over ``spread`` times as many indices and only every
``spread``-th does work, which puts about 512 / spread iterations in each block
(engine.ensemble.spread_factor chooses it; 1 on GPUs and for large ensembles).

One call of ``advance`` integrates ``n_blocks * stride`` steps.  After every ``stride`` steps is a
*sample point*: theta1 is unwrapped there and each observer samples.  Observers with state of their
own bring their hooks (engine.kernels.observers.Lyapunov: the shadow trajectory;
engine.kernels.poincare.Crossings: the section crossings), so this loop only calls them.  The diagnostics (|E - E0|, |L|,
|P|, finiteness) cost about three steps, so they are evaluated every ``diag_every`` sample points and
at the last sample of every launch (the maxima are over those points).  They, and the Poincare
sections, read the state from ``state``, written back there first: computed from the local arrays
directly, their code stopped LLVM from vectorising the step loop (measured: 1.8e8 against 3.9e8
steps/s with the diagnostics, 1.6e8 against 3.7e8 with the sections).
The state stays in the iteration's local arrays (L1-resident); device memory is touched only when a
launch starts and ends, at diagnostics points and by the observers at sample points.

theta1 is unwrapped by accumulating the signed angle between the r12 of successive sample points,
(engine.kernels.angles.turn_angle, no atan2 so that it runs in f64 on Vulkan), which is exact as long
as r12 turns by less than pi between two samples.  A turn above pi/2 is accepted only where the sample
chord passes far enough from r12 = 0 that the path between the samples cannot have gone round it the
other way (engine.kernels.angles: the certified unwrapping); otherwise it flags the trajectory
UNDERSAMPLED (choose a smaller sample stride).  Sampling every step follows theta1 through any
near-collision.
"""

import math

import taichi as ti

from .. import backend
from .angles import chord_within, clearance2, turn_from_tangent, turn_tangent
from .diagnostics import make_diagnostics
from .forces import make_acceleration
from .integrators import make_phases, second_difference_bound, substeps
from .layout import column, make_load_params, set_column, store, stored
from .schedule import make_schedule

UNDERSAMPLED = 2
"""Status bit (engine.results.Status.UNDERSAMPLED): r12 turned by more than pi/2 between two sample points
and the chord between them passed too near r12 = 0 to certify the turn."""

_cache: dict = {}


def build_kernels(lanes: int, integrator: str, precision: str, observers: tuple = (), block_dim: int = 128,
                  schedule: str | None = None, force: str = "divide"):
    """Compile (or fetch) the ``initialise`` and ``advance`` kernels for one static configuration.

    ``observers`` is a tuple of bound observers (engine.kernels.observers, engine.kernels.poincare) with
    ``sample(acc, it, k, th, q)`` ti.funcs and a hashable ``key``; they are inlined at every sample point.
    At most one has a shadow trajectory (``has_shadow``: Lyapunov) and at most one records crossings
    (``records_crossings``: Poincare); their hooks are inlined where the loop below calls them.
    ``schedule`` orders the lanes' steps (engine.kernels.schedule); None takes the default for ``lanes``.
    ``force`` is the form of the springs' L / r (engine.kernels.forces: ``divide`` or ``rsqrt``).
    """
    key = (lanes, integrator, precision, tuple(o.key for o in observers), block_dim, schedule, force,
           backend.program_key())
    if key in _cache:
        return _cache[key]
    real = ti.f64 if precision == "f64" else ti.f32
    spring_factors, acceleration_from, acceleration, potential = make_acceleration(real, force)
    size, prepare, complete = make_phases(integrator, spring_factors, acceleration_from)
    kappa = second_difference_bound(integrator)
    energy, momenta, check_diagnostics, project_momenta = make_diagnostics(real, potential, lanes)
    caches_acceleration = integrator != "euler"
    lyap = next((o for o in observers if o.has_shadow), None)
    sec = next((o for o in observers if o.records_crossings), None)
    has_lyap, has_sec = lyap is not None, sec is not None
    if has_lyap:
        lyap.compile_for(real)
    if has_sec:
        sec.compile_for(real, acceleration)
    run_steps = make_schedule(schedule, lanes, len(substeps(integrator)), size, prepare,
                              complete, has_lyap)
    state_t = ti.types.ndarray(dtype=real, ndim=3)
    f64_2 = ti.types.ndarray(dtype=ti.f64, ndim=2)
    f64_3 = ti.types.ndarray(dtype=ti.f64, ndim=3)
    i32_2 = ti.types.ndarray(dtype=ti.i32, ndim=2)
    prm_t = ti.types.ndarray(dtype=ti.f64, ndim=1)
    points_t = ti.types.ndarray(dtype=ti.f64, ndim=2)
    counter_t = ti.types.ndarray(dtype=ti.i32, ndim=1)

    load_prm = make_load_params(real, 9)

    @ti.kernel
    def initialise(state: state_t, diag: f64_3, prm: prm_t):
        p = load_prm(prm)
        for it in range(state.shape[0]):
            for l in range(lanes):
                x, u = stored(state, it, l)
                diag[it, 0, l] = ti.cast(energy(x, u, p), ti.f64)
                diag[it, 5, l], diag[it, 6, l], diag[it, 4, l] = momenta(x, u, p)

    @ti.kernel
    def advance(
        state: state_t, theta: f64_2, diag: f64_3, status: i32_2, acc: f64_3, prm: prm_t,
        n_blocks: ti.i32, stride: ti.i32, dt_: ti.f64, sample0: ti.i32, diag_every: ti.i32,
        points: points_t, counter: counter_t, spread: ti.i32, n_traj: ti.i32,
    ):
        ti.loop_config(block_dim=block_dim)
        for i in range(state.shape[0] * spread):
            if i % spread == 0:
                it = i // spread
                p = load_prm(prm)  # per iteration: locals the compiler keeps in registers
                dt = ti.cast(dt_, real)
                q = ti.Matrix.zero(real, 6, lanes)
                v = ti.Matrix.zero(real, 6, lanes)
                a = ti.Matrix.zero(real, 6, lanes)
                w = ti.Matrix.zero(real, 3, lanes)  # spring factors: engine.kernels.forces
                qs = ti.Matrix.zero(real, 6, lanes)  # Lyapunov shadow
                vs = ti.Matrix.zero(real, 6, lanes)
                a_s = ti.Matrix.zero(real, 6, lanes)
                ws = ti.Matrix.zero(real, 3, lanes)
                prev_x = ti.Vector.zero(real, lanes)  # r12 at the previous sample point
                prev_y = ti.Vector.zero(real, lanes)
                clear2 = ti.Vector.zero(ti.f64, lanes)  # certified unwrapping: engine.kernels.angles
                tangent = ti.Vector.zero(real, lanes)  # tan(turn / 8) at a sample point
                below_pi = ti.Vector.zero(ti.i32, lanes)
                uncertified = ti.Vector.zero(ti.i32, lanes)
                th = ti.Vector.zero(ti.f64, lanes)
                flags = ti.Vector.zero(ti.i32, lanes)
                emax = ti.Vector.zero(ti.f64, lanes)
                lmax = ti.Vector.zero(ti.f64, lanes)
                pmax = ti.Vector.zero(ti.f64, lanes)
                qp = ti.Matrix.zero(real, 6, lanes)  # state and section offset g at the previous sample
                vp = ti.Matrix.zero(real, 6, lanes)
                gp = ti.Vector.zero(real, lanes)
                jc = ti.Vector.zero(real, 4)
                if ti.static(has_sec):
                    jc = sec.begin(p)
                for l in range(lanes):
                    x, u = stored(state, it, l)
                    set_column(q, l, x)
                    set_column(v, l, u)
                    if ti.static(caches_acceleration):
                        set_column(a, l, acceleration(x, p))
                    if ti.static(has_sec):
                        sec.load(l, x, u, qp, vp, gp, jc)
                    prev_x[l], prev_y[l] = x[0] - x[2], x[1] - x[3]
                    clear2[l] = clearance2(diag[it, 0, l], p, kappa, dt_, stride)
                    th[l] = theta[it, l]
                    flags[l] = status[it, l]
                    emax[l], lmax[l], pmax[l] = diag[it, 1, l], diag[it, 2, l], diag[it, 3, l]
                    if ti.static(has_lyap):
                        xs, us = lyap.load_shadow(acc, it, l)
                        set_column(qs, l, xs)
                        set_column(vs, l, us)
                        if ti.static(caches_acceleration):
                            set_column(a_s, l, acceleration(xs, p))
                h = dt * stride
                for b in range(n_blocks):
                    run_steps(stride, q, v, a, w, qs, vs, a_s, ws, p, dt)
                    k = sample0 + b + 1  # global index of this sample point
                    for l in range(lanes):  # the square roots and divisions of theta1's turn ...
                        x = q[0, l] - q[2, l]
                        y = q[1, l] - q[3, l]
                        tangent[l], below_pi[l] = turn_tangent(prev_x[l], prev_y[l], x, y)
                        uncertified[l] = chord_within(prev_x[l], prev_y[l], x, y, clear2[l])
                        prev_x[l], prev_y[l] = x, y
                    for l in range(lanes):  # ... apart from the series, so that the divider runs unstalled
                        turn = ti.cast(turn_from_tangent(tangent[l], below_pi[l]), ti.f64)
                        flags[l] |= ti.select((ti.abs(turn) > 0.5 * math.pi) & (uncertified[l] != 0), UNDERSAMPLED, 0)
                        th[l] += turn
                    if k % diag_every == 0 or b == n_blocks - 1:
                        store(state, it, q, v, lanes)  # read back from device memory: see the module docstring
                        check_diagnostics(state, diag, it, p, flags, emax, lmax, pmax)
                        if ti.static(real == ti.f32):  # round-off drift of P and L: see engine.kernels.diagnostics
                            if k % diag_every == 0:  # not at launch ends, so slicing cannot change the run
                                project_momenta(q, v, diag, it, p)
                    if ti.static(has_sec):
                        store(state, it, q, v, lanes)  # read back from device memory, like the diagnostics
                        sec.at_sample(state, it, k, points, counter, qp, vp, gp, jc, p, h, n_traj)
                    for obs in ti.static(observers):
                        obs.sample(acc, it, k, th, q)
                    if ti.static(has_lyap):
                        if k % lyap.renorm == 0:
                            lyap.renormalise(acc, it, q, v, qs, vs)
                            if ti.static(caches_acceleration):
                                for l in range(lanes):
                                    set_column(a_s, l, acceleration(column(qs, l), p))
                store(state, it, q, v, lanes)
                if ti.static(has_lyap):
                    lyap.store_shadow(acc, it, qs, vs)
                for l in range(lanes):
                    theta[it, l] = th[l]
                    status[it, l] = flags[l]
                    diag[it, 1, l] = emax[l]
                    diag[it, 2, l] = lmax[l]
                    diag[it, 3, l] = pmax[l]

    _cache[key] = (initialise, advance)
    return initialise, advance


def bind(advance, device, stride: int, dt: float, diag_every: int, spread: int, n_traj: int):
    """``advance`` bound to one ensemble: ``device`` holds its arrays (``state``, ``theta``, ``diag``,
    ``status``, ``acc``, ``prm``, ``points``, ``counter``, as above) and the other arguments its fixed
    settings.  Returns ``launch(n_blocks, sample0)``, which integrates ``n_blocks`` sample intervals from
    sample point ``sample0``: the kernel's arguments, in its order, written once here beside it."""
    def launch(n_blocks: int, sample0: int) -> None:
        advance(device.state, device.theta, device.diag, device.status, device.acc, device.prm, n_blocks, stride, dt,
                sample0, diag_every, device.points, device.counter, spread, n_traj)
    return launch
