"""reproduction.claims.msd_example: alpha = 1.85 with the window systematic, the Levy-walk zeta(q), and
the moments figure."""
import numpy as np
import pandas as pd

from reproduction.claims import AGREES, DISAGREES
from reproduction.claims import msd_example


def test_msd_example_uses_the_window_systematic_and_the_levy_zeta_shape():
    row = {"alpha": 1.80, "alpha_lo": 1.79, "alpha_hi": 1.81, "alpha_shorter": 1.76, "alpha_longer": 1.86,
           "alpha_sys": 0.05, "alpha_ci_collapsed": False, "nu": 1.25,
           "zeta_slope_low": 0.80, "zeta_slope_high": 0.98, "zeta_q_c": 1.4}
    alpha, shape = msd_example.msd_example_claims(pd.DataFrame([row]))
    assert alpha.verdict == AGREES and shape.verdict == AGREES  # 1.85 within 1.79-0.05 .. 1.81+0.05
    alpha, _ = msd_example.msd_example_claims(pd.DataFrame([{**row, "alpha_sys": 0.0}]))
    assert alpha.verdict == DISAGREES
    _, straight = msd_example.msd_example_claims(pd.DataFrame([{**row, "zeta_slope_low": 0.95}]))
    assert straight.verdict == DISAGREES  # no kink
    # the shape is judged with the nu alpha implies (3 - 1.80 = 1.2: slope 1/1.2 below q = 1.2), not the tail's
    _, other_tail = msd_example.msd_example_claims(pd.DataFrame([{**row, "nu": 1.9}]))
    assert other_tail.verdict == AGREES and "tail's own nu = 1.9" in other_tail.ours
    _, wrong_low = msd_example.msd_example_claims(pd.DataFrame([{**row, "zeta_slope_low": 0.6}]))
    assert wrong_low.verdict == DISAGREES  # 0.6 is not 1/1.2


def test_moments_figure_normalises_each_moment_at_the_first_lag():
    lags = np.array([10.0, 100.0, 1000.0])
    msd = pd.DataFrame({"group": 0, "estimator": "segments", "lag": lags, "S_1": lags ** 0.9, "S_2": 3 * lags ** 1.8})
    fig = msd_example.moments_figure(pd.concat([msd, msd.assign(estimator="multitau", S_2=0.0)]))
    assert [t.name for t in fig.data] == ["q = 1", "q = 2"]  # sorted by q, the segment estimator only
    np.testing.assert_allclose(fig.data[1].y, (lags / 10) ** 1.8)
    assert msd_example.moments_figure(pd.DataFrame()).layout.annotations[0].text
