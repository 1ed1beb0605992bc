"""Symplectic one-step maps of one triangle (x, u, a): positions, velocities (6-vectors) and the
cached ``a = acceleration(x)``.

* ``euler``: semi-implicit (symplectic) Euler, the paper's method (SI Methods):
  v <- v + dt a(q);  q <- q + dt v.  First order; 1 force evaluation per step.
* ``verlet``: velocity Verlet (kick-drift-kick, Stormer-Verlet): second order; 1 evaluation per
  step thanks to the cached a (first-same-as-last).
* ``yoshida4``: Yoshida's (1990) fourth-order triple jump of Verlet sub-steps with
  c1 = 1 / (2 - 2^(1/3)), c0 = 1 - 2 c1: 3 evaluations per step.

All three are symplectic and conserve P and L exactly up to round-off (pairwise central forces).
Each returns the new (q, v, a); ``a`` is unused by ``euler`` but kept so every step has one signature.

``second_difference_bound`` gives the constant kappa of |x[n+1] - 2 x[n] + x[n-1]| <= kappa dt^2 A
(A a bound on |a|), which the certified unwrapping of theta1 uses (engine.kernels.angles).
"""
import numpy as np
import taichi as ti

INTEGRATORS = ("euler", "verlet", "yoshida4")

YOSHIDA_C1 = 1.0 / (2.0 - 2.0 ** (1.0 / 3.0))
YOSHIDA_C0 = 1.0 - 2.0 * YOSHIDA_C1


def _check(integrator: str) -> None:
    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator must be one of {', '.join(INTEGRATORS)}; got {integrator!r}")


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
    subs = (1.0,) if integrator == "verlet" else (YOSHIDA_C1, YOSHIDA_C0, YOSHIDA_C1)
    beta, gamma = np.zeros(len(subs) + 1), np.zeros(len(subs) + 1)
    for j, c in enumerate(subs):  # kick c/2, drift c, kick c/2
        gamma[j] += c / 2
        beta += c * gamma
        gamma[j + 1] += c / 2
    previous, current = gamma - beta, beta
    shared = previous[-1] + current[0]
    return float(np.abs(previous[:-1]).sum() + abs(shared) + np.abs(current[1:]).sum())


def make_step(integrator: str, acceleration):
    _check(integrator)

    @ti.func
    def verlet(q, v, a, prm, h):
        v += 0.5 * h * a
        q += h * v
        a = acceleration(q, prm)
        v += 0.5 * h * a
        return q, v, a

    if integrator == "euler":

        @ti.func
        def step(q, v, a, prm, dt):
            v += dt * acceleration(q, prm)
            q += dt * v
            return q, v, a

    elif integrator == "verlet":
        step = verlet
    else:

        @ti.func
        def step(q, v, a, prm, dt):
            q, v, a = verlet(q, v, a, prm, YOSHIDA_C1 * dt)
            q, v, a = verlet(q, v, a, prm, YOSHIDA_C0 * dt)
            q, v, a = verlet(q, v, a, prm, YOSHIDA_C1 * dt)
            return q, v, a

    return step
