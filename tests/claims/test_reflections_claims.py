"""reproduction.claims.reflections: none below E = 2/3, rare just above, more often as E grows."""
import numpy as np
import pandas as pd

from reproduction.claims import AGREES, DISAGREES
from reproduction.claims import reflections


def test_reflection_claims_count_collinear_crossings():
    summary = pd.DataFrame({"energy": [0.6, 0.7, 1.0, 1.5], "n_trajectories": 10})

    def pts(e, n):
        return pd.DataFrame({"energy": e, "trajectory": np.arange(n) % 10})

    points = pd.concat([pts(0.7, 4), pts(1.0, 500), pts(1.5, 5000)])  # upward crossings: half the reflections
    grows, rare = reflections.reflection_claims(points, summary, 1e5)
    assert grows.verdict == AGREES and rare.verdict == AGREES
    rates = reflections.reflection_rates(points, summary, 1e5)
    np.testing.assert_allclose(rates.rate, [0.0, 8e-6, 1e-3, 1e-2])
    np.testing.assert_allclose(rates.share_reflecting, [0.0, 0.4, 1.0, 1.0])
    assert reflections.reflection_claims(pd.concat([points, pts(0.6, 1)]), summary, 1e5)[0].verdict == DISAGREES
    assert reflections.reflection_claims(pd.concat([points, pts(0.7, 100)]), summary, 1e5)[1].verdict == DISAGREES
    fig = reflections.reflection_rate_figure(rates, 2 / 3)
    assert list(fig.data[0].x) == [0.7, 1.0, 1.5]  # the energy without reflections left off the log axis


def test_the_threshold_law_recovers_a_power_of_the_distance_to_two_thirds():
    """rate = c (E - 2/3)^p exactly: the fit returns p and the distance where the rate is RARE_RATE."""
    energies = np.array([0.6, 0.67, 0.68, 0.7, 0.8, 1.0, 1.5])
    p, c = 1.8, 0.3
    rate = np.where(energies > 2 / 3, c * np.clip(energies - 2 / 3, 0, None) ** p, 0.0)
    rates = pd.DataFrame({"energy": energies, "rate": rate})
    fitted, width = reflections.threshold_law(rates)
    assert abs(fitted - p) < 1e-9
    assert abs(width - (reflections.RARE_RATE / c) ** (1 / p)) < 1e-9 * width
    assert np.isnan(reflections.threshold_law(rates[rates.energy < 0.675])[0])  # one energy above 2/3
