"""reproduction.claims.alpha_energy: the regimes, their onsets, the D(E) slope and zeta(q) at alpha = 1,
on synthetic summaries with known answers."""
import re

import numpy as np
import pandas as pd
import pytest

from reproduction.claims import AGREES, DISAGREES, NO_DATA
from reproduction.claims import alpha_energy as ae

from .synthetic import paper_profile, synthetic_summary


def test_regimes_agree_on_the_paper_profile_and_disagree_otherwise():
    good = ae.regime_claims(synthetic_summary(paper_profile))
    assert [c.verdict for c in good] == [AGREES] * 5
    flat = ae.regime_claims(synthetic_summary(lambda e: 1.5))
    assert flat[0].verdict == DISAGREES and flat[2].verdict == DISAGREES  # not ~2 below, not ~1 above


def test_non_rotating_orbits_are_their_own_class():
    """Librating orbits (alpha ~ 0.1, never half a turn) added at every energy below 0.7 neither pull the
    ballistic median down nor move the onsets; they are counted apart.  The same alpha with a large
    rms turning angle is rotation, and does pull the onset."""
    summary = synthetic_summary(paper_profile)
    still = summary[summary.energy < 0.7].assign(alpha=0.1, alpha_lo=0.05, alpha_hi=0.15, rms_turn=0.5, D=np.nan)
    claims = ae.regime_claims(pd.concat([summary, still, still], ignore_index=True))
    assert [c.verdict for c in claims] == [AGREES] * 5
    assert f"{2 * (still.energy < 0.35).sum()} non-rotating apart" in claims[0].ours
    turning = pd.concat([summary, still.assign(rms_turn=50.0), still.assign(rms_turn=50.0)], ignore_index=True)
    assert ae.boundary_claims(turning)[0].verdict == DISAGREES


def test_boundaries_are_read_where_the_median_crosses():
    summary = synthetic_summary(lambda e: 1.95 if e < 0.55 else (1.5 if e < 1.0 else 1.0))
    low, high = ae.boundary_claims(summary)
    spacing = 1.45 / 29
    assert float(re.search(r"E = ([\d.]+)", low.ours).group(1)) == pytest.approx(0.55, abs=spacing)
    assert low.verdict == DISAGREES and high.verdict == DISAGREES  # 0.55 and 1.0 are > 0.1 off


def test_d_slope_recovers_a_known_slope_and_shows_its_range_dependence():
    claim = ae.d_slope_claim(synthetic_summary(paper_profile))
    assert claim.verdict == AGREES and "0.9-1.5:" in claim.ours and "1.1-1.5:" in claim.ours
    steeper = ae.d_slope_claim(synthetic_summary(paper_profile, d_of_e=lambda e: 0.5 * e))
    slope = float(re.search(r"slope ([\d.]+)", steeper.ours).group(1))
    assert steeper.verdict == DISAGREES and slope == pytest.approx(0.5, abs=0.02)
    # a curved D(E): the slope depends on the range, and the range systematic says so
    curved = ae.d_slope_claim(synthetic_summary(paper_profile, d_of_e=lambda e: 0.3 * (e - 0.5) ** 2))
    assert float(re.search(r"range systematic ([\d.]+)", curved.ours).group(1)) > 0.05


def test_line_slope_is_exact_on_a_line():
    x = np.linspace(0, 1, 10)
    slope, lo, hi = ae.line_slope(x, 0.2 + 0.32 * x)
    assert slope == pytest.approx(0.32, abs=1e-12) and lo == pytest.approx(0.32) and hi == pytest.approx(0.32)


def test_diffusive_moments_claim_reads_the_bilinear_slopes():
    rows = pd.DataFrame({"energy_target": [0.9] * 3 + [1.3] * 3, "alpha": [1.0, 1.02, 0.97, 1.0, 1.05, 0.99]})
    rows["energy"] = rows.energy_target
    anomalous = rows.assign(zeta_slope_low=0.5, zeta_slope_high=0.8, zeta_q_c=2.5, zeta_6=3.9)
    assert ae.diffusive_moments_claim(anomalous).verdict == AGREES
    walk = anomalous.assign(zeta_slope_high=0.52, zeta_6=3.05)  # zeta = q/2: an uncorrelated walk
    assert ae.diffusive_moments_claim(walk).verdict == DISAGREES
    ballistic = anomalous.assign(alpha=1.5)  # no diffusive group
    assert ae.diffusive_moments_claim(ballistic).verdict == DISAGREES
    assert ae.diffusive_moments_claim(pd.DataFrame()).verdict == NO_DATA
    one_family = anomalous.iloc[[0, 3]]  # one group per energy: too few to judge, its slopes shown
    claim = ae.diffusive_moments_claim(one_family)
    assert claim.verdict == NO_DATA and "too few to judge (high-q slope 0.80" in claim.ours


def test_zeta_figure_draws_each_group_beside_the_walk_and_ballistic_lines():
    summary = pd.DataFrame({"group": [0, 1], "energy": [0.9, 1.3], "alpha": [1.0, 1.0], "zeta_1": [0.5, 0.55],
                            "zeta_2": [1.0, 1.05], "zeta_4": [2.4, 2.6]})
    fig = ae.zeta_groups_figure(summary)
    assert len(fig.data) == 4 and list(fig.data[0].x) == [1.0, 2.0, 4.0]
    assert ae.zeta_groups_figure(pd.DataFrame()).layout.annotations[0].text


def test_onsets_are_judged_on_the_earliest_family_and_a_low_quantile():
    """"Begins" is the first departure: one family leaving ballistic motion at 0.35 is the onset, though
    the pooled median (half the initial conditions) leaves only at 0.6."""
    early = synthetic_summary(paper_profile).assign(run="early")
    late = synthetic_summary(lambda e: 1.95 if e < 0.6 else (1.5 if e < 0.7 else 1.0), seed=1).assign(run="late")
    later = late.assign(run="later")
    low, high = ae.boundary_claims(pd.concat([early, late, later], ignore_index=True))
    assert low.verdict == AGREES and "earliest family (early)" in low.ours
    assert re.search(r"pooled median from E = 0\.6", low.ours)  # shown beside, not judged
    assert high.verdict == AGREES
    # a single family: the 16% quantile must leave too; an energy-wide late exit disagrees
    assert ae.boundary_claims(late)[0].verdict == DISAGREES
    # an onset exactly 0.1 from the paper's (0.45 - 0.35, a grid point) is within 0.1 despite the floats
    edge = synthetic_summary(lambda e: 1.95 if e < 0.44 else (1.5 if e < 0.7 else 1.0)).assign(run="edge")
    assert "from E = 0.45" in ae.boundary_claims(edge)[0].ours and ae.boundary_claims(edge)[0].verdict == AGREES


def test_d_slope_states_the_reading_without_the_factor_two():
    claim = ae.d_slope_claim(synthetic_summary(paper_profile))
    slope = float(re.search(r"slope ([\d.]+)", claim.ours).group(1))
    doubled = float(re.search(r"without the factor 2 \(sigma\^2 = D t\) the slope would be ([\d.]+)", claim.ours).group(1))
    assert doubled == pytest.approx(2 * slope, rel=1e-2)


def test_levy_kink_and_the_moments_note_name_where_zeta_should_bend():
    assert ae.levy_kink(1.5) == pytest.approx(1.5) and ae.levy_kink(3.0) == pytest.approx(4.0)
    assert np.isnan(ae.levy_kink(0.9))
    rows = pd.DataFrame({"energy_target": [0.9] * 2 + [1.3] * 2, "alpha": 1.0, "zeta_slope_low": 0.5,
                         "zeta_slope_high": 0.8, "zeta_q_c": 3.0, "zeta_6": 3.5, "zeta_10": 6.0, "nu_t_min": 300.0})
    rows["energy"] = rows.energy_target
    inside = ae.diffusive_moments_claim(rows.assign(nu=3.0)).ours
    assert "kink at q_c = 4.00, inside the measured range (q <= 10)" in inside
    beyond = ae.diffusive_moments_claim(rows.assign(nu=7.0)).ours
    assert "q_c = 12.00, beyond the measured range" in beyond
    assert "no bout exponents" in ae.diffusive_moments_claim(rows).ours


def test_high_energy_regime_claim_names_the_energies_that_leave_diffusion():
    e = np.repeat([0.7, 1.0, 2.0, 4.0, 10.0], 6)
    alpha = np.where(e == 4.0, 1.45, 1.0) + 0.01 * np.sin(np.arange(e.size))
    summary = pd.DataFrame({"energy": e, "energy_target": e, "alpha": alpha, "alpha_lo": alpha - 0.03,
                            "alpha_hi": alpha + 0.03, "alpha_sys": 0.02, "rms_turn": 10.0, "D": 0.1 * e})
    claim = ae.high_energy_regime_claim(summary)
    assert claim.verdict == DISAGREES and "leaves [0.9, 1.1] at E = 4;" in claim.ours
    assert ae.high_energy_regime_claim(summary.assign(alpha=1.0, alpha_lo=0.97, alpha_hi=1.03)).verdict == AGREES
    assert ae.high_energy_regime_claim(pd.DataFrame()).verdict == NO_DATA
