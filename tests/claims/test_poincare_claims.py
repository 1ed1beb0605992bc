"""reproduction.claims.poincare: regular against chaotic sections, and the caption's sticking, release
and trapping."""
import numpy as np
import pandas as pd

from reproduction.claims import AGREES, DISAGREES
from reproduction.claims import poincare

from .test_low_energy_claims import fixed_point_inputs


def test_section_order_claim_keeps_one_sense_at_low_energy(rng):
    """The low-energy trajectories on the steady-rotation fixed points keep one rotation sense; at E = 1 they
    wander over both halves."""
    _, points, g = fixed_point_inputs(rng)
    chaotic = pd.DataFrame({"trajectory": 1000 + np.repeat(np.arange(10), 20), "energy": 1.0,
                            "psi1": rng.uniform(0, 2 * np.pi, 200), "J1_over_J2": 0.5})
    rotating = points[points.group.isin([g[(1.0, round(np.pi / 2, 6))], g[(1.0, round(3 * np.pi / 2, 6))]])]
    assert poincare.section_order_claim(pd.concat([rotating, chaotic])).verdict == AGREES
    assert poincare.section_order_claim(chaotic.assign(energy=0.001)).verdict == DISAGREES


def test_section_feature_claims_count_sticking_release_and_trapping(rng):
    def crossings(energy, traj, x, psi):
        return pd.DataFrame({"energy": energy, "trajectory": traj, "J1_over_J2": x, "psi1": psi})

    n = 200
    sea = lambda e, k: crossings(e, k, rng.random(n), 2 * np.pi * rng.random(n))  # noqa: E731
    stuck = crossings(0.0075, 99, 0.05 * rng.random(n), 2 * np.pi * rng.random(n))
    trapped = crossings(0.5605, 98, 0.25 + 0.05 * rng.standard_normal(n), np.pi + 0.2 * rng.standard_normal(n))
    points = pd.concat([sea(0.0075, 0), stuck, sea(0.2193, 1), sea(0.2193, 2), sea(0.5605, 3), trapped])
    verdicts = [c.verdict for c in poincare.section_feature_claims(points)]
    assert verdicts == [AGREES, AGREES, AGREES]
    released = points[points.trajectory != 99]
    assert [c.verdict for c in poincare.section_feature_claims(released)][0] == DISAGREES  # nothing sticks at 0.0075
    sticky = pd.concat([points, stuck.assign(energy=0.2193)])
    assert [c.verdict for c in poincare.section_feature_claims(sticky)][1] == DISAGREES  # still trapped at 0.2193
    assert [c.verdict for c in poincare.section_feature_claims(points[points.trajectory != 98])][2] == DISAGREES
