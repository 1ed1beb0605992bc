"""reproduction.claims.angular_momentum: the drift against the ensemble average of L / I, the vanishing
mean geometric rate, the small-L walk, the drift-dominated raw theta1 and the shape-energy hypothesis; on
constructed cell tables (each criterion can fail) and on a small real run."""
import numpy as np
import pandas as pd

from engine import Parameters, runner
from engine import study as study_mod
from engine.store import Store
from reproduction import report
from reproduction.claims import AGREES, DISAGREES, NO_DATA
from reproduction.claims import angular_momentum as am


def _cells(changes: dict | None = None) -> pd.DataFrame:
    """A cell table as ``am.with_ensemble`` makes it: three energies x L = 0, 0.5, 1, every claim met."""
    rows = []
    for e, a0 in ((0.3, 2.0), (0.7, 1.2), (1.5, 1.0)):
        for L in (0.0, 0.5, 1.0):
            inverse = 0.25
            rows.append({"energy": e, "angular_momentum": L, "n": 12,
                         "alpha": a0 if L == 0 else 2.0, "alpha_lo": (a0 if L == 0 else 2.0) - 0.05,
                         "alpha_hi": (a0 if L == 0 else 2.0) + 0.05, "alpha_sys": 0.01,
                         "alpha_geometric": a0, "alpha_geometric_lo": a0 - 0.05, "alpha_geometric_hi": a0 + 0.05,
                         "alpha_geometric_sys": 0.01, "rotation_rate": L * inverse, "rotation_rate_se": 1e-3,
                         "drift_rate": L * inverse, "drift_rate_se": 1e-3 if L else np.nan,
                         "rotation_rate_geometric": 1e-4, "rotation_rate_geometric_se": 1e-3,
                         "inverse_inertia": inverse, "inverse_inertia_se": 1e-5, "rotational_energy": L**2 / 2 * inverse})
    df = pd.DataFrame(rows)
    for (e, L, col), value in (changes or {}).items():
        df.loc[(df.energy == e) & (df.angular_momentum == L), col] = value
    return df


def test_every_claim_agrees_on_a_table_that_meets_it():
    t = _cells()
    for claim in (am.drift_claim(t), am.geometric_mean_claim(t), am.small_l_claim(t), am.raw_ballistic_claim(t)):
        assert claim.verdict == AGREES, claim
    assert am.shape_energy_claim(t).verdict in (AGREES, DISAGREES)  # judged (E' in range for some cells)


def test_each_criterion_can_fail():
    assert am.drift_claim(_cells({(0.7, 1.0, "drift_rate"): 0.25 * 1.05})).verdict == DISAGREES  # 5%, 12 SE
    assert am.geometric_mean_claim(_cells({(1.5, 0.5, "rotation_rate_geometric"): 0.01})).verdict == DISAGREES
    assert am.small_l_claim(_cells({(0.7, 0.5, "alpha_geometric"): 1.6, (0.7, 0.5, "alpha_geometric_lo"): 1.55,
                                      (0.7, 0.5, "alpha_geometric_hi"): 1.65})).verdict == DISAGREES
    assert am.raw_ballistic_claim(_cells({(1.5, 1.0, "alpha"): 1.2, (1.5, 1.0, "alpha_lo"): 1.1,
                                            (1.5, 1.0, "alpha_hi"): 1.3})).verdict == DISAGREES


def test_the_shape_energy_hypothesis_interpolates_the_L_zero_row():
    """At (1.5, 1) the shape energy is 1.5 - 0.125 = 1.375, where the L = 0 row interpolates to
    1.2 + (1.0 - 1.2) (1.375 - 0.7) / 0.8 = 1.03; 1.0 is within 0.15 + the intervals, 1.6 is not."""
    t = _cells()
    claim = am.shape_energy_claim(t)
    assert "E = 1.5, L = 1: E' = 1.38" in claim.ours and "alpha_0(E') 1.03" in claim.ours
    off = _cells({(1.5, 1.0, "alpha_geometric"): 1.6, (1.5, 1.0, "alpha_geometric_lo"): 1.55,
                    (1.5, 1.0, "alpha_geometric_hi"): 1.65})
    assert am.shape_energy_claim(off).verdict == DISAGREES


def test_no_run_means_no_data():
    empty = report.Runs({})
    assert {c.verdict for c in am.claims(empty)} == {NO_DATA} and am.figures(empty) == []


def test_the_claims_read_a_real_run(tmp_path):
    """A small angular_momentum run (two energies x L = 0, 0.5, T = 2000): the tables feed the claims, and
    the exact ones (the drift is L <1/I>, the geometric mean rate is 0) agree at any T."""
    text = ('[study]\nname = "angular_momentum"\n[initial]\nfamily = "microcanonical"\nstates_per_energy = 6\n'
            'replicas = 2\nseed = 3\n[[initial.grid]]\nparameter = "energy"\nvalues = [0.5, 1.0]\n'
            '[[initial.grid]]\nparameter = "angular_momentum"\nvalues = [0.0, 0.5]\n'
            '[integrate]\ndt = 0.01\nduration = 2000.0\n[observe.msd]\nsegment = 200.0\n[observe.bouts]\n')
    store = Store(tmp_path / "store")
    runner.run(study_mod.parse(study_mod.tomllib.loads(text)), store, progress=False)
    runs = report.select_runs(store, ["angular_momentum"])
    table = am.with_ensemble(am.cells(runs.latest("angular_momentum").table("summary")), Parameters(), 20_000)
    assert len(table) == 4 and (table.n == 6).all()
    assert am.drift_claim(table).verdict == AGREES
    assert am.geometric_mean_claim(table).verdict == AGREES
    assert len(am.figures(runs)) == 3
