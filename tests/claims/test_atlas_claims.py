"""reproduction.claims.atlas: the energy controls alpha, outliers in islands, a ballistic random state
near E = 0.7 and how tightly E predicts alpha."""
import numpy as np
import pandas as pd

from engine import atlas
from reproduction.claims import AGREES, DISAGREES, NO_DATA
from reproduction.claims import atlas as claims

from .synthetic import atlas_summary

DURATION = 1e5


def test_atlas_claims_find_the_islands_and_the_energy_dependence():
    counts = {0.5: {"Levy-like": 40, "ballistic": 8, "unresolved": 5}, 1.0: {"diffusive": 40, "ballistic": 6},
              0.2: {"ballistic": 30}}
    table = atlas.classified(atlas_summary(counts), DURATION)
    energy, islands = claims.atlas_claims(table, "test")
    # the 5 chaotic Levy walks whose interval reaches into the Levy band are not outliers
    assert islands.verdict == AGREES and "14 of 14 resolved" in islands.ours and "0 of the 5 unresolved" in islands.ours
    assert energy.verdict == AGREES  # the classes are set by the energy but for 19 of 139
    chaotic = atlas.classified(atlas_summary(counts, lam_regular=0.05), DURATION)
    assert claims.atlas_claims(chaotic)[1].verdict == DISAGREES
    few = atlas.classified(atlas_summary({0.5: {"Levy-like": 40, "ballistic": 2}, 1.0: {"diffusive": 40}}), DURATION)
    assert claims.atlas_claims(few)[1].verdict == NO_DATA
    mixed = atlas.classified(atlas_summary({e: {"Levy-like": 20, "ballistic": 20} for e in (0.4, 0.5, 0.6)}), DURATION)
    assert claims.atlas_claims(mixed)[0].verdict == DISAGREES  # alpha varies as much within energies as across


def test_random_island_claims_find_an_island_and_measure_the_spread(rng):
    n = 200
    table = pd.DataFrame({"shell_energy": np.repeat([0.5, 0.7], n), "alpha": np.r_[1.6 + 0.05 * rng.standard_normal(n),
                                                                                    1.1 + 0.05 * rng.standard_normal(n)],
                          "regime": "Levy-like", "resolved": False, "regular": False})
    island = table.index[-1]
    table.loc[island, ["alpha", "regime", "resolved", "regular"]] = [1.99, "ballistic", True, True]
    found, spread = claims.random_island_claims(table)
    # 1 of 200: share 0.005, 95% upper bound 0.0275; P(>= 1 of 3) <= 1 - (1 - 0.0275)^3 = 0.080 >= 0.05
    assert found.verdict == AGREES and "1 of 200" in found.ours and "0.0275" in found.ours and spread.verdict == AGREES
    wide = table.assign(alpha=np.r_[1.6 + 0.3 * rng.standard_normal(n), table.alpha[n:]])  # E = 0.5 spread out
    assert claims.random_island_claims(wide)[1].verdict == DISAGREES
    # none in 200: upper bound 0.0183, P(>= 1 of 3) <= 0.054: still plausible; none in 400 is not (0.027)
    assert claims.random_island_claims(table.assign(resolved=False))[0].verdict == AGREES
    bigger = pd.concat([table, table[table.shell_energy == 0.7]], ignore_index=True).assign(resolved=False)
    none = claims.random_island_claims(bigger)[0]
    assert none.verdict == DISAGREES and "0 of 400" in none.ours
    assert [c.verdict for c in claims.random_island_claims(pd.DataFrame())] == [NO_DATA, NO_DATA]
