"""The triangle on a sphere (engine.sphere, the NumPy reference of the curved-space model): RATTLE keeps
the masses on the sphere and the velocities tangent to round-off, conserves the total angular momentum
J, bounds the energy error at O(h^2), agrees with an independent high-order integration of the same
constrained equations, and at a large radius reproduces the planar kernel's theta1(t)."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from engine import Ensemble, Parameters, sphere

PRM = Parameters()


def _state(radius, amplitude=0.3, phases=(0.0, 0.4, 0.0)):
    return sphere.normal_modes(PRM, [[amplitude] * 3], [list(phases)], radius)


def test_the_carried_normal_modes_sit_on_the_sphere_at_zero_angular_momentum():
    x, v = _state(5.0)
    np.testing.assert_allclose(np.linalg.norm(x, axis=-1), 5.0, rtol=1e-15)
    assert np.abs(np.sum(x * v, axis=-1)).max() < 1e-14
    assert np.abs(sphere.angular_momentum(PRM, x, v)).max() < 1e-14
    assert sphere.energy(PRM, x, v)[0] > 0


def test_rattle_keeps_the_constraint_and_the_angular_momentum_and_bounds_the_energy():
    """R = 5 (L / R = 0.4: strongly curved), 2e4 steps of h = 0.01: |x_i| = R and x_i . v_i = 0 to 1e-13,
    J = 0 to 1e-13 (measured: 9e-16, 6e-17 and 1.7e-14; round-off accumulates like sqrt(steps)), and |E - E0| / E0 bounded: its largest value
    over the second half within 1.5x of that over the first (no drift), and a quarter of it at h / 2 (the
    O(h^2) of a second-order symplectic method, within 30%)."""
    x0, v0 = _state(5.0)
    xs, vs = sphere.integrate(PRM, x0, v0, 0.01, 20_000, 5.0, every=100)
    assert np.abs(np.linalg.norm(xs, axis=-1) - 5.0).max() < 1e-13
    assert np.abs(np.sum(xs * vs, axis=-1)).max() < 1e-13
    assert np.abs(np.array([sphere.angular_momentum(PRM, x, v) for x, v in zip(xs, vs)])).max() < 1e-13
    e0 = sphere.energy(PRM, x0, v0)[0]
    err = np.abs(np.array([sphere.energy(PRM, x, v)[0] for x, v in zip(xs, vs)]) / e0 - 1)
    half = err.size // 2
    assert err[half:].max() <= 1.5 * err[:half].max()
    xs2, vs2 = sphere.integrate(PRM, x0, v0, 0.005, 20_000, 5.0, every=200)  # the first half, t <= 100
    err2 = np.abs(np.array([sphere.energy(PRM, x, v)[0] for x, v in zip(xs2, vs2)]) / e0 - 1)
    assert err2.max() / err[:half + 1].max() == pytest.approx(0.25, rel=0.3)


def _constrained_rhs(radius):
    """d(x, v)/dt of masses on the sphere: the force projected on the tangent plane plus the centripetal
    term -|v|^2 x / R^2 that keeps them on it (the constraint's multiplier, solved exactly)."""
    def rhs(_, y):
        x, v = y[:9].reshape(1, 3, 3), y[9:].reshape(1, 3, 3)
        a = sphere.chord_forces(PRM, x) / PRM.masses[None, :, None]
        a = a - np.sum(a * x, axis=-1, keepdims=True) * x / radius**2 - np.sum(v * v, axis=-1, keepdims=True) * x / radius**2
        return np.concatenate([v.ravel(), a.ravel()])
    return rhs


def test_rattle_agrees_with_an_independent_integration_of_the_constrained_equations():
    """DOP853 (rtol 1e-12) on the Newtonian equations with the constraint force solved for, against RATTLE
    at h = 0.001, R = 5, to t = 20: positions within 1e-5 (RATTLE's global error, O(h^2) ~ 1e-6 times the
    growth of a regular orbit's phase error)."""
    x0, v0 = _state(5.0)
    sol = solve_ivp(_constrained_rhs(5.0), (0, 20.0), np.concatenate([x0.ravel(), v0.ravel()]), method="DOP853",
                    rtol=1e-12, atol=1e-12)
    xs, _ = sphere.integrate(PRM, x0, v0, 0.001, 20_000, 5.0, every=20_000)
    assert np.abs(xs[-1].ravel() - sol.y[:9, -1]).max() < 1e-5


def test_a_large_sphere_reproduces_the_planar_kernels_theta1():
    """R = 1e4 (L / R = 2e-4): the triangle near the pole is the planar one up to (L / R)^2 ~ 4e-8, so its
    theta1 (seen from the pole) follows the planar kernel's velocity Verlet (the same step as R -> inf) to
    1e-6 rad over t = 50 at the same dt, a regular orbit (A = 0.3)."""
    q, v = __import__("engine").initial.normal_modes(PRM, [[0.3] * 3], [[0.0, 0.4, 0.0]])
    ens = Ensemble(PRM, q, v, dt=0.01, integrator="verlet")
    planar = []
    for _ in range(50):
        ens.advance(100)
        planar.append(ens.result().theta[0])
    x0, vx0 = _state(1e4)
    xs, _ = sphere.integrate(PRM, x0, vx0, 0.01, 5000, 1e4, every=100)
    curved = np.unwrap(sphere.orientation_at_pole(xs[:, 0]))
    curved += np.round((planar[0] - curved[1]) / (2 * np.pi)) * 2 * np.pi  # the same branch of theta1
    assert np.abs(curved[1:] - np.array(planar)).max() < 1e-6


def test_the_geodesic_springs_are_the_chord_ones_to_order_l_over_r_squared_and_conserve_what_they_should():
    """g = d (1 + d^2 / (24 R^2) + O(d^4 / R^4)); geodesic_forces is -dV_g/dx along the sphere (central
    differences at fixed R, 1e-8); RATTLE with them keeps J = 0 to 1e-13 and E within 1e-3 over 5e3 steps."""
    from engine.model import PAIRS

    radius = 5.0
    x, v = _state(radius)
    d, g = sphere.chord_distances(x), sphere.geodesic_distances(x)
    np.testing.assert_allclose(g, d * (1 + d**2 / (24 * radius**2)), rtol=3 * (d.max() / radius) ** 4)

    def v_g(y):
        return sum(k / 2 * (radius * np.arccos(np.sum(y[:, i] * y[:, j], -1) / radius**2) - rest) ** 2
                   for (i, j), k, rest in zip(PAIRS, PRM.stiffness, PRM.rest_lengths))

    numeric = np.zeros_like(x)
    for i in range(3):
        for c in range(3):
            step = np.zeros_like(x)
            step[0, i, c] = 1e-6
            numeric[0, i, c] = -(v_g(x + step) - v_g(x - step))[0] / 2e-6

    def tangent(a):
        return a - np.sum(a * x, axis=-1, keepdims=True) * x / radius**2

    assert np.abs(tangent(sphere.geodesic_forces(PRM, x)) - tangent(numeric)).max() < 1e-8
    xs, vs = sphere.integrate(PRM, x, v, 0.01, 5000, radius, every=500, force=sphere.geodesic_forces)
    assert np.abs(np.array([sphere.angular_momentum(PRM, a, b) for a, b in zip(xs, vs)])).max() < 1e-13
    e = np.array([sphere.energy(PRM, a, b, sphere.geodesic_distances)[0] for a, b in zip(xs, vs)])
    assert np.abs(e / e[0] - 1).max() < 1e-3
