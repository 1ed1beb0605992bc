"""The spherical model in the ensemble kernel (engine.kernels.sphere, engine.sphere_ensemble) against the
NumPy reference (engine.sphere) and against what the model conserves.

Tolerances: in f64 the kernel and the reference take the same RATTLE steps in a different order of
operations (LLVM contracts products into FMAs, the reference divides by |x|^2 where the kernel
multiplies by 1/R^2), so they part at round-off, 1e-16 relative per step, amplified by at most
e^(lambda t) with lambda < 0.1 over t = 20 (a factor below 10): 1e-10 leaves four orders of margin.
"""
import numpy as np
import pytest

from engine import Parameters, initial, sphere
from engine import observables as ob
from engine.ensemble import Ensemble
from engine.kernels.integrators import YOSHIDA_C0, YOSHIDA_C1
from engine.sphere_ensemble import SphereEnsemble

PRM = Parameters()
R = 5.0
AMPLITUDES = [[0.1, 0.1, 0.1], [0.5, 0.5, 0.5], [1.2, 1.2, 1.2]]
PHASES = [[0.0, np.pi / 8, 0.0]] * 3


def states(radius=R):
    return sphere.normal_modes(PRM, AMPLITUDES, PHASES, radius=radius)


def reference(x, v, h, steps, integrator="verlet", every=1):
    """RATTLE (engine.sphere.rattle_step), or Yoshida's triple jump of it; the states every ``every`` steps."""
    sizes = (h,) if integrator == "verlet" else (YOSHIDA_C1 * h, YOSHIDA_C0 * h, YOSHIDA_C1 * h)
    xs, vs = [x], [v]
    for n in range(1, steps + 1):
        for s in sizes:
            x, v = sphere.rattle_step(PRM, x, v, s, R)
        if n % every == 0:
            xs.append(x)
            vs.append(v)
    return np.array(xs), np.array(vs)


@pytest.mark.parametrize("integrator", ["verlet", "yoshida4"])
def test_kernel_follows_the_numpy_rattle(integrator):
    x, v = states()
    ens = SphereEnsemble(PRM, x, v, radius=R, dt=0.01, integrator=integrator, sample_stride=10)
    ens.advance(2000)
    xr, vr = reference(x, v, 0.01, 2000, integrator)
    r = ens.result()
    assert np.abs(r.x - xr[-1]).max() < 1e-10
    assert np.abs(r.v - vr[-1]).max() < 1e-10
    assert r.ok.all()


@pytest.mark.parametrize("precision, constraint, momentum", [("f64", 1e-14, 1e-12), ("f32", 1e-6, 1e-4)])
def test_constraint_angular_momentum_and_bounded_energy(precision, constraint, momentum):
    """|x_i| = R to round-off (relative 2e-16 measured in f64, 8e-8 in f32), J = 0 kept (f64: 1.4e-13
    after 2e5 steps; f32 with its projection: 1.5e-5), and the energy error bounded and O(h^2): the
    ratio of the maxima at h and h/2 over the same time is 4 for a second-order method."""
    x, v = states()
    errors = []
    for dt in (0.02, 0.01):
        ens = SphereEnsemble(PRM, x, v, radius=R, dt=dt, precision=precision, sample_stride=10, diag_every=1)
        ens.advance(round(200 / dt))
        r = ens.result()
        assert r.ok.all()
        assert r.constraint_error_max.max() < constraint * R
        assert r.angular_momentum_max.max() < momentum
        errors.append(r.energy_error_max / r.energy0)
    assert errors[1].max() < 1e-3
    if precision == "f64":
        assert np.all((3.0 < errors[0] / errors[1]) & (errors[0] / errors[1] < 5.0))


def test_flat_limit_reproduces_the_planar_theta1():
    """At R = 1e4 (L / R = 2e-4) the orientation follows the planar kernel's velocity Verlet: the map onto
    the sphere moves the chords by (s / R)^2 ~ 1e-8 and the curvature the dynamics by the same order."""
    q, u = initial.normal_modes(PRM, AMPLITUDES, PHASES)
    planar = Ensemble(PRM, q, u, dt=0.01, integrator="verlet", sample_stride=10)
    planar.advance(5000)
    x, v = states(radius=1e4)
    ens = SphereEnsemble(PRM, x, v, radius=1e4, dt=0.01, sample_stride=10)
    ens.advance(5000)
    assert np.abs(ens.result().theta - planar.result().theta).max() < 1e-6


def swimmer_path(xs):
    """n(t) and the tangent part of r12 there, from states (K, N, 3, 3)."""
    c = xs.sum(axis=2)
    n = c / np.linalg.norm(c, axis=-1, keepdims=True)
    r12 = xs[:, :, 0] - xs[:, :, 1]
    return n, r12 - np.sum(r12 * n, axis=-1, keepdims=True) * n


def angle_between(a, b):
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def test_swim_moments_and_orientation_match_numpy():
    """The swim table's MSD is the mean over segments of (R psi)^2, psi the angle between n(t0) and
    n(t0 + lag); theta turns as e, carried by Rodrigues' rotation from n(t) to n(t + dt) (written here
    as a rotation matrix, not the kernel's reflection form), turns about n."""
    x, v = states()
    stride, segment, samples = 10, 50, 400
    cfg = ob.ObserveConfig(msd=None, swim=ob.SwimConfig(segment=segment * 0.1, n_lags=8, window=(0.5, 4.0)))
    ens = SphereEnsemble(PRM, x, v, radius=R, dt=0.01, sample_stride=stride, observe=cfg)
    ens.advance(samples * stride)
    readout = ens.readouts()["swim"]
    xs, _ = reference(x, v, 0.01, samples * stride, every=stride)
    n, e = swimmer_path(xs)
    for j, lag in enumerate(ens.observers["swim"].lags):
        origins = np.arange(0, samples - lag + 1, segment)
        expected = np.mean((R * angle_between(n[origins], n[origins + lag])) ** 2, axis=0)
        got = readout.m.sums[:, j, list(readout.m.moments).index(2.0)] / readout.m.counts[j]
        np.testing.assert_allclose(got, expected, rtol=1e-7)

    theta = sphere.orientation_at_pole(xs[0])
    for k in range(1, samples + 1):
        a, b = n[k - 1], n[k]
        axis = np.cross(a, b)
        s = np.linalg.norm(axis, axis=-1, keepdims=True)
        axis, c = axis / s, np.sum(a * b, axis=-1)[:, None]
        ep = e[k - 1]  # Rodrigues: cos * e + sin * (axis x e) + (1 - cos) (axis . e) axis
        et = c * ep + s * np.cross(axis, ep) + (1 - c) * np.sum(axis * ep, axis=-1, keepdims=True) * axis
        theta += np.arctan2(np.sum(np.cross(et, e[k]) * b, axis=-1), np.sum(et * e[k], axis=-1))
    np.testing.assert_allclose(ens.result().theta, theta, atol=1e-9)


@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_slices_and_checkpoints_continue_bit_for_bit(precision):
    """One launch of 4000 steps, two of 2000, and a restore from the checkpoint between them give the same
    bits (the f32 projection runs at diagnostics points only, never at a launch's end)."""
    x, v = states()
    cfg = ob.ObserveConfig(msd=ob.MSDConfig(segment=20.0), swim=ob.SwimConfig(segment=20.0))
    whole = SphereEnsemble(PRM, x, v, radius=R, dt=0.01, precision=precision, observe=cfg)
    whole.advance(4000)
    sliced = SphereEnsemble(PRM, x, v, radius=R, dt=0.01, precision=precision, observe=cfg)
    sliced.advance(2000)
    ckpt = sliced.checkpoint()
    sliced.advance(2000)
    restored = SphereEnsemble(PRM, x, v, radius=R, dt=0.01, precision=precision, observe=cfg)
    restored.restore(ckpt)
    restored.advance(2000)
    for other in (sliced, restored):
        assert np.array_equal(other.result().x, whole.result().x)
        assert np.array_equal(other.result().theta, whole.result().theta)
        assert np.array_equal(other.accumulators(), whole.accumulators())


def test_refusals_name_what_to_do():
    x, v = states()
    with pytest.raises(ValueError, match="no constrained form"):
        SphereEnsemble(PRM, x, v, radius=R, dt=0.01, integrator="euler")
    with pytest.raises(ValueError, match="observe.lyapunov belongs to the planar model"):
        SphereEnsemble(PRM, x, v, radius=R, dt=0.01, observe=ob.ObserveConfig(lyapunov=ob.LyapunovConfig()))
    with pytest.raises(ValueError, match="must lie on the sphere"):
        SphereEnsemble(PRM, 1.01 * x, v, radius=R, dt=0.01)
    with pytest.raises(ValueError, match="tangent"):
        SphereEnsemble(PRM, x, v + 0.1 * x, radius=R, dt=0.01)
    q, u = initial.normal_modes(PRM, AMPLITUDES, PHASES)
    with pytest.raises(ValueError, match="swim on a sphere"):
        Ensemble(PRM, q, u, dt=0.01, observe=ob.ObserveConfig(swim=ob.SwimConfig()))


def test_the_series_keeps_the_orientation_and_nine_positions():
    """On the sphere a kept series holds theta and x1, y1, z1, ..., z3: its last point is the final state."""
    x, v = states()
    cfg = ob.ObserveConfig(msd=None, series=ob.SeriesConfig(stride=1.0, capacity=16))
    ens = SphereEnsemble(PRM, x, v, radius=R, dt=0.01, observe=cfg)
    ens.advance(5000)
    points, r = ens.points("series"), ens.result()
    assert points.shape == (3, 50, 10)
    assert np.array_equal(points[:, -1, 0], r.theta)
    assert np.array_equal(points[:, -1, 1:].reshape(3, 3, 3), r.x)
    table = ob.SeriesConfig(stride=1.0).table(points, ens.sample_dt, np.arange(3), np.zeros(3, int))
    assert list(table.columns[-9:]) == ["x1", "y1", "z1", "x2", "y2", "z2", "x3", "y3", "z3"]
