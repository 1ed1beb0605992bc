"""Symplectic one-step maps of one triangle (x, u, a): positions, velocities (6-vectors) and the
cached ``a = acceleration(x)``.

* ``euler``: semi-implicit (symplectic) Euler, the paper's method (SI Methods):
  v <- v + dt a(q);  q <- q + dt v.  First order; 1 force evaluation per step.
* ``verlet``: velocity Verlet (kick-drift-kick, Stormer-Verlet): second order; 1 evaluation per
  step thanks to the cached a (first-same-as-last).
* ``yoshida4``: Yoshida's (1990) fourth-order triple jump of Verlet sub-steps with
  c1 = 1 / (2 - 2^(1/3)), c0 = 1 - 2 c1: 3 evaluations per step.

All three are symplectic and conserve P and L exactly up to round-off (pairwise central forces).
Each step is a fixed sequence of sub-steps with one force evaluation each (``substeps``);
``make_phases`` splits each sub-step where it evaluates the force, so that the kernel can interleave the
halves of its lanes (engine.kernels.schedule).

``second_difference_bound`` gives the constant kappa of |x[n+1] - 2 x[n] + x[n-1]| <= kappa dt^2 A
(A a bound on |a|), which the certified unwrapping of theta1 uses (engine.kernels.angles).
"""
import numpy as np
import taichi as ti

from ..integration import INTEGRATORS, check_choice
from .layout import column, set_column

YOSHIDA_C1 = 1.0 / (2.0 - 2.0 ** (1.0 / 3.0))
YOSHIDA_C0 = 1.0 - 2.0 * YOSHIDA_C1


def _check(integrator: str) -> None:
    check_choice("integrator", integrator, INTEGRATORS)


def substeps(integrator: str) -> tuple:
    """The step sizes of one step's sub-steps, as multiples of dt: one force evaluation each."""
    _check(integrator)
    return {"euler": (1.0,), "verlet": (1.0,), "yoshida4": (YOSHIDA_C1, YOSHIDA_C0, YOSHIDA_C1)}[integrator]


def second_difference_bound(integrator: str) -> float:
    """kappa such that the positions at whole steps obey |x[n+1] - 2 x[n] + x[n-1]| <= kappa dt^2 A
    wherever every acceleration the step evaluates is bounded by A.

    Euler: x[n+1] - x[n] = dt v[n+1] = dt v[n] + dt^2 a(x[n]), so the second difference is dt^2 a(x[n]):
    kappa = 1.  A composition of Verlet sub-steps of sizes c_j dt (verlet: c = 1; yoshida4: C1, C0, C1)
    gives x[n+1] - x[n] = dt v[n] + dt^2 sum_i beta_i a_i and v[n+1] - v[n] = dt sum_i gamma_i a_i over
    the accelerations a_i at the sub-step points; the second difference is then
    dt^2 (sum_i (gamma_i - beta_i) a_i[n-1] + sum_i beta_i a_i[n]), the last point of step n-1 being the
    first of step n, and kappa is the sum of the coefficients' absolute values (1 for verlet, 1.949 for
    yoshida4, whose negative middle sub-step costs the excess)."""
    _check(integrator)
    if integrator == "euler":
        return 1.0
    subs = substeps(integrator)
    beta, gamma = np.zeros(len(subs) + 1), np.zeros(len(subs) + 1)
    for j, c in enumerate(subs):  # kick c/2, drift c, kick c/2
        gamma[j] += c / 2
        beta += c * gamma
        gamma[j + 1] += c / 2
    previous, current = gamma - beta, beta
    shared = previous[-1] + current[0]
    return float(np.abs(previous[:-1]).sum() + abs(shared) + np.abs(current[1:]).sum())


def make_phases(integrator: str, spring_factors, acceleration_from):
    """Each sub-step split where it evaluates the force, for the kernel's schedules (engine.kernels.schedule).

    Returns ``size(j, dt) -> h``, the size c_j dt of sub-step ``j`` (a runtime index, so that a schedule
    loops over the sub-steps instead of unrolling them), and ``prepare(h, q, v, a, w, l, prm, dt)`` and
    ``complete(h, q, v, a, w, l, prm, dt)``, acting in place on lane ``l`` of the local (6, lanes) arrays
    q, v, a (the cached acceleration) and the (3, lanes) array w of spring factors (engine.kernels.forces):

    * euler:  prepare: w = w(q);  complete: v <- v + dt a(q, w);  q <- q + dt v.
    * verlet and each sub-step of yoshida4:  prepare: v <- v + h/2 a;  q <- q + h v;  w = w(q);
      complete: a <- a(q, w);  v <- v + h/2 a.

    prepare then complete is exactly one sub-step: the same operations in the same order as the maps in
    the module docstring, whichever schedule interleaves the lanes."""
    coefficients = substeps(integrator)

    @ti.func
    def size(j, dt):
        h = dt
        if ti.static(coefficients != (1.0,)):
            c = coefficients[0]
            for k in ti.static(range(1, len(coefficients))):
                c = ti.select(j == k, coefficients[k], c)
            h = c * dt
        return h

    @ti.func
    def prepare(h, q: ti.template(), v: ti.template(), a: ti.template(), w: ti.template(), l, prm, dt):
        x = column(q, l)
        if ti.static(integrator != "euler"):
            u = column(v, l) + 0.5 * h * column(a, l)
            x += h * u
            set_column(v, l, u)
            set_column(q, l, x)
        set_column(w, l, spring_factors(x, prm))

    @ti.func
    def complete(h, q: ti.template(), v: ti.template(), a: ti.template(), w: ti.template(), l, prm, dt):
        x, u = column(q, l), column(v, l)
        f = acceleration_from(x, column(w, l), prm)
        if ti.static(integrator == "euler"):
            u += dt * f
            set_column(q, l, x + dt * u)
        else:
            u += 0.5 * h * f
            set_column(a, l, f)
        set_column(v, l, u)

    return size, prepare, complete
