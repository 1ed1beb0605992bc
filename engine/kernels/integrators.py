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
"""
import taichi as ti

INTEGRATORS = ("euler", "verlet", "yoshida4")

YOSHIDA_C1 = 1.0 / (2.0 - 2.0 ** (1.0 / 3.0))
YOSHIDA_C0 = 1.0 - 2.0 * YOSHIDA_C1


def make_step(integrator: str, acceleration):
    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator must be one of {', '.join(INTEGRATORS)}; got {integrator!r}")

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
