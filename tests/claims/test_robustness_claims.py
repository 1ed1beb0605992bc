"""reproduction.claims.robustness: alpha, nu, the spectra and the bout speeds against dt, integrator and
precision."""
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
