"""engine.levywalk on synthetic walks with known answers: a renewal Levy walk, one whose speed grows with
the bout's duration, and one whose successive bouts are correlated (docs/statistics.md)."""
import numpy as np
import pytest
from scipy import stats

from engine import levywalk as lw

TAU0, DT, WINDOW, FIT = 20.0, 1.0, 10.0, (250.0, 2500.0)


def walk(nu, beta=0.0, correlation=0.0, duration=3e5, seed=1):
    """theta of a walk with Pareto(nu) durations above TAU0, speed 0.05 (tau / TAU0)^beta, alternating
    directions, successive durations coupled through a Gaussian AR(1) copula of coefficient
    ``correlation``, and a shape oscillation of amplitude 0.05 on top (the kind the smoothing removes)."""
    rng = np.random.default_rng(seed)
    n = int(3 * duration / TAU0)
    z = rng.standard_normal(n)
    if correlation:
        for i in range(1, n):
            z[i] = correlation * z[i - 1] + np.sqrt(1 - correlation ** 2) * z[i]
    tau = TAU0 * stats.norm.sf(z) ** (-1 / nu)
    change = lw._alternate(0.05 * (tau / TAU0) ** beta * tau, 1.0)
    theta = lw.skeleton(tau, change, DT, duration)
    return theta + 0.05 * np.sin(1.2 * np.arange(theta.size) * DT)


SEEDS = (1, 2, 3, 4)
"""Four walks per process: one Levy walk's time-averaged alpha scatters by about 0.07 from walk to walk
(its longest bouts dominate), so comparisons between walks are made on the mean of four."""


def diagnoses(**process):
    return [lw.diagnose(walk(seed=s, duration=2e5, **process), DT, WINDOW, FIT, shuffles=6, seed=s) for s in SEEDS]


def mean(ds, key, minus=None):
    return float(np.mean([getattr(d, key) - (getattr(d, minus) if minus else 0.0) for d in ds]))


@pytest.fixture(scope="module")
def renewal_walks():
    return diagnoses(nu=1.5)


@pytest.fixture(scope="module")
def fast_long_bouts():
    return diagnoses(nu=1.6, beta=0.15)


@pytest.fixture(scope="module")
def correlated_walks():
    return diagnoses(nu=1.5, correlation=0.9)


def test_bout_sequence_recovers_the_durations_and_changes():
    tau = np.array([40.0, 90.0, 30.0, 200.0, 60.0, 120.0])
    change = lw._alternate(0.1 * tau, 1.0)
    theta = lw.skeleton(tau, change, DT)
    seq = lw.bout_sequence(np.concatenate([[0.0], theta]), DT, WINDOW)
    # the first and the last bout are censored (no turn before, none after): the four inside are measured
    assert np.allclose(seq.length, tau[1:-1], atol=2 * DT)
    assert np.allclose(seq.change, change[1:-1], atol=0.1 * 2 * DT)


def test_renewal_walk_nu_beta_and_no_correlation(renewal_walks):
    # nu: binned MLE above the KS cutoff (about 1000 tail bouts per walk, error nu / sqrt(n) ~ 0.05 each)
    assert abs(mean(renewal_walks, "nu") - 1.5) < 0.08
    for d in renewal_walks:
        assert abs(d.beta) < 0.04 and abs(d.beta_tail) < 0.05  # one speed (0.015: the turns' resolution)
        assert abs(d.rho_length) < 0.05  # independent durations
        assert abs(d.alpha_skeleton - d.alpha_series) < 0.02  # the smoothing removed only the oscillation
    # independent bouts at one speed: shuffling, the speed law and one speed all leave alpha where it was
    assert abs(mean(renewal_walks, "alpha_shuffled", "alpha_skeleton")) < 0.03
    assert abs(mean(renewal_walks, "alpha_renewal", "alpha_series")) < 0.05
    assert abs(mean(renewal_walks, "alpha_one_speed", "alpha_series")) < 0.05
    assert abs(mean(renewal_walks, "alpha_series") - lw.levy_alpha(1.5)) < 0.1  # 3 - nu, up to the finite window


def test_speed_growing_with_duration_raises_alpha(fast_long_bouts):
    for d in fast_long_bouts:
        assert abs(d.beta - 0.15) < 0.03 and abs(d.beta_tail - 0.15) < 0.03
        assert d.levy_speed > d.levy
    assert abs(mean(fast_long_bouts, "nu") - 1.6) < 0.08
    # the speed law carries the effect: the renewal walk at v(tau) is the walk, the one-speed walk spreads
    # more slowly (towards 3 - nu)
    assert abs(mean(fast_long_bouts, "alpha_renewal", "alpha_series")) < 0.05
    assert mean(fast_long_bouts, "alpha_series", "alpha_one_speed") > 0.08


def test_correlated_bouts_are_seen_and_shuffling_removes_their_effect(correlated_walks):
    for d in correlated_walks:
        assert d.rho_length > 0.7 and d.rho_length_p < 1e-6
        assert abs(d.beta) < 0.04
    # a long bout followed by a long one the other way: the walk spreads less than its shuffle
    assert mean(correlated_walks, "alpha_shuffled", "alpha_skeleton") > 0.06


def test_levy_alpha_formula_and_its_ends():
    assert lw.levy_alpha(1.5) == pytest.approx(1.5)
    assert lw.levy_alpha(1.6, 0.15) == pytest.approx(1.7)
    assert lw.levy_alpha(0.9) == 2.0 and lw.levy_alpha(3.0) == 1.0  # ballistic and diffusive ends
    assert lw.levy_alpha(1.2, 0.2) == 2.0  # nu < 1 + 2 beta: ballistic


def test_too_few_bouts_is_nan_not_an_error():
    d = lw.diagnose(np.linspace(0, 10, 1000), DT, WINDOW, FIT)
    assert d.n_bouts == 0 and np.isnan(d.nu) and np.isnan(d.alpha_shuffled)
