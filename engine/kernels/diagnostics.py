"""Running diagnostics of every trajectory: |E - E0|, |L - L0|, |P - P0|, finiteness and the flags they raise
(engine.results.DIAG_COLUMNS; E0, L0 and P0 are the values at t = 0, kept in the same array).

They cost about three steps, so the kernel evaluates them every ``diag_every`` sample points and at the
last sample of every launch, from the device state (written back first: see engine.kernels.advance).
L and P are summed in f64 whatever the precision.

In f32 the kernel also projects the state back onto P = P0, L = L0 (zero for every study) at every
diagnostics point (``project`` of :func:`make_diagnostics`): symplectic Euler, Verlet and Yoshida
conserve both exactly in exact arithmetic (the forces are central and pairwise), so what drifts is
round-off alone; in f32 it random-walks to |L| ~ 1e-2 over 2e8 steps, and the centre of mass wanders off
so that the positions lose precision (the energy error grows 3-4x).  The projection subtracts only the
drift, as a velocity change of the centre of mass and a rigid rotation: an impulse that changes the
energy by O(drift^2) and leaves the shape, so the integrator stays symplectic on the constraint
surface between projections (the same correction a RATTLE-type step applies to a holonomic constraint).
"""
import taichi as ti

from ..results import ENERGY_LIMIT, MOMENTUM_LIMIT
from .layout import column, stored

NON_FINITE = 1
"""Status bit (engine.results.Status.NON_FINITE): the state became NaN or infinite."""
MOMENTUM_DRIFT = 4
"""Status bit (engine.results.Status.MOMENTUM_DRIFT): |L - L0| or |P - P0| exceeded MOMENTUM_LIMIT."""
INACCURATE_ENERGY = 8
"""Status bit (engine.results.Status.INACCURATE_ENERGY): |E - E0| exceeded ENERGY_LIMIT |E0|."""


def make_diagnostics(real, potential, lanes: int):
    """Return ``energy(x, u, p)``, ``momenta(x, u, p) -> (px, py, L)``, ``check(state, diag, it, p, flags,
    emax, lmax, pmax)``, which folds the current state of every lane into the running maxima and status
    flags (local lane vectors), and ``project(q, v, diag, it, p)``, which removes the drift of P and L
    from the lane matrices."""

    @ti.func
    def energy(x, u, p):
        kin = ti.cast(0.0, real)
        for m in ti.static(range(3)):
            kin += 0.5 * (u[2 * m] ** 2 + u[2 * m + 1] ** 2) / p[m]
        return kin + potential(x, p)

    @ti.func
    def centre(x, p):
        """Total mass M and centre of mass R = (rx, ry), in f64."""
        zero = ti.cast(0.0, ti.f64)
        mass, rx, ry = zero, zero, zero
        for m in ti.static(range(3)):
            mm = 1.0 / ti.cast(p[m], ti.f64)
            mass += mm
            rx += mm * ti.cast(x[2 * m], ti.f64)
            ry += mm * ti.cast(x[2 * m + 1], ti.f64)
        return mass, rx / mass, ry / mass

    @ti.func
    def momenta(x, u, p):
        """P = (px, py) and L about the centre of mass, in f64."""
        mass, rx, ry = centre(x, p)
        zero = ti.cast(0.0, ti.f64)
        px, py, ang = zero, zero, zero
        for m in ti.static(range(3)):
            mm = 1.0 / ti.cast(p[m], ti.f64)
            px += mm * ti.cast(u[2 * m], ti.f64)
            py += mm * ti.cast(u[2 * m + 1], ti.f64)
        vx, vy = px / mass, py / mass
        for m in ti.static(range(3)):
            mm = 1.0 / ti.cast(p[m], ti.f64)
            dx, dy = ti.cast(x[2 * m], ti.f64) - rx, ti.cast(x[2 * m + 1], ti.f64) - ry
            ang += mm * (dx * (ti.cast(u[2 * m + 1], ti.f64) - vy) - dy * (ti.cast(u[2 * m], ti.f64) - vx))
        return px, py, ang

    @ti.func
    def check(state: ti.template(), diag: ti.template(), it, p, flags: ti.template(), emax: ti.template(),
              lmax: ti.template(), pmax: ti.template()):
        for l in range(lanes):
            x, u = stored(state, it, l)
            err = ti.abs(ti.cast(energy(x, u, p), ti.f64) - diag[it, 0, l])
            px, py, ang = momenta(x, u, p)
            ang = ang - diag[it, 4, l]
            pabs = ti.sqrt((px - diag[it, 5, l]) ** 2 + (py - diag[it, 6, l]) ** 2)
            flags[l] |= ti.select(err < 1e300, 0, NON_FINITE)  # NaN or infinite state
            flags[l] |= ti.select(err > ENERGY_LIMIT * ti.abs(diag[it, 0, l]) + 1e-12, INACCURATE_ENERGY, 0)
            flags[l] |= ti.select((ti.abs(ang) > MOMENTUM_LIMIT) | (pabs > MOMENTUM_LIMIT), MOMENTUM_DRIFT, 0)
            emax[l] = ti.max(emax[l], err)
            lmax[l] = ti.max(lmax[l], ti.abs(ang))
            pmax[l] = ti.max(pmax[l], pabs)

    @ti.func
    def project(q: ti.template(), v: ti.template(), diag: ti.template(), it, p):
        """v <- v - dV - d_omega x (r - R) for every lane (6 x lanes matrices), computed in f64: dV the drift
        of the centre-of-mass velocity (P - P0) / M, d_omega = (L - L0) / I the drift of L as a rigid
        rotation about the centre of mass R.  The positions are left alone (a drift of R changes no
        shape or angle)."""
        for l in range(lanes):
            x, u = column(q, l), column(v, l)
            mass, rx, ry = centre(x, p)
            px, py, ang = momenta(x, u, p)
            inertia = ti.cast(0.0, ti.f64)
            for m in ti.static(range(3)):
                dx, dy = ti.cast(x[2 * m], ti.f64) - rx, ti.cast(x[2 * m + 1], ti.f64) - ry
                inertia += (1.0 / ti.cast(p[m], ti.f64)) * (dx * dx + dy * dy)
            vx, vy = (px - diag[it, 5, l]) / mass, (py - diag[it, 6, l]) / mass
            omega = (ang - diag[it, 4, l]) / inertia
            for m in ti.static(range(3)):
                dx, dy = ti.cast(x[2 * m], ti.f64) - rx, ti.cast(x[2 * m + 1], ti.f64) - ry
                v[2 * m, l] = ti.cast(ti.cast(u[2 * m], ti.f64) - vx + omega * dy, real)
                v[2 * m + 1, l] = ti.cast(ti.cast(u[2 * m + 1], ti.f64) - vy - omega * dx, real)

    return energy, momenta, check, project
