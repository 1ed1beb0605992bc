"""The exact microcanonical sampler at P = L = 0 (engine.microcanonical) and the section seeds.

The two-sample tests use fixed seeds, so they are deterministic; their thresholds (p > 1e-3 to accept,
p < 1e-6 to reject) are far apart compared with the spread of p-values of an exact sampler."""
import numpy as np
import pytest
from scipy import stats

from engine import Parameters, initial, microcanonical, model, simulate
from engine.observables.poincare import birkhoff

UNEQUAL = Parameters(masses=(1, 2, 0.7), stiffness=(1, 0.5, 2), rest_lengths=(2, 2.5, 1.8))


@pytest.mark.parametrize("params", [Parameters(), UNEQUAL], ids=["paper", "unequal"])
@pytest.mark.parametrize("energy", [0.001, 0.3, 1.5, 3.0])
def test_sampler_hits_the_energy_at_zero_momenta(params, energy):
    q, v = microcanonical.sample(params, energy, 2000, seed=1)
    np.testing.assert_allclose(model.energy(params, q, v), energy, rtol=1e-10, atol=0)
    initial.check_rest_frame(params, q, v, tol=1e-12)
    assert np.abs(model.angular_momentum(params, q, v)).max() < 1e-12
    assert np.abs(model.linear_momentum(params, v)).max() < 1e-12
    q2, _ = microcanonical.sample(params, energy, 2000, seed=1)
    np.testing.assert_array_equal(q, q2)  # seeded


def test_both_proposals_draw_the_same_shapes():
    """Where both rejection proposals apply (the box needs |w| bounded away from 0), their accepted shapes
    have the same distribution: each is exact, so the pilot's choice between them cannot bias."""
    prm, energy = Parameters(), 0.3
    bounds = microcanonical.ShapeBounds(prm, energy)
    assert bounds.w_lo > 0
    rng = np.random.default_rng(3)
    drawn = {}
    for name, propose in (("box", microcanonical._propose_box), ("radial", microcanonical._propose_radial)):
        w = np.concatenate([(lambda w, keep: w[keep])(*propose(bounds, energy, prm, rng, 1 << 16)) for _ in range(4)])
        drawn[name] = w
    for f in (lambda w: np.linalg.norm(w, axis=1), lambda w: w[:, 0], lambda w: model.shape_potential(prm, w)):
        assert stats.ks_2samp(f(drawn["box"]), f(drawn["radial"])).pvalue > 1e-3


def _observables(params, q, v):
    return model.potential_energy(params, q), model.cartesian_to_shape(params, q, v).w[:, 2]


def test_the_measure_is_invariant_under_the_flow():
    """~1e4 states integrated for t = 100 keep the distribution of V and of w3 (two-sample KS against an
    independent draw), at a regular energy and a chaotic one.  Today's energy_shell family (the linearised
    measure pushed along amplitude rays, w3 > 0 only) fails the same test at E = 1.2: the test can fail."""
    prm, n = Parameters(), 10_000
    for energy in (0.4, 1.2):
        q, v = microcanonical.sample(prm, energy, n, seed=1)
        fresh = _observables(prm, *microcanonical.sample(prm, energy, n, seed=2))
        end = simulate(q, v, dt=0.01, duration=100.0, integrator="verlet")
        assert end.ok.all()
        for before, after in zip(fresh, _observables(prm, end.q, end.v)):
            assert stats.ks_2samp(before, after).pvalue > 1e-3, energy
    q, v, _, _ = initial.energy_shell(prm, 1.2, n, seed=3)
    end = simulate(q, v, dt=0.01, duration=100.0, integrator="verlet")
    start_w3, end_w3 = _observables(prm, q, v)[1], _observables(prm, end.q, end.v)[1]
    assert stats.ks_2samp(start_w3, end_w3).pvalue < 1e-6


def test_small_energies_give_the_linearised_measure():
    """At E = 1e-3 the shares of the three shape-mode energies are uniform on the simplex (each share
    Beta(1, 2)), the mode angles and theta1 uniform, and the two mirror images equally likely."""
    prm, energy = Parameters(), 1e-3
    q, v = microcanonical.sample(prm, energy, 20_000, seed=4)
    s = model.cartesian_to_shape(prm, q, v)
    sm = model.shape_modes(prm)
    w, p = s.w.copy(), s.p.copy()
    mirrored = w[:, 2] < 0
    w[mirrored, 2] *= -1
    p[mirrored, 2] *= -1
    dw, om = w - sm.w_eq, sm.frequencies
    mode_energy = 2 * p**2 + om**2 * dw**2 / 8
    # the quadratic energy differs from the exact one by the cubic terms, O(sqrt(E)) relative (0.032)
    np.testing.assert_allclose(mode_energy.sum(axis=1), energy, rtol=np.sqrt(energy))
    shares = mode_energy / mode_energy.sum(axis=1)[:, None]
    for l in range(3):
        assert stats.kstest(shares[:, l], stats.beta(1, 2).cdf).pvalue > 1e-3
        angle = np.mod(np.arctan2(-4 * p[:, l] / om[l], dw[:, l]), 2 * np.pi) / (2 * np.pi)
        assert stats.kstest(angle, "uniform").pvalue > 1e-3
    assert stats.kstest((s.theta1 + np.pi) / (2 * np.pi), "uniform").pvalue > 1e-3
    assert stats.binomtest(int(mirrored.sum()), mirrored.size).pvalue > 1e-3


def test_section_states_sit_on_the_section_at_their_coordinates(paper):
    x, psi = np.meshgrid(np.linspace(0.05, 0.95, 7), np.linspace(0.1, 6.0, 9))
    q, v, ok = initial.section_states(paper, 0.5, x.ravel(), psi.ravel(), pair_share=0.5, psi2=0.3)
    assert ok.all()
    s = model.cartesian_to_shape(paper, q, v)
    b = birkhoff(s.w, s.p, paper)
    np.testing.assert_allclose(b.J1_over_J2, x.ravel(), atol=1e-12)
    np.testing.assert_allclose(np.angle(np.exp(1j * (b.psi1 - psi.ravel()))), 0, atol=1e-12)
    np.testing.assert_allclose(b.psi2, 0.3, atol=1e-12)
    np.testing.assert_allclose(s.w[:, 2], 2.0, atol=1e-12)  # dw3 = 0 ...
    assert np.all(s.p[:, 2] > 0)  # ... crossed upward
    np.testing.assert_allclose(model.energy(paper, q, v), 0.5, rtol=1e-12)
    # the whole energy in the pair: p3 ~ 0, and where the cubic terms of V add to it the cell is unreachable
    q, v, ok = initial.section_states(paper, 0.5, x.ravel(), psi.ravel(), pair_share=1.0)
    assert 0 < ok.sum() < ok.size
    assert np.isnan(q[~ok]).all()
    np.testing.assert_allclose(model.energy(paper, q[ok], v[ok]), 0.5, rtol=1e-12)


def test_zero_rest_length_is_the_integrable_limit():
    """Springs of zero rest length: each mass-weighted Jacobi vector is an isotropic oscillator of
    frequency sqrt(3) that keeps its own angular momentum, so r12 turns by 2 pi per period and
    |theta1(T)| / T = sqrt(3) for every orbit (within the bounded part, < 2 pi / T), at every energy
    (the system is scale-free).  Only the microcanonical family applies; mixed zero lengths are refused."""
    from engine import Parameters, simulate
    from engine import study as study_mod

    prm = Parameters(rest_lengths=[0.0, 0.0, 0.0])
    assert prm.zero_rest_length and prm.collision_energy == np.inf
    assert Parameters().collision_energy == 2.0
    T = 2000.0
    for energy in (0.3, 30.0):
        q, v = microcanonical.sample(prm, energy, 12, seed=3)
        np.testing.assert_allclose(model.energy(prm, q, v), energy, rtol=1e-10)
        res = simulate(q, v, dt=0.002, duration=T, params=prm, sample_stride=1)
        assert (res.status == 0).all()  # also the orbits through r12 ~ 0: the certified unwrapping follows them
        np.testing.assert_allclose(np.abs(res.theta) / T, np.sqrt(3.0), atol=2 * np.pi / T)
    with pytest.raises(ValueError, match="triangle inequality"):
        Parameters(rest_lengths=[0.0, 2.0, 2.0])
    base = {"study": {"name": "z"}, "model": {"rest_lengths": [0.0, 0.0, 0.0]},
            "initial": {"family": "microcanonical", "energy": [5.0]}, "integrate": {"dt": 0.01, "duration": 10.0},
            "observe": {"msd": {"segment": 10.0}}}
    assert study_mod.parse(base).params().zero_rest_length  # E = 5 > 2: no collision threshold here
    with pytest.raises(study_mod.StudyError, match="no equilibrium triangle"):
        study_mod.parse({**base, "initial": {"family": "normal_modes", "amplitudes": [0.1, 0.1, 0.1],
                                             "phases": [0.0, 0.0, 0.0]}})
    with pytest.raises(study_mod.StudyError, match="all three 0"):
        study_mod.parse({**base, "model": {"rest_lengths": [0.0, 2.0, 2.0]}})
