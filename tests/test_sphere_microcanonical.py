"""The microcanonical sampler on the sphere at J = 0 (engine.sphere_microcanonical): exact energy, zero
angular momentum, on the constrained shell, and a measure the flow leaves invariant."""
import numpy as np
import pytest
from scipy import stats

from engine import Parameters, sphere
from engine import sphere_microcanonical as smc
from engine.sphere_ensemble import SphereEnsemble

PRM = Parameters()


def _observables(x):
    """V and the signed volume x1 . (x2 x x3) (the triangle's size and handedness on the sphere)."""
    return sphere.potential_energy(PRM, x), np.einsum("ni,ni->n", x[:, 0], np.cross(x[:, 1], x[:, 2]))


@pytest.mark.parametrize("radius, energy", [(5.0, 0.4), (1.5, 1.2)])
def test_states_lie_on_the_shell(radius, energy):
    x, v = smc.sample(PRM, energy, 2000, radius, seed=3)
    assert np.abs(sphere.energy(PRM, x, v) - energy).max() < 1e-12
    assert np.abs(sphere.angular_momentum(PRM, x, v)).max() < 1e-12
    assert np.abs(np.linalg.norm(x, axis=-1) - radius).max() < 1e-13 * radius
    assert np.abs(np.sum(x * v, axis=-1)).max() < 1e-12


def _after_flow(x, v, radius):
    ens = SphereEnsemble(PRM, x, v, radius=radius, dt=0.01, sample_stride=10)
    ens.advance(10_000)  # t = 100
    return ens.result().x


@pytest.mark.parametrize("radius, energy", [(5.0, 0.4), (1.5, 1.2)])
def test_the_measure_is_invariant_under_the_flow(radius, energy):
    """1e4 states integrated for t = 100 keep the distribution of V and of the signed volume (two-sample
    KS against an independent draw), at small curvature and at L / R = 1.33, where the triangle spans
    the sphere."""
    x, v = smc.sample(PRM, energy, 10_000, radius, seed=1)
    fresh = _observables(smc.sample(PRM, energy, 10_000, radius, seed=2)[0])
    for before, after in zip(fresh, _observables(_after_flow(x, v, radius))):
        assert stats.ks_2samp(before, after).pvalue > 1e-3


def test_the_invariance_test_can_fail(monkeypatch):
    """Without the factor 1 / sqrt(det I) of the J = 0 constraint the draw is not invariant where the
    inertia varies most, at L / R = 1.33 and E = 1.2: V's distribution moves (KS p = 8e-7 measured)."""
    monkeypatch.setattr(smc, "inertia_determinant", lambda params, x: np.ones(len(x)))
    x, v = smc.sample(PRM, 1.2, 10_000, 1.5, seed=1)
    monkeypatch.undo()
    assert stats.ks_2samp(_observables(x)[0], _observables(_after_flow(x, v, 1.5))[0]).pvalue < 1e-4


def test_random_rotations_are_rotations_and_uniform():
    r = smc.random_rotations(np.random.default_rng(0), 20_000)
    assert np.abs(np.einsum("nij,nkj->nik", r, r) - np.eye(3)).max() < 1e-12
    assert np.abs(np.linalg.det(r) - 1).max() < 1e-12
    z = r[:, :, 2]  # the image of the pole: uniform on the sphere, so each component uniform in [-1, 1]
    for c in range(3):
        assert stats.kstest(z[:, c], stats.uniform(-1, 2).cdf).pvalue > 1e-3


def test_refusals():
    with pytest.raises(ValueError, match="energy"):
        smc.sample(PRM, -1.0, 10, 5.0)
    with pytest.raises(ValueError, match="radius"):
        smc.sample(PRM, 0.4, 10, 0.0)
