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


def test_nu_at_reads_the_scan_at_the_nearest_edge_in_log():
    from reproduction.claims.features import nu_at

    scan = pd.DataFrame({"t_lo": [100.0, 200.0, 400.0], "nu_above": [1.4, 1.5, 1.7], "nu_above_err": 0.05,
                         "n_above": [900, 400, 120]})
    assert nu_at(scan, 290.0) == (1.7, 1.96 * 0.05, 120)  # 290 is nearer 400 than 200 in log (linearly: 200)
    assert nu_at(scan, 200.0)[0] == 1.5 and np.isnan(nu_at(None, 200.0)[0]) and nu_at(scan, np.nan)[2] == 0


def _ergodic_summary(n=10, ratio_lo=0.8, ratio_hi=1.2, eb=0.1, alpha_ta_offset=0.0):
    return pd.DataFrame({"group": range(n), "alpha": 1.5, "eb_window": eb, "ta_ea_ratio": 1.0,
                         "ta_ea_ratio_lo": ratio_lo, "ta_ea_ratio_hi": ratio_hi, "alpha_ta": 1.5 + alpha_ta_offset,
                         "alpha_ta_q16": 1.3, "alpha_ta_q84": 1.7})


def test_ergodicity_claims_agree_on_an_ergodic_summary_and_each_can_fail():
    from reproduction.claims import AGREES, DISAGREES, NO_DATA
    from reproduction.claims.features import ergodicity_claims

    averages, exponent = ergodicity_claims(_ergodic_summary(), "t")
    assert averages.verdict == AGREES and exponent.verdict == AGREES and "spread 0.4" in exponent.ours
    assert ergodicity_claims(_ergodic_summary(ratio_lo=1.05), "t")[0].verdict == DISAGREES  # ratio above 1
    assert ergodicity_claims(_ergodic_summary(eb=0.8), "t")[0].verdict == DISAGREES  # no self-averaging
    assert ergodicity_claims(_ergodic_summary(alpha_ta_offset=-0.2), "t")[1].verdict == DISAGREES
    assert {c.verdict for c in ergodicity_claims(pd.DataFrame({"alpha": [1.0]}), "t")} == {NO_DATA}
