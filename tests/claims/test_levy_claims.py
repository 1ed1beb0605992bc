"""reproduction.claims.levy: alpha = 3 - nu near the loss of integrability, and its departure."""
import numpy as np
import pandas as pd

from reproduction.claims import AGREES, DISAGREES, NO_DATA
from reproduction.claims import levy


def test_levy_claim_on_the_papers_picture_and_on_an_exact_relation():
    """The paper's picture: alpha = 3 - nu near E = 0.4, departing as E (and nu) grow: both claims agree.
    A relation that gets better with energy does not depart, so the second claim disagrees."""
    e = np.linspace(0.4, 0.66, 20)
    nu = 1.1 + 0.8 * (e - 0.4)
    summary = pd.DataFrame({"energy": e, "nu": nu, "alpha": 3 - nu - 1.0 * (e - 0.4)})
    near, trend = levy.levy_claim(summary)
    assert near.verdict == AGREES and trend.verdict == AGREES
    converging = summary.assign(alpha=3 - nu - 0.5 * (0.66 - e))
    assert levy.levy_claim(converging)[1].verdict == DISAGREES
    assert levy.levy_claim(summary.assign(alpha=1.5))[0].verdict == DISAGREES
    # tails whose power law is ruled out (goodness-of-fit p < 0.1) do not enter the relation
    ruled_out = summary.assign(nu_gof_p=np.where(summary.energy < 0.5, 0.01, 0.5), nu_t_min=50.0)
    near = levy.levy_claim(ruled_out)[0]
    assert near.verdict == NO_DATA and f"{int((summary.energy < 0.5).sum())} ruled out" in near.ours


def test_trend_half_needs_significant_correlations(rng):
    """Four points that rise by chance are no trend: Spearman's p must be below 0.05."""
    e = np.array([0.4, 0.45, 0.5, 0.55])
    few = pd.DataFrame({"energy": e, "nu": [1.2, 1.5, 1.3, 1.6], "alpha": [1.75, 1.4, 1.55, 1.1]})
    trend = levy.levy_claim(few)[1]
    assert trend.verdict == DISAGREES and "p = " in trend.ours
    e = np.linspace(0.4, 0.66, 20)
    noisy = pd.DataFrame({"energy": e, "nu": 1.5 + 0.2 * rng.standard_normal(20), "alpha": 1.6 + 0.05 * rng.standard_normal(20)})
    assert levy.levy_claim(noisy)[1].verdict == DISAGREES  # nu does not grow with E


def test_cutoff_sensitivity_reads_the_scan_at_half_and_twice_the_cutoff():
    summary = pd.DataFrame({"group": [0], "energy": [0.45], "nu": [1.5], "alpha": [1.6], "nu_t_min": [400.0]})
    edges = np.array([100.0, 200.0, 400.0, 800.0, 1600.0])
    bouts = pd.DataFrame({"group": 0, "t_lo": edges, "nu_above": [1.2, 1.4, 1.5, 1.7, 1.9]})
    moved = levy.cutoff_sensitivity(summary, bouts)
    assert moved["nu_at_0.5"].iloc[0] == 1.4 and moved["nu_at_2"].iloc[0] == 1.7
    near = levy.levy_claim(summary, bouts=bouts)[0]
    assert "cutoff x0.5: 1.4, x2: 1.7" in near.ours


def diagnosis_rows(alpha_series, alpha_one_speed, alpha_shuffled=None, n=6):
    rows = [dict(energy=0.45, nu=1.5, nu_kernel=1.5, alpha_kernel=alpha_series, n_bouts=1000, beta=0.0, beta_tail=0.3,
                 rho_length=0.3, alpha_series=alpha_series, alpha_skeleton=alpha_series,
                 alpha_shuffled=alpha_series if alpha_shuffled is None else alpha_shuffled,
                 alpha_renewal=alpha_series, alpha_one_speed=alpha_one_speed, levy=1.5, levy_speed=2.0)] * n
    return pd.DataFrame(rows)


def test_bout_claims_decide_between_the_renewal_walk_and_its_assumptions():
    renewal = levy.bout_claims(diagnosis_rows(1.55, 1.52))[0]
    assert renewal.verdict == AGREES and "neither the correlation nor the speed coupling" in renewal.ours
    speed = levy.bout_claims(diagnosis_rows(1.75, 1.58))[0]
    assert speed.verdict == DISAGREES and "the speed growing with the bout's duration" in speed.ours
    both = levy.bout_claims(diagnosis_rows(1.75, 1.58, alpha_shuffled=1.9))[0]
    assert "the correlation of successive bouts, the speed" in both.ours
    assert levy.bout_claims(pd.DataFrame())[0].verdict == NO_DATA
    assert levy.bout_claims(diagnosis_rows(1.75, 1.58).assign(nu=2.5))[0].verdict == NO_DATA  # outside (1, 2)
