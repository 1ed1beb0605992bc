"""reproduction.claims.reflection_strobe: alpha of theta1 strobed in the unreflected orientation."""
import numpy as np
import pandas as pd
import pytest

from engine.analysis import held_where, series_alpha
from reproduction.claims import AGREES, DISAGREES, NO_DATA
from reproduction.claims import reflection_strobe


def test_strobed_alpha_matches_on_a_walk_and_the_hold_is_causal(rng):
    np.testing.assert_array_equal(held_where(np.arange(6.0), np.array([0, 1, 0, 0, 1, 0], bool)),
                                  [np.nan, 1, 1, 1, 4, 4])
    walk = np.cumsum(rng.standard_normal(200_000)) * 0.1  # alpha = 1
    assert series_alpha(walk, 0.5, (250.0, 2500.0)) == pytest.approx(1.0, abs=0.1)
    flips = np.repeat(rng.random(2000) < 0.5, 100)  # reflected half of the time, in stretches of 50 time units
    assert series_alpha(held_where(walk, ~flips)[np.isfinite(held_where(walk, ~flips))], 0.5, (250.0, 2500.0)) == \
        pytest.approx(1.0, abs=0.1)
    table = pd.DataFrame({"energy": [1.0, 1.5], "alpha": [1.0, 0.98], "alpha_strobed": [1.02, 0.95],
                          "unreflected": [0.6, 0.55]})
    claim = reflection_strobe.strobe_claim
    assert claim(table).verdict == AGREES
    assert claim(table.assign(alpha_strobed=[1.3, 0.95])).verdict == DISAGREES
    assert claim(table.assign(unreflected=1.0)).verdict == DISAGREES  # nothing reflected: no test
    assert claim(pd.DataFrame()).verdict == NO_DATA
    assert len(reflection_strobe.strobe_figure(table).data) == 2
