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


EDGES = 0.01 * np.sinh(np.linspace(-np.arcsinh(300), np.arcsinh(300), 97))  # the default speed bins


def _propagator_rows(gamma, front_share=0.0, speed=0.05, groups=4, lags=(10.0, 256.0, 1024.0, 2048.0), seed=0):
    """Stored-propagator-like rows: Laplace increments of scale 0.05 t^gamma, a share of them at +-speed t."""
    rng = np.random.default_rng(seed)
    out = []
    for g in range(groups):
        for lag in lags:
            x = rng.laplace(0, 0.05 * lag**gamma, 200_000)
            front = rng.random(x.size) < front_share
            x[front] = rng.choice([-1.0, 1.0], front.sum()) * speed * lag * rng.uniform(0.99, 1.01, front.sum())
            counts, _ = np.histogram(x / lag, EDGES)
            out.append(pd.DataFrame({"group": g, "lag": lag, "u_lo": EDGES[:-1], "u_hi": EDGES[1:], "count": counts,
                                     "n_outside": x.size - counts.sum()}))
    return pd.concat(out, ignore_index=True)


def test_propagator_claims_tell_a_levy_collapse_from_a_self_similar_one_and_find_fronts():
    from reproduction.claims import AGREES, DISAGREES, NO_DATA
    from reproduction.claims.features import propagator_claims

    summary = pd.DataFrame({"group": range(4), "alpha": 1.8})
    window = (250.0, 2500.0)
    collapse, fronts = propagator_claims(summary, _propagator_rows(1 / 1.2, front_share=0.1), window, "t")
    assert collapse.verdict == AGREES and fronts.verdict == AGREES and "lags 256, 1024, 2048" in collapse.ours
    assert "median speed 0.05" in fronts.ours
    collapse, fronts = propagator_claims(summary, _propagator_rows(0.9), window, "t")  # gamma = alpha / 2
    assert collapse.verdict == DISAGREES and fronts.verdict == DISAGREES and "gamma - alpha/2 = 0.0" in collapse.ours
    ballistic = propagator_claims(summary.assign(alpha=2.0), _propagator_rows(1.0), window, "t")
    assert {c.verdict for c in ballistic} == {NO_DATA}
    assert {c.verdict for c in propagator_claims(summary, _propagator_rows(0.9), (3000.0, 9000.0), "t")} == {NO_DATA}


def test_ageing_claim_asks_whether_a_later_start_removes_the_disagreement():
    from reproduction.claims import AGREES, DISAGREES, NO_DATA
    from reproduction.claims.features import ageing_claim

    lags = np.array([256.0, 2560.0])
    ergodicity = pd.DataFrame({"group": np.repeat([0, 1, 2], 2), "lag": np.tile(lags, 3),
                               "ratio": [1.0, 0.5, 1.0, 2.0, 1.0, 1.0], "ratio_lo": [0.9, 0.4, 0.9, 1.6, 0.9, 0.8],
                               "ratio_hi": [1.1, 0.6, 1.1, 2.4, 1.1, 1.2]})

    def ageing(aged_ratio):
        return pd.DataFrame({"group": np.repeat([0, 1, 2], 2), "age": 1e5, "lag": np.tile(lags, 3), "tamsd": 1.0,
                             "eamsd": 1.0 / np.array(aged_ratio).repeat(2)})

    relaxed = ageing_claim(ergodicity, ageing([0.95, 1.1, 1.0]), (250.0, 2500.0), "t")
    assert relaxed.verdict == AGREES and relaxed.ours.startswith("2 of 3 groups disagree at t = 2560")
    assert ageing_claim(ergodicity, ageing([0.5, 2.0, 1.0]), (250.0, 2500.0), "t").verdict == DISAGREES
    assert ageing_claim(ergodicity, pd.DataFrame(), (250.0, 2500.0), "t").verdict == NO_DATA
