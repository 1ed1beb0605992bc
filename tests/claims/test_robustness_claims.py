"""reproduction.claims.robustness: alpha, nu, the spectra and the bout speeds against dt, integrator and
precision."""
import numpy as np
import pandas as pd
import pytest

from reproduction.claims import AGREES, DISAGREES, NO_DATA
from reproduction.claims import robustness
from reproduction.claims.features import replica_features

from .synthetic import kept_series, manifest


def test_robustness_claim_needs_overlapping_intervals_or_a_tiny_difference():
    base = pd.DataFrame({"group": [0, 1], "alpha": [1.9, 1.0], "alpha_lo": [1.85, 0.95], "alpha_hi": [1.95, 1.05]})
    ref = ("s/ref", manifest(integrator="euler", dt=0.01, precision="f64"), base)
    same = ("s/v", manifest(integrator="verlet", dt=0.01, precision="f64"), base.assign(alpha=base.alpha + 0.04))
    off = ("s/w", manifest(integrator="euler", dt=0.005, precision="f64"), base + [0, 0.3, 0.3, 0.3])
    assert robustness.robustness_claim([ref, same]).verdict == AGREES
    assert robustness.robustness_claim([ref, same, off]).verdict == DISAGREES
    assert robustness.robustness_claim([same]).verdict == NO_DATA
    # a regular orbit: replicas identical, zero-width intervals; 0.01 apart is agreement, 0.05 is not
    point = pd.DataFrame({"group": [0], "alpha": [1.96], "alpha_lo": [1.96], "alpha_hi": [1.96]})
    ref_point = ("s/r", manifest(integrator="euler", dt=0.01, precision="f64"), point)
    for shift, verdict in ((0.01, AGREES), (0.05, DISAGREES)):
        variant = ("s/f", manifest(integrator="euler", dt=0.01, precision="f32"), point + [0, shift, shift, shift])
        assert robustness.robustness_claim([ref_point, variant]).verdict == verdict


def test_nu_robustness_claim_compares_the_tails():
    base = pd.DataFrame({"group": [0, 1, 2, 3], "energy": [0.2, 0.5, 0.9, 1.3], "nu": [1.4, 1.6, 1.9, 2.5],
                         "nu_lo": [1.3, 1.5, 1.8, 2.3], "nu_hi": [1.5, 1.7, 2.0, 2.7], "n_bouts_tail": [60, 80, 200, 400]})
    ref = ("s/ref", manifest(integrator="euler", dt=0.01, precision="f64"), base)
    same = ("s/v", manifest(integrator="verlet", dt=0.01, precision="f64"), base.assign(nu=base.nu + 0.05))
    off = ("s/w", manifest(integrator="euler", dt=0.005, precision="f64"),
           base.assign(nu=base.nu + 0.5, nu_lo=base.nu_lo + 0.5, nu_hi=base.nu_hi + 0.5))
    assert robustness.nu_robustness_claim([ref, same]).verdict == AGREES
    assert robustness.nu_robustness_claim([ref, same, off]).verdict == DISAGREES
    few = base.assign(n_bouts_tail=[60, 10, 10, 10])  # one group with a tail: fewer than 3 compared
    assert robustness.nu_robustness_claim([("s/r", ref[1], few), same]).verdict == DISAGREES
    assert robustness.nu_robustness_claim([same]).verdict == NO_DATA


def test_nu_robustness_is_judged_above_a_common_cutoff():
    """A curved tail: nu rises with the cutoff (1.5 at 300, 1.8 at 800).  Two runs of the same PDF whose
    KS choices land at 300 and 800 disagree at their own cutoffs, and agree above the reference's; a
    variant whose PDF differs still disagrees there."""
    edges = np.array([100.0, 300.0, 500.0, 800.0])

    def scan(nu_at_edges, n=(4000, 3000, 1500, 600)):
        return pd.DataFrame({"group": 1, "t_lo": edges, "nu_above": nu_at_edges, "nu_above_err": 0.03,
                             "n_above": list(n)})

    curved = [1.4, 1.5, 1.6, 1.8]
    summary = pd.DataFrame({"group": [1, 2, 3], "energy": [0.5, 0.9, 1.3], "nu": [1.5, 7.0, 7.0],
                            "nu_lo": [1.45, 6.5, 6.5], "nu_hi": [1.55, 7.5, 7.5], "nu_t_min": [300.0, 150.0, 120.0],
                            "n_bouts_tail": [3000, 200, 400]})
    other_groups = pd.concat([scan([7.0] * 4).assign(group=g, t_lo=edges / 2) for g in (2, 3)])
    ref = ("s/ref", manifest(integrator="euler", dt=0.01, precision="f64"), summary)
    own_elsewhere = summary.assign(nu=[1.8, 7.0, 7.0], nu_lo=[1.74, 6.5, 6.5], nu_hi=[1.86, 7.5, 7.5],
                                   nu_t_min=[800.0, 150.0, 120.0])
    f32 = ("s/f32", manifest(integrator="euler", dt=0.01, precision="f32"), own_elsewhere)
    bouts = {"s/ref": pd.concat([scan(curved), other_groups]), "s/f32": pd.concat([scan(curved), other_groups])}
    assert robustness.nu_robustness_claim([ref, f32]).verdict == DISAGREES  # the first criterion: own cutoffs
    common = robustness.nu_robustness_claim([ref, f32], bouts)
    assert common.verdict == AGREES and "3/3 agree above the reference's cutoff" in common.ours
    assert "2/3 agree at their own cutoffs" in common.ours  # the first criterion's reading, shown beside
    bouts["s/f32"] = pd.concat([scan([1.7, 1.8, 1.9, 2.1]), other_groups])  # a different PDF
    assert robustness.nu_robustness_claim([ref, f32], bouts).verdict == DISAGREES
    pairs = robustness.common_cutoff_pairs(summary, bouts["s/ref"], bouts["s/f32"])
    assert list(pairs.nu_a) == [1.5, 7.0, 7.0] and list(pairs.nu_b) == [1.8, 7.0, 7.0]


def test_feature_robustness_claims_compare_replica_means():
    def run(name, w, speed, replicas=4, **settings):
        return name, manifest(**settings), replica_features(kept_series(w, speed, replicas), 10.0)

    ref = run("s/ref", 1.2247, 0.3, integrator="euler", dt=0.01, precision="f64")
    same = run("s/v", 1.23, 0.305, integrator="verlet", dt=0.01, precision="f64")
    off = run("s/w", 1.4, 0.3, integrator="euler", dt=0.005, precision="f64")
    fast = run("s/f", 1.2247, 0.4, integrator="yoshida4", dt=0.01, precision="f64")
    features = ref[2]
    assert list(features.n) == [4, 4] and features.peak[0] == pytest.approx(1.2247, rel=0.01)
    assert features.speed_lo[1] < features.speed[1] < features.speed_hi[1]  # the replicas' 1% steps: an interval
    assert [c.verdict for c in robustness.feature_robustness_claims([ref, same])] == [AGREES, AGREES]
    assert robustness.feature_robustness_claims([ref, same, off])[0].verdict == DISAGREES  # a 14% peak shift
    assert robustness.feature_robustness_claims([ref, fast])[1].verdict == DISAGREES  # 33% faster bouts
    one = run("s/v", 1.23, 0.3, replicas=1, integrator="verlet", dt=0.01, precision="f64")
    assert [c.verdict for c in robustness.feature_robustness_claims([ref, one])] == [NO_DATA, NO_DATA]
    assert [c.verdict for c in robustness.feature_robustness_claims([same])] == [NO_DATA, NO_DATA]
