"""The velocity autocorrelation and the Green-Kubo coefficient (engine.autocorrelation) on processes with
known answers: the direct sum, an Ornstein-Uhlenbeck velocity (C(t) = s^2 e^(-t / tau), D = s^2 tau),
Brownian motion (white velocity) and a steady rotation (no plateau)."""
import numpy as np
import pytest

from engine.autocorrelation import green_kubo, running_integral, velocity_autocorrelation


def test_the_autocorrelation_is_the_direct_sum():
    rng = np.random.default_rng(0)
    theta = np.cumsum(rng.standard_normal(1001))
    c = velocity_autocorrelation(theta, 0.5, 40)
    v = np.diff(theta) / 0.5
    for j in (0, 1, 7, 40):
        assert c[j] == pytest.approx(np.mean(v[: v.size - j] * v[j:]), rel=1e-10)
    with pytest.raises(ValueError, match="max_lag 1000 needs a series of more than 1001"):
        velocity_autocorrelation(theta, 0.5, 1000)


def ornstein_uhlenbeck(n: int, h: float, tau: float, s: float, seed: int) -> np.ndarray:
    """theta at n + 1 samples whose velocity over each step is an exact AR(1) sampling of an OU process."""
    rng = np.random.default_rng(seed)
    a = np.exp(-h / tau)
    v = np.empty(n)
    v[0] = s * rng.standard_normal()
    noise = s * np.sqrt(1 - a * a) * rng.standard_normal(n)
    for k in range(1, n):
        v[k] = a * v[k - 1] + noise[k]
    return np.concatenate(([0.0], np.cumsum(v * h)))


def test_an_ornstein_uhlenbeck_velocity_gives_its_known_correlation_and_d():
    """C(j h) = s^2 a^j and I(inf) = h s^2 (1 + a) / (2 (1 - a)) (= s^2 tau to O(h^2 / tau^2)): 2e5 steps of
    h = 0.5 at tau = 5 hold 2e4 correlation times, so D_GK's relative error is about sqrt(2 x 250 / 1e5) ~ 7%
    over the window; asserted within 15% and its 95% block interval holding the exact value."""
    h, tau, s = 0.5, 5.0, 0.3
    theta = ornstein_uhlenbeck(200_000, h, tau, s, seed=1)
    gk = green_kubo(theta, h, (50.0, 250.0))
    a = np.exp(-h / tau)
    np.testing.assert_allclose(gk["C"][:5], s**2 * a ** np.arange(5), rtol=0.05)
    exact = h * s**2 * (1 + a) / (2 * (1 - a))
    assert exact == pytest.approx(s**2 * tau, rel=1e-3)
    assert gk["D_gk"] == pytest.approx(exact, rel=0.15)
    assert gk["D_gk_lo"] <= exact <= gk["D_gk_hi"]


def test_brownian_motion_has_d_half_its_step_variance_per_time():
    """Steps of variance q every h: white velocity, C(0) = q / h^2 and C(j > 0) = 0, so I(t) = q / (2 h),
    the MSD's D = MSD / (2 t) (within 5%: 1e5 steps, the window's mean of I averages many lags)."""
    rng = np.random.default_rng(2)
    h, q = 1.0, 0.04
    theta = np.concatenate(([0.0], np.cumsum(np.sqrt(q) * rng.standard_normal(100_000))))
    gk = green_kubo(theta, h, (25.0, 250.0))
    assert gk["D_gk"] == pytest.approx(q / (2 * h), rel=0.05)
    assert gk["D_gk_lo"] < gk["D_gk"] < gk["D_gk_hi"]


def test_a_steady_rotation_has_no_plateau():
    """theta = v t: C(j) = v^2 at every lag, I(t) = v^2 (t + h / 2) grows without bound (no D: ballistic)."""
    h, v = 0.5, 0.2
    theta = v * h * np.arange(4001)
    gk = green_kubo(theta, h, (25.0, 250.0), blocks=0)
    assert np.isnan(gk["D_gk_lo"]) and np.isnan(gk["D_gk_hi"])  # no blocks, no interval
    np.testing.assert_allclose(gk["C"], v**2, rtol=1e-9)
    np.testing.assert_allclose(gk["I"], v**2 * (gk["lag"] + h / 2), rtol=1e-9)
    np.testing.assert_allclose(running_integral(np.array([2.0, 1.0, 0.0]), 0.5), [0.5, 1.0, 1.0])
