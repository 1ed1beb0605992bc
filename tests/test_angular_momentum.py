"""Angular momentum L != 0 (docs/physics.md, "Angular momentum"): initial states at a prescribed L, the
exact microcanonical sampler at fixed (E, L), and theta_g = theta1 - L int dt / I (the rotation observable).

The two-sample tests use fixed seeds, so they are deterministic; their thresholds (p > 1e-3 to accept,
p < 1e-6 to reject) are far apart compared with the spread of p-values of an exact sampler."""
import math

import numpy as np
import pytest
from scipy import stats

from engine import Parameters, initial, measure, microcanonical, model, simulate
from engine import observables as ob
from engine import study as study_mod
from engine.errors import StudyError

import reference

UNEQUAL = Parameters(masses=(1, 2, 0.7), stiffness=(1, 0.5, 2), rest_lengths=(2, 2.5, 1.8))


@pytest.mark.parametrize("params", [Parameters(), UNEQUAL], ids=["paper", "unequal"])
@pytest.mark.parametrize("energy, L", [(0.4, 0.5), (0.4, -1.0), (1.2, 0.5), (1.2, 1.5)])
def test_sampler_hits_energy_and_angular_momentum(params, energy, L):
    q, v = microcanonical.sample(params, energy, 2000, seed=1, angular_momentum=L)
    np.testing.assert_allclose(model.energy(params, q, v), energy, rtol=1e-10, atol=0)
    initial.check_rest_frame(params, q, v, L=L)
    np.testing.assert_allclose(model.angular_momentum(params, q, v), L, rtol=0, atol=1e-12)
    assert np.abs(model.linear_momentum(params, v)).max() < 1e-12


def test_zero_angular_momentum_is_the_sampler_of_L_zero_and_its_limit():
    """L = 0 is the same code path (bit for bit); a small L draws the same shapes in distribution."""
    prm = Parameters()
    q0, v0 = microcanonical.sample(prm, 1.2, 5000, seed=4)
    q1, v1 = microcanonical.sample(prm, 1.2, 5000, seed=4, angular_momentum=0.0)
    np.testing.assert_array_equal(q0, q1)
    np.testing.assert_array_equal(v0, v1)
    qs, vs = microcanonical.sample(prm, 1.2, 5000, seed=5, angular_momentum=1e-3)
    for before, after in zip(_observables(prm, q0, v0), _observables(prm, qs, vs)):
        assert stats.ks_2samp(before, after).pvalue > 1e-3


def _observables(params, q, v):
    """V, the signed area (w3) and r12: what the invariance tests compare."""
    r12 = np.linalg.norm(q[:, 0] - q[:, 1], axis=-1)
    return model.potential_energy(params, q), model.cartesian_to_shape(params, q, v).w[:, 2], r12


@pytest.mark.parametrize("energy, L", [(0.4, 0.5), (0.4, 1.0), (1.2, 0.5), (1.2, 1.5)])
def test_the_measure_at_fixed_L_is_invariant_under_the_flow(energy, L):
    """5000 states integrated for t = 100 keep the distribution of V, w3 and r12 (two-sample KS against an
    independent draw) at two energies and two values of L each."""
    prm, n = Parameters(), 5000
    q, v = microcanonical.sample(prm, energy, n, seed=1, angular_momentum=L)
    fresh = _observables(prm, *microcanonical.sample(prm, energy, n, seed=2, angular_momentum=L))
    end = simulate(q, v, dt=0.01, duration=100.0, integrator="verlet")
    assert end.ok.all()
    for before, after in zip(fresh, _observables(prm, end.q, end.v)):
        assert stats.ks_2samp(before, after).pvalue > 1e-3


def test_ignoring_the_centrifugal_potential_fails_the_invariance_test():
    """The test can fail: shapes drawn with V instead of V_eff = V + L^2 / (4 |w|) (the L = 0 sampler at E,
    then its shape velocities scaled down to make room for the rotation) are not invariant at L = 2."""
    prm, energy, L, n = Parameters(), 1.2, 2.0, 5000
    q, v = microcanonical.sample(prm, energy, n, seed=3)
    room = energy - model.potential_energy(prm, q) - L**2 / (2 * model.moment_of_inertia(prm, q))
    keep = room > 0  # the shapes where the rotation fits
    q, v = q[keep], v[keep]
    v = v * np.sqrt(room[keep] / model.kinetic_energy(prm, v))[:, None, None]
    q, v = model.to_rest_frame(prm, q, v, L)
    end = simulate(q, v, dt=0.01, duration=100.0, integrator="verlet")
    before, after = _observables(prm, q, v)[0], _observables(prm, end.q, end.v)[0]
    assert stats.ks_2samp(before, after).pvalue < 1e-6


@pytest.mark.parametrize("family", ["normal_modes", "shape_modes"])
def test_mode_families_carry_L_and_count_its_energy(family):
    """The rigid rotation carrying L is added to the mode's state and its energy L^2 / (2 I) counts in E:
    the exact-energy rescale hits E and L to round-off, and an E at or below the equilibrium triangle's
    rotational energy is refused."""
    prm = Parameters()
    L = np.array([0.0, 0.5, 1.0, -1.0])
    q, v, _ = initial.rescale_to_energy(prm, family, [1.0, 1.0, 1.0], [0.0, math.pi / 8, 0.0], [0.6, 0.6, 1.0, 1.0],
                                        angular_momentum=L)
    np.testing.assert_allclose(model.energy(prm, q, v), [0.6, 0.6, 1.0, 1.0], rtol=1e-12)
    np.testing.assert_allclose(model.angular_momentum(prm, q, v), L, atol=1e-13)
    i0 = 4.0  # the equilateral triangle of side 2: 3 masses at 2 / sqrt 3 from the centre
    with pytest.raises(ValueError, match="equilibrium triangle carrying"):
        initial.rescale_to_energy(prm, family, [1.0, 1.0, 1.0], [0.0, 0.0, 0.0], [0.1], angular_momentum=1.0)
    q, v = initial.family(family)(prm, [[0.0, 0.0, 0.0]], [[0.0, 0.0, 0.0]], angular_momentum=1.0)
    assert model.energy(prm, q, v)[0] == pytest.approx(1.0 / (2 * i0), rel=1e-12)


def test_replicas_and_lyapunov_shadows_keep_each_states_L():
    prm = Parameters()
    q, v = microcanonical.sample(prm, 1.0, 3, seed=2, angular_momentum=0.7)
    qq, vv, _, _ = initial.replicas(prm, q, v, 4, angular_momentum=0.7)
    np.testing.assert_allclose(model.angular_momentum(prm, qq, vv), 0.7, atol=1e-13)
    qs, vs = initial.shadow(prm, qq, vv, 1e-8, seed=1)
    np.testing.assert_allclose(model.angular_momentum(prm, qs, vs), 0.7, atol=1e-13)
    np.testing.assert_allclose(model.energy(prm, qs, vs), model.energy(prm, qq, vv), rtol=1e-12)


def _rotation_tables(q, v, bouts=None, **kw):
    observe = ob.ObserveConfig(msd=ob.MSDConfig(segment=50.0), bouts=bouts,
                               rotation=ob.RotationConfig(segment=50.0, bouts=bouts))
    return measure(q, v, observe=observe, **kw)


def test_theta_g_is_theta1_at_zero_angular_momentum():
    """At L = 0 the geometric part is the raw rotation: the same rates to the bit, the same MSD fit to
    round-off (the raw MSD, with half-integer moment orders, forms |x|^2 as sqrt(|x|)^4)."""
    q, v = microcanonical.sample(Parameters(), 1.2, 6, seed=3)
    t = _rotation_tables(q, v, bouts=ob.BoutsConfig(), group=np.repeat([0, 1], 3), dt=0.01, duration=400.0)
    tr, s = t.trajectories, t.summary
    for c in ("nu", "nu_lo", "n_bouts"):  # the bouts of theta_g are theta1's, to the bit
        np.testing.assert_array_equal(s[ob.rotation.geometric_column(c)], s[c])
    assert (s.n_bouts > 0).all()
    np.testing.assert_array_equal(tr.rotation_rate_geometric, tr.rotation_rate)
    assert (tr.drift_rate == 0).all() and (tr.angular_momentum == 0).all()
    for c in ("alpha", "alpha_lo", "alpha_hi", "K_alpha"):
        np.testing.assert_allclose(s[ob.rotation.geometric_column(c)], s[c], rtol=1e-12)
    theta0 = np.arctan2(q[:, 0, 1] - q[:, 1, 1], q[:, 0, 0] - q[:, 1, 0])
    np.testing.assert_allclose(tr.rotation_rate, (tr.theta_final - theta0) / 400.0, rtol=1e-12)


def test_the_drift_integral_matches_an_independent_reference():
    """The kernel's trapezoid over the sample points (h = 0.1) against a NumPy Verlet integration that
    applies the trapezoid at every step (dt = 0.01): they differ by at most the trapezoid's error bound
    L (h^2 / 12) |f'(T) - f'(0)| with f = 1 / I (engine.kernels.observers.GeometricRotation), with 50%
    margin for the O(h^4) term and the step's own error; the drift does not accumulate in time."""
    prm, L, dt, n_steps, stride = Parameters(), 1.0, 0.01, 5000, 10
    q, v = microcanonical.sample(prm, 1.2, 4, seed=6, angular_momentum=L)
    t = _rotation_tables(q, v, dt=dt, duration=n_steps * dt, integrator="verlet")
    kernel_integral = t.trajectories.drift_rate.to_numpy() * n_steps * dt / L
    inverse = [1.0 / model.moment_of_inertia(prm, q)]
    qq, vv = q.copy(), v.copy()
    for _ in range(n_steps):
        qq, vv = reference.step(prm, qq, vv, dt, "verlet")
        inverse.append(1.0 / model.moment_of_inertia(prm, qq - model.centre_of_mass(prm, qq)[:, None]))
    f = np.array(inverse)
    fine = dt * (f[1:-1].sum(axis=0) + 0.5 * (f[0] + f[-1]))
    derivative = np.gradient(f, dt, axis=0)
    bound = (stride * dt) ** 2 / 12 * np.abs(derivative[-1] - derivative[0])
    assert np.all(np.abs(kernel_integral - fine) <= 1.5 * bound + 1e-9)


def test_low_energy_rotation_is_drift_plus_constvel(paper):
    """For small amplitudes (shape modes, A = 0.1, phi1 - phi2 = pi/2) and small L the drift rate is L / I0
    (I0 = 4, the equilateral moment of inertia) within 0.1% (<1 / I> differs from 1 / I0 at O(A^2):
    3e-4 measured), and the geometric rate is eq. `constVel`, (1/16) sqrt(3/2) A1 A2 sin(phi1 - phi2),
    within 2%, as at L = 0 (tests/test_kernel.py: over T = 4000 the slow modulation of the mode pair moves
    the mean rate by up to ~1.5% at either L); the raw rate is their sum."""
    L = np.array([2e-3, -2e-3, -1e-2])
    q, v = initial.shape_modes(paper, [[0.1, 0.1, 0.0]] * 3, [[np.pi / 2, 0, 0]] * 3, angular_momentum=L)
    tr = _rotation_tables(q, v, dt=0.01, duration=4000.0).trajectories
    const_vel = np.sqrt(1.5) / 16 * 0.01
    np.testing.assert_allclose(tr.drift_rate, L / 4.0, rtol=1e-3)
    np.testing.assert_allclose(tr.rotation_rate_geometric, const_vel, rtol=0.02)
    np.testing.assert_allclose(tr.rotation_rate, tr.drift_rate + tr.rotation_rate_geometric, rtol=1e-12)


def test_f32_runs_keep_the_initial_L():
    """The f32 kernel projects the round-off drift of L back onto L0 at every diagnostics point: at L = 0.8
    it must keep 0.8, not 0."""
    prm = Parameters()
    q, v = microcanonical.sample(prm, 1.0, 8, seed=7, angular_momentum=0.8)
    end = simulate(q, v, dt=0.01, duration=300.0, precision="f32")
    assert end.ok.all()
    np.testing.assert_allclose(model.angular_momentum(prm, end.q, end.v), 0.8, atol=1e-5)
    assert end.angular_momentum_max.max() < 1e-4


def _study(text: str):
    return study_mod.parse(study_mod.tomllib.loads(text))


def test_a_study_with_L_gets_the_rotation_observable_and_its_columns():
    s = _study('[study]\nname = "l"\n[initial]\nfamily = "microcanonical"\nenergy = [1.0]\nangular_momentum = 0.5\n'
               '[observe.msd]\nsegment = 500.0\n')
    assert s.turns and s.observe_config().rotation == ob.RotationConfig(segment=500.0)
    assert (s.groups().angular_momentum == 0.5).all()
    plain = _study('[study]\nname = "l"\n[initial]\nfamily = "microcanonical"\nenergy = [1.0]\n')
    dump = plain.model_dump(mode="json")
    assert "angular_momentum" not in dump["initial"] and "rotation" not in dump["observe"]  # fingerprints as before
    assert "angular_momentum" not in plain.groups() and plain.observe_config().rotation is None


@pytest.mark.parametrize("family", ["energy_shell", "section"])
def test_families_without_L_refuse_it(family):
    grid = '[[initial.grid]]\nparameter = "J1_over_J2"\nvalues = [0.5]\n[[initial.grid]]\nparameter = "psi1"\nvalues = [0.0]\n'
    with pytest.raises(StudyError, match="angular_momentum is not available"):
        _study(f'[study]\nname = "l"\n[initial]\nfamily = "{family}"\nenergy = [1.0]\nangular_momentum = 0.5\n'
               + (grid if family == "section" else ""))


def test_angular_momentum_as_a_number_and_as_a_grid_axis_is_refused():
    with pytest.raises(StudyError, match="both as a number and as a grid axis"):
        _study('[study]\nname = "l"\n[initial]\nfamily = "microcanonical"\nenergy = [1.0]\nangular_momentum = 0.5\n'
               '[[initial.grid]]\nparameter = "angular_momentum"\nvalues = [0.0, 1.0]\n')
