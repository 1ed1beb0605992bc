"""The ensemble kernel of the triangle on a sphere of radius R: RATTLE, the swimmer's orientation and
the diagnostics (the model and its derivation: engine.sphere, docs/physics.md "On a sphere").

Device arrays (owned by engine.sphere_ensemble.SphereEnsemble), ``lanes`` trajectories per outer
iteration as in the planar kernel (engine.kernels.advance):

* ``state``  (n_iter, 18, lanes), working precision: x1, y1, z1, x2, y2, z2, x3, y3, z3, then the
  velocities;
* ``theta``  (n_iter, lanes) f64: the swimmer's orientation, unwrapped (below);
* ``diag``   (n_iter, 7, lanes) f64: E0, max |E - E0|, max |J - J0|, max ||x_i| - R| over the checks,
  then J0 (engine.sphere_ensemble.SPHERE_DIAG_COLUMNS);
* ``status`` (n_iter, lanes) i32: the planar kernel's flags (engine.results.Status);
* ``acc``    (n_iter, n_columns, lanes) f64: the observers' accumulators (engine.kernels.observers);
* ``prm``    (11,) f64: inverse masses, stiffness, rest lengths, R^2 and 1/R^2.

**The step.**  One RATTLE step of size h (engine.sphere.rattle_step, the NumPy reference, has the same
algebra): a half kick with the cached acceleration, a drift whose radial multiplier c (one quadratic per
mass, its root near 0 written without cancellation) puts every mass back on |x| = R, the force at the
new positions, and a half kick made tangent by removing its radial part.  ``verlet`` is this step;
``yoshida4`` composes three of them (Yoshida's triple jump, engine.kernels.integrators.substeps), which
is symplectic and fourth order because RATTLE is symmetric.  Symplectic Euler has no such constrained
form here and is refused.

**The orientation.**  At a sample point the swimmer sits at n = sum m_i x_i / |sum m_i x_i| and points
along e, the part of r12 = x1 - x2 tangent there.  The previous sample's e_p (at n_p) is carried to n by
the rotation about n_p x n that takes n_p to n (the parallel transport along the great-circle arc
between the samples):  e_t = e_p - (e_p . n) / (1 + n_p . n) (n_p + n), and theta gains the signed angle
from e_t to e about n (engine.kernels.angles.turn_angle in the plane spanned by e_t and n x e_t).
theta is thus the body's rotation measured against a parallel-transported frame; in the flat limit
it is the planar theta1.  A turn above pi/2 between two samples flags the trajectory UNDERSAMPLED (no
certificate as in the plane: sample more often).  Every theta observer of the planar kernel (the MSD,
multi-tau, bouts, ergodicity, propagator) reads this theta unchanged; the swim observer
(engine.kernels.observers.SwimMoments) reads the positions.
"""
import math

import taichi as ti

from .. import backend
from .angles import turn_angle
from .diagnostics import INACCURATE_ENERGY, MOMENTUM_DRIFT, NON_FINITE
from .forces import make_length_ratio
from ..integration import SPHERE_INTEGRATORS
from .integrators import substeps
from .layout import column, make_load_params, set_column
from ..results import ENERGY_LIMIT, MOMENTUM_LIMIT

UNDERSAMPLED = 2
PAIRS = ((0, 1), (0, 2), (1, 2))
PRM_SIZE = 11

CONSTRAINT_LIMIT = 1e-6
"""A mass off the sphere by more than this times R flags the trajectory MOMENTUM_DRIFT (round-off keeps it
near 1e-16 R in f64 and 1e-7 R in f32: the drift multiplier re-solves the constraint every step)."""

_cache: dict = {}


def make_sphere_model(real, force: str = "divide"):
    """``acceleration(x, p)`` (9-vectors) of the chord springs (the ratio L / r in the form ``force``,
    engine.kernels.forces), ``potential(x, p)``, ``energy(x, u, p)`` and ``angular_momentum(x, u, p)``
    (a 3-vector in f64)."""
    ratio = make_length_ratio(real, force)

    @ti.func
    def acceleration(x, p):
        a = ti.Vector.zero(real, 9)
        for s in ti.static(range(3)):
            i, j = ti.static(PAIRS[s])
            dx = x[3 * i] - x[3 * j]
            dy = x[3 * i + 1] - x[3 * j + 1]
            dz = x[3 * i + 2] - x[3 * j + 2]
            w = p[3 + s] * (ratio(p[6 + s], dx * dx + dy * dy + dz * dz) - 1.0)
            a[3 * i] += w * dx
            a[3 * i + 1] += w * dy
            a[3 * i + 2] += w * dz
            a[3 * j] -= w * dx
            a[3 * j + 1] -= w * dy
            a[3 * j + 2] -= w * dz
        for r in ti.static(range(9)):
            a[r] *= p[r // 3]
        return a

    @ti.func
    def potential(x, p):
        v = ti.cast(0.0, real)
        for s in ti.static(range(3)):
            i, j = ti.static(PAIRS[s])
            d2 = ti.cast(0.0, real)
            for c in ti.static(range(3)):
                d2 += (x[3 * i + c] - x[3 * j + c]) ** 2
            stretch = ti.sqrt(d2) - p[6 + s]
            v += 0.5 * p[3 + s] * stretch * stretch
        return v

    @ti.func
    def energy(x, u, p):
        kin = ti.cast(0.0, real)
        for r in ti.static(range(9)):
            kin += 0.5 * u[r] * u[r] / p[r // 3]
        return kin + potential(x, p)

    @ti.func
    def angular_momentum(x, u, p):
        j = ti.Vector.zero(ti.f64, 3)
        for m in ti.static(range(3)):
            mass = 1.0 / ti.cast(p[m], ti.f64)
            xx = ti.Vector([ti.cast(x[3 * m + c], ti.f64) for c in ti.static(range(3))])
            uu = ti.Vector([ti.cast(u[3 * m + c], ti.f64) for c in ti.static(range(3))])
            j += mass * xx.cross(uu)
        return j

    return acceleration, potential, energy, angular_momentum


def make_rattle(acceleration):
    """``step(h, q, v, a, l, p)``: one RATTLE step of size h on lane l of the local (9, lanes) arrays
    (positions, velocities, cached acceleration), in place (module docstring)."""

    @ti.func
    def step(h, q: ti.template(), v: ti.template(), a: ti.template(), l, p):
        x = column(q, l)
        kick = column(v, l) + 0.5 * h * column(a, l)
        d = h * kick
        r2 = p[9]
        for m in ti.static(range(3)):
            xx = x[3 * m] ** 2 + x[3 * m + 1] ** 2 + x[3 * m + 2] ** 2
            xd = x[3 * m] * d[3 * m] + x[3 * m + 1] * d[3 * m + 1] + x[3 * m + 2] * d[3 * m + 2]
            dd = d[3 * m] ** 2 + d[3 * m + 1] ** 2 + d[3 * m + 2] ** 2
            b = xx + xd
            k = (xx - r2) + 2.0 * xd + dd
            c = -k / (b + ti.sqrt(b * b - xx * k))
            for r in ti.static(range(3)):
                kick[3 * m + r] += (c / h) * x[3 * m + r]
        xn = x + h * kick
        an = acceleration(xn, p)
        u = kick + 0.5 * h * an
        for m in ti.static(range(3)):
            radial = (u[3 * m] * xn[3 * m] + u[3 * m + 1] * xn[3 * m + 1] + u[3 * m + 2] * xn[3 * m + 2]) * p[10]
            for r in ti.static(range(3)):
                u[3 * m + r] -= radial * xn[3 * m + r]
        set_column(q, l, xn)
        set_column(v, l, u)
        set_column(a, l, an)

    return step


@ti.func
def swimmer(x, p):
    """The swimmer's position n (unit 3-vector, the normalised centre of mass) and the unnormalised part
    e of r12 = x1 - x2 tangent at n, in f64."""
    c = ti.Vector.zero(ti.f64, 3)
    for m in ti.static(range(3)):
        mass = 1.0 / ti.cast(p[m], ti.f64)
        for r in ti.static(range(3)):
            c[r] += mass * ti.cast(x[3 * m + r], ti.f64)
    n = c / c.norm()
    r12 = ti.Vector([ti.cast(x[r] - x[3 + r], ti.f64) for r in ti.static(range(3))])
    return n, r12 - r12.dot(n) * n


@ti.func
def transported_turn(n_p, e_p, n, e):
    """The signed angle about n from e_p, carried from n_p to n by the rotation about n_p x n, to e
    (module docstring)."""
    e_t = e_p - (e_p.dot(n) / (1.0 + n_p.dot(n))) * (n_p + n)
    return turn_angle(e_t.dot(e_t), 0.0, e.dot(e_t), n.cross(e_t).dot(e))


def build_sphere_kernels(lanes: int, integrator: str, precision: str, observers: tuple = (), block_dim: int = 128,
                         force: str = "divide"):
    """Compile (or fetch) ``initialise`` and ``advance`` of the spherical model for one static
    configuration; ``observers`` as for engine.kernels.advance.build_kernels (theta observers and
    SwimMoments: no shadow, no crossings), ``force`` the form of the springs' L / r (engine.kernels.forces)."""
    if integrator not in SPHERE_INTEGRATORS:
        raise ValueError(f"integrator {integrator!r} has no constrained form on the sphere; choose one of "
                         f"{', '.join(SPHERE_INTEGRATORS)} (RATTLE and its fourth-order composition)")
    if any(o.has_shadow or o.records_crossings for o in observers):
        raise ValueError("the Lyapunov shadow and the Poincare section are planar observers")
    key = (lanes, integrator, precision, tuple(o.key for o in observers), block_dim, force, backend.program_key())
    if key in _cache:
        return _cache[key]
    real = ti.f64 if precision == "f64" else ti.f32
    acceleration, potential, energy, angular_momentum = make_sphere_model(real, force)
    step = make_rattle(acceleration)
    coefficients = substeps(integrator)
    state_t = ti.types.ndarray(dtype=real, ndim=3)
    f64_2 = ti.types.ndarray(dtype=ti.f64, ndim=2)
    f64_3 = ti.types.ndarray(dtype=ti.f64, ndim=3)
    i32_2 = ti.types.ndarray(dtype=ti.i32, ndim=2)
    prm_t = ti.types.ndarray(dtype=ti.f64, ndim=1)

    load_prm = make_load_params(real, PRM_SIZE)

    @ti.func
    def stored(state: ti.template(), it, l):
        return (ti.Vector([state[it, r, l] for r in ti.static(range(9))]),
                ti.Vector([state[it, 9 + r, l] for r in ti.static(range(9))]))

    @ti.func
    def off_sphere(x, radius):
        worst = ti.cast(0.0, ti.f64)
        for m in ti.static(range(3)):
            xx = ti.Vector([ti.cast(x[3 * m + c], ti.f64) for c in ti.static(range(3))])
            worst = ti.max(worst, ti.abs(xx.norm() - radius))
        return worst

    @ti.kernel
    def initialise(state: state_t, diag: f64_3, prm: prm_t):
        p = load_prm(prm)
        for it in range(state.shape[0]):
            for l in range(lanes):
                x, u = stored(state, it, l)
                diag[it, 0, l] = ti.cast(energy(x, u, p), ti.f64)
                j = angular_momentum(x, u, p)
                for c in ti.static(range(3)):
                    diag[it, 4 + c, l] = j[c]

    @ti.func
    def project_angular_momentum(q: ti.template(), v: ti.template(), l, p, drift):
        """Remove the round-off drift of J from lane l by a rigid rotation, v_i -= w x x_i with I w = drift
        (I the inertia tensor about the centre): the f32 kernel's counterpart of the planar projection
        (engine.kernels.diagnostics), an impulse that keeps the shape, the constraint and tangency."""
        inertia = ti.Matrix.zero(ti.f64, 3, 3)
        for m in ti.static(range(3)):
            xx = ti.Vector([ti.cast(q[3 * m + c, l], ti.f64) for c in ti.static(range(3))])
            inertia += (xx.dot(xx) * ti.Matrix.identity(ti.f64, 3) - xx.outer_product(xx)) / ti.cast(p[m], ti.f64)
        w = inertia.inverse() @ drift
        for m in ti.static(range(3)):
            xx = ti.Vector([ti.cast(q[3 * m + c, l], ti.f64) for c in ti.static(range(3))])
            turn = w.cross(xx)
            for c in ti.static(range(3)):
                v[3 * m + c, l] -= ti.cast(turn[c], real)

    @ti.kernel
    def advance(state: state_t, theta: f64_2, diag: f64_3, status: i32_2, acc: f64_3, prm: prm_t,
                n_blocks: ti.i32, stride: ti.i32, dt_: ti.f64, sample0: ti.i32, diag_every: ti.i32, spread: ti.i32):
        ti.loop_config(block_dim=block_dim)
        for i in range(state.shape[0] * spread):  # spread: engine.ensemble.spread_factor
            if i % spread == 0:
                it = i // spread
                p = load_prm(prm)
                dt = ti.cast(dt_, real)
                radius = ti.sqrt(prm[9])
                q = ti.Matrix.zero(real, 9, lanes)
                v = ti.Matrix.zero(real, 9, lanes)
                a = ti.Matrix.zero(real, 9, lanes)
                n_p = ti.Matrix.zero(ti.f64, 3, lanes)  # the swimmer at the previous sample point
                e_p = ti.Matrix.zero(ti.f64, 3, lanes)
                th = ti.Vector.zero(ti.f64, lanes)
                flags = ti.Vector.zero(ti.i32, lanes)
                for l in range(lanes):
                    x, u = stored(state, it, l)
                    set_column(q, l, x)
                    set_column(v, l, u)
                    set_column(a, l, acceleration(x, p))
                    th[l] = theta[it, l]
                    flags[l] = status[it, l]
                for b in range(n_blocks):
                    # The swimmer where the block starts, evaluated here in every block rather than carried from
                    # the last: a launch that starts at this block runs the same code, so slicing cannot change
                    # theta (under Taichi's fast math the same formula compiled at another site can round apart).
                    for l in range(lanes):
                        n, e = swimmer(column(q, l), p)
                        set_column(n_p, l, n)
                        set_column(e_p, l, e)
                    for _ in range(stride):
                        for j in ti.static(range(len(coefficients))):
                            h = ti.cast(coefficients[j], real) * dt
                            for l in range(lanes):
                                step(h, q, v, a, l, p)
                    k = sample0 + b + 1
                    for l in range(lanes):
                        n, e = swimmer(column(q, l), p)
                        turn = transported_turn(column(n_p, l), column(e_p, l), n, e)
                        flags[l] |= ti.select(ti.abs(turn) > 0.5 * math.pi, UNDERSAMPLED, 0)
                        th[l] += turn
                    if k % diag_every == 0 or b == n_blocks - 1:
                        for l in range(lanes):
                            x, u = column(q, l), column(v, l)
                            e0 = diag[it, 0, l]
                            de = ti.abs(ti.cast(energy(x, u, p), ti.f64) - e0)
                            drift = angular_momentum(x, u, p) - ti.Vector([diag[it, 4 + c, l] for c in ti.static(range(3))])
                            dj = drift.norm()
                            off = off_sphere(x, radius)
                            finite = (de == de) & (dj == dj) & (de < 1e300)
                            flags[l] |= ti.select(finite, 0, NON_FINITE)
                            flags[l] |= ti.select(de > ENERGY_LIMIT * ti.abs(e0), INACCURATE_ENERGY, 0)
                            flags[l] |= ti.select((dj > MOMENTUM_LIMIT * ti.max(1.0, radius))
                                                  | (off > CONSTRAINT_LIMIT * radius), MOMENTUM_DRIFT, 0)
                            diag[it, 1, l] = ti.max(diag[it, 1, l], de)
                            diag[it, 2, l] = ti.max(diag[it, 2, l], dj)
                            diag[it, 3, l] = ti.max(diag[it, 3, l], off)
                            if ti.static(real == ti.f32):  # not at launch ends, so slicing cannot change the run
                                if k % diag_every == 0:
                                    project_angular_momentum(q, v, l, p, drift)
                    for obs in ti.static(observers):
                        obs.sample(acc, it, k, th, q)
                for l in range(lanes):
                    for r in ti.static(range(9)):
                        state[it, r, l] = q[r, l]
                        state[it, 9 + r, l] = v[r, l]
                    theta[it, l] = th[l]
                    status[it, l] = flags[l]

    _cache[key] = (initialise, advance)
    return initialise, advance
