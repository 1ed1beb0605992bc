"""reproduction.claims.poincare: regular against chaotic sections, and the caption's sticking, release
and trapping."""
import numpy as np
import pandas as pd
import pytest

from reproduction.claims import AGREES, DISAGREES, NO_DATA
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


def test_section_feature_claims_count_sticking_and_release(rng):
    def crossings(energy, traj, x, psi):
        return pd.DataFrame({"energy": energy, "trajectory": traj, "J1_over_J2": x, "psi1": psi})

    n = 200
    sea = lambda e, k: crossings(e, k, rng.random(n), 2 * np.pi * rng.random(n))  # noqa: E731
    stuck = crossings(0.0075, 99, 0.05 * rng.random(n), 2 * np.pi * rng.random(n))
    points = pd.concat([sea(0.0075, 0), stuck, sea(0.2193, 1), sea(0.2193, 2)])
    verdicts = [c.verdict for c in poincare.section_feature_claims(points)]
    assert verdicts == [AGREES, AGREES]
    released = points[points.trajectory != 99]
    assert [c.verdict for c in poincare.section_feature_claims(released)][0] == DISAGREES  # nothing sticks at 0.0075
    sticky = pd.concat([points, stuck.assign(energy=0.2193)])
    assert [c.verdict for c in poincare.section_feature_claims(sticky)][1] == DISAGREES  # still trapped at 0.2193


def seeded_crossings(rng, trapped_until: float, n: int = 400):
    """A paper_poincare_trapping-like run: seed 0 on the fixed point stays in the box until
    ``trapped_until`` then joins the sea, seed 1 in the box leaves at once, seeds 2-3 outside in the sea."""
    seeds = pd.DataFrame({"group": [0, 1, 2, 3], "J1_over_J2": [0.25, 0.3, 0.6, 0.8], "psi1": [np.pi, np.pi + 0.15, np.pi, 1.0]})
    time = np.arange(n) * 3.6
    rows = []
    for g in range(4):
        inside = (time < trapped_until) if g == 0 else np.zeros(n, bool)
        x = np.where(inside, 0.25 + 0.02 * rng.standard_normal(n), rng.random(n))
        psi = np.where(inside, np.pi + 0.1 * rng.standard_normal(n), 2 * np.pi * rng.random(n))
        rows.append(pd.DataFrame({"trajectory": g, "group": g, "time": time, "J1_over_J2": x, "psi1": psi}))
    return pd.concat(rows, ignore_index=True), seeds


def test_trapping_claim_measures_residence_of_seeds_on_the_fixed_point(rng):
    points, seeds = seeded_crossings(rng, trapped_until=np.inf)
    table = poincare.trap_residence(points, seeds)
    assert table.seed_in_box.tolist() == [True, True, False, False]
    assert table.share[0] == 1.0 and table.first_exit[0] > table.duration[0]  # never leaves
    claim = poincare.trapping_claim([("run", 0.5, table)])
    assert claim.verdict == AGREES and "never leaves" in claim.ours
    points, seeds = seeded_crossings(rng, trapped_until=500.0)  # sticky for 500 of 1440: not trapped
    table = poincare.trap_residence(points, seeds)
    assert table.first_exit[0] == pytest.approx(500.4)  # the first crossing at or after t = 500
    claim = poincare.trapping_claim([("run", 0.5, table)])
    assert claim.verdict == DISAGREES and "leaves at t = 500" in claim.ours
    assert poincare.trapping_claim([]).verdict == NO_DATA
