"""Running diagnostics of every trajectory: |E - E0|, |L|, |P| and finiteness (engine.results.DIAG_COLUMNS).

They cost about three steps, so the kernel evaluates them every ``diag_every`` sample points and at the
last sample of every launch, from the device state (written back first: see engine.kernels.advance).
L and P are summed in f64 whatever the precision.
"""
import taichi as ti

from .layout import stored

NON_FINITE = 1
"""Status bit (engine.results.Status.NON_FINITE): the state became NaN or infinite."""


def make_diagnostics(real, potential, lanes: int):
    """Return ``energy(x, u, p)`` and ``check(state, diag, it, p, flags, emax, lmax, pmax)``, which folds
    the current state of every lane into the running maxima and status flags (local lane vectors)."""

    @ti.func
    def energy(x, u, p):
        kin = ti.cast(0.0, real)
        for m in ti.static(range(3)):
            kin += 0.5 * (u[2 * m] ** 2 + u[2 * m + 1] ** 2) / p[m]
        return kin + potential(x, p)

    @ti.func
    def momenta(x, u, p):
        """|P| and L about the centre of mass, in f64."""
        zero = ti.cast(0.0, ti.f64)
        mass_sum, px, py, rx, ry, ang = zero, zero, zero, zero, zero, zero
        for m in ti.static(range(3)):
            mm = 1.0 / ti.cast(p[m], ti.f64)
            mass_sum += mm
            px += mm * ti.cast(u[2 * m], ti.f64)
            py += mm * ti.cast(u[2 * m + 1], ti.f64)
            rx += mm * ti.cast(x[2 * m], ti.f64)
            ry += mm * ti.cast(x[2 * m + 1], ti.f64)
        rx, ry = rx / mass_sum, ry / mass_sum
        vx, vy = px / mass_sum, py / mass_sum
        for m in ti.static(range(3)):
            mm = 1.0 / ti.cast(p[m], ti.f64)
            dx, dy = ti.cast(x[2 * m], ti.f64) - rx, ti.cast(x[2 * m + 1], ti.f64) - ry
            ang += mm * (dx * (ti.cast(u[2 * m + 1], ti.f64) - vy) - dy * (ti.cast(u[2 * m], ti.f64) - vx))
        return ti.sqrt(px * px + py * py), ang

    @ti.func
    def check(state: ti.template(), diag: ti.template(), it, p, flags: ti.template(), emax: ti.template(),
              lmax: ti.template(), pmax: ti.template()):
        for l in range(lanes):
            x, u = stored(state, it, l)
            err = ti.abs(ti.cast(energy(x, u, p), ti.f64) - diag[it, 0, l])
            pabs, ang = momenta(x, u, p)
            flags[l] |= ti.select(err < 1e300, 0, NON_FINITE)  # NaN or infinite state
            emax[l] = ti.max(emax[l], err)
            lmax[l] = ti.max(lmax[l], ti.abs(ang))
            pmax[l] = ti.max(pmax[l], pabs)

    return energy, check
