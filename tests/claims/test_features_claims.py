"""reproduction.claims.features: what several claims read off kept series."""
import numpy as np
import pandas as pd
import pytest

from reproduction.claims.features import bout_speeds, spectrum_features


def test_bout_speeds_are_read_between_turning_points():
    t = np.arange(0, 20_000.0, 0.5)
    tri = pd.DataFrame({"group": 0, "time": t, "theta": 0.3 * 50 * (2 / np.pi) *
                        np.arcsin(np.sin(2 * np.pi * t / 200))})  # bouts of 100 at +-0.3
    speeds = bout_speeds(tri, 10.0)
    # turning points are resolved at the window (10 of a 100-long bout): the speed reads low by up to 10%
    assert len(speeds) > 150 and np.median(speeds) == pytest.approx(0.3 * 0.95, rel=0.05)


def test_spectrum_features_find_the_line_and_the_walks_slope(rng):
    t = np.arange(1, 200_001) * 0.5
    one = pd.DataFrame({"time": t, "theta": np.cumsum(0.05 * rng.standard_normal(t.size)) + 0.3 * np.sin(1.3 * t)})
    peak, slope, lo, hi = spectrum_features(one)
    assert peak == pytest.approx(1.3, rel=0.02) and slope == pytest.approx(-2, abs=0.3) and hi == pytest.approx(10 * lo)
