"""reproduction.claims.fig2: the spectrum's peak and slope, and the line splitting with its beat."""
import re

import numpy as np
import pandas as pd
import pytest

from reproduction.claims import AGREES, DISAGREES, NO_DATA
from reproduction.claims import fig2

from .synthetic import beating_series


def test_spectrum_claims_find_the_peak_and_the_brownian_slope():
    """A quasi-periodic theta at sqrt(3/2) (E = 0.02) and a random walk plus that oscillation (E = 0.62):
    the peak and the omega^-2 slope are found; shifting the frequency 20% is caught."""
    rng = np.random.default_rng(1)
    t = np.arange(1, 200_001) * 0.5
    periodic = 0.002 * t + 0.3 * np.sin(np.sqrt(1.5) * t)
    walk = np.cumsum(0.05 * rng.standard_normal(t.size)) + 0.3 * np.sin(np.sqrt(1.5) * t)
    series = pd.concat([pd.DataFrame({"trajectory": 0, "energy": 0.02, "time": t, "theta": periodic}),
                        pd.DataFrame({"trajectory": 1, "energy": 0.62, "time": t, "theta": walk})])
    assert [c.verdict for c in fig2.spectrum_claims(series)] == [AGREES] * 3
    shifted = series.assign(theta=np.where(series.energy == 0.02, 0.3 * np.sin(1.2 * np.sqrt(1.5) * series.time),
                                           series.theta))
    assert fig2.spectrum_claims(shifted)[0].verdict == DISAGREES


def test_beat_claim_needs_two_lines_and_their_beat():
    """Two lines 0.08 apart beat with period 2 pi / 0.08: agrees; one line at E = 0.28: disagrees."""
    low = beating_series(0.02, 0.0, trajectory=1)
    two = pd.concat([low, beating_series(0.28, 0.08)])
    claim = fig2.beat_claim(two)
    assert claim.verdict == AGREES and re.search(r"envelope period 78\.\d+ against 2 pi / splitting = 78\.\d", claim.ours)
    assert fig2.beat_claim(pd.concat([low, beating_series(0.28, 0.0)])).verdict == DISAGREES
    assert fig2.beat_claim(pd.concat([low, beating_series(0.28, 0.08, weaker=0.05)])).verdict == DISAGREES  # too weak
    assert fig2.beat_claim(low).verdict == NO_DATA
    fig = fig2.line_splitting_figure(two)
    assert len(fig.data) == 2 and "0.08" not in fig.data[0].name  # one trace per trajectory, its lines named


def test_brownian_slope_needs_a_decade_of_local_slope_minus_two():
    """A random walk's theta spectrum has local slope -2 over every decade; theta driven by a velocity
    correlated over 2000 time units (an Ornstein-Uhlenbeck velocity) is -2 only below 1/2000 and -4 above
    it: no decade of -2 below the peak."""
    rng = np.random.default_rng(2)
    dt, n = 0.5, 200_000
    t = np.arange(1, n + 1) * dt
    walk = np.cumsum(0.05 * rng.standard_normal(n))
    v, a = np.zeros(n), np.exp(-dt / 2000.0)
    kicks = rng.standard_normal(n) * np.sqrt(1 - a * a)
    for i in range(1, n):
        v[i] = a * v[i - 1] + kicks[i]
    persistent = np.cumsum(0.05 * v) * dt
    one = lambda theta: pd.DataFrame({"trajectory": 0, "energy": 0.62, "time": t, "theta": theta})  # noqa: E731
    brownian = fig2.brownian_slope_claim(one(walk), -2.0, 1e-3, 1e-2)
    assert brownian.verdict == AGREES and "decades" in brownian.ours
    centres, slopes = fig2.slope_curve(one(persistent))
    assert np.nanmedian(slopes[centres > 0.01]) < -3.3  # omega^-4 above the velocity's correlation rate
    assert fig2.brownian_slope_claim(one(persistent), -3.5, 1e-3, 1e-2).verdict == DISAGREES


def test_widest_band_finds_the_longest_run_within_tolerance():
    from engine.analysis import widest_band

    centres = np.geomspace(1e-3, 1.0, 31)
    slopes = np.where((centres > 2e-3) & (centres < 2e-2), -2.1, -3.0)
    slopes[25] = -2.0  # a single point is a narrower band
    lo, hi = widest_band(centres, slopes, -2.0, 0.3)
    assert lo > 2e-3 and hi < 2e-2 and hi / lo > 5
    assert np.isnan(widest_band(centres, np.full(31, -3.0), -2.0, 0.3)[0])


def test_green_kubo_claim_compares_where_alpha_is_one():
    from reproduction.claims.fig2 import green_kubo_claim, green_kubo_rows

    rng = np.random.default_rng(3)
    t = np.arange(0, 100_000.5, 0.5)
    series = pd.concat([pd.DataFrame({"group": g, "trajectory": g, "energy": e, "time": t, "theta": theta})
                        for g, e, theta in ((0, 1.29, np.concatenate(([0.0], np.cumsum(0.2 * rng.standard_normal(t.size - 1))))),
                                            (1, 0.02, 0.1 * t))])
    summary = pd.DataFrame({"group": [0, 1], "alpha": [1.0, 2.0], "D": [0.04, np.nan], "D_lo": [0.038, np.nan],
                            "D_hi": [0.042, np.nan]})
    rows = green_kubo_rows(series, summary, (250.0, 2500.0))
    claim = green_kubo_claim(rows, (250.0, 2500.0))
    assert claim.verdict == AGREES and "E = 1.29 (alpha 1): D_GK = " in claim.ours and "E = 0.02" in claim.ours
    brownian = rows[rows.energy > 1].iloc[0]  # steps of variance 0.04 every 0.5: D = 0.04; one series of T = 1e5
    assert brownian.D_gk_lo <= 0.04 <= brownian.D_gk_hi and brownian.D_gk == pytest.approx(0.04, rel=0.3)
    assert green_kubo_claim(rows.assign(D=0.4, D_lo=0.39, D_hi=0.41), (250.0, 2500.0)).verdict == DISAGREES
    assert green_kubo_claim(rows[rows.energy < 1], (250.0, 2500.0)).verdict == NO_DATA
