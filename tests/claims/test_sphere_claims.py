"""reproduction.claims.sphere: diffusion of the chaotic swimmer, the two hypotheses on regular strokes,
the (L / R)^2 stroke and (L / R)^4 coefficient laws and the flat limit of the orientation; on constructed
pooled tables (each criterion can fail) and on a small real run."""
import numpy as np
import pandas as pd

from engine import runner
from engine import study as study_mod
from engine.store import Store
from reproduction import report
from reproduction.claims import AGREES, DISAGREES, NO_DATA
from reproduction.claims import sphere as sp

ENERGIES = (0.2, 0.4, 0.8, 1.2)


def _pooled(radius, swim: bool, changes=None) -> pd.DataFrame:
    """engine.pooling rows for one radius: the swim bounded at E <= 0.4 and diffusive above, its stroke
    and coefficient scaling as (L/R)^2 and (L/R)^4; the orientation's alpha the plane's (radius None)."""
    rng = np.random.default_rng(radius or 0)
    rows = []
    for e in ENERGIES:
        if swim:
            alpha = 0.0 if e <= sp.REGULAR_TO else 1.0
            scale = (2.0 / radius) ** 4
            d, first = 1e-3 * e * scale, 1e-2 * scale
        else:
            alpha, d, first = (2.0 if e <= sp.REGULAR_TO else 1.0), 0.1, 1.0
        rows.append({"energy": e, "n": 48, "alpha": alpha, "alpha_lo": alpha - 0.05, "alpha_hi": alpha + 0.05,
                     "alpha_sys": 0.02, "D_window": d, "msd_first": first, "msd_last": 2 * d * 1e3,
                     "D_boot": d * rng.lognormal(0, 0.05, 200), "msd_first_boot": first * rng.lognormal(0, 0.05, 200)})
    df = pd.DataFrame(rows)
    for (e, col), value in (changes or {}).items():
        df.loc[np.isclose(df.energy, e), col] = value
    return df


def _found(swim_changes=None, orientation_changes=None):
    found = {r: (_pooled(r, True, (swim_changes or {}).get(r)), _pooled(r, False, (orientation_changes or {}).get(r)),
                 f"sphere_swim_R{r}/x") for r in sp.RADII}
    found["plane"] = (None, _pooled(None, False), "sphere_swim_plane/x")
    return found


def test_every_claim_but_the_ballistic_one_agrees_on_tables_that_meet_them():
    found = _found()
    for claim in (sp.diffusion_claim(found), sp.bounded_claim(found), sp.stroke_claim(found),
                  sp.coefficient_claim(found), sp.orientation_claim(found)):
        assert claim.verdict == AGREES, claim
    assert sp.ballistic_claim(found).verdict == DISAGREES  # hypotheses 2 and 3 exclude each other


def test_each_criterion_can_fail():
    assert sp.diffusion_claim(_found({5: {(1.2, "alpha_lo"): 1.3, (1.2, "alpha_hi"): 1.4, (1.2, "alpha"): 1.35}})
                              ).verdict == DISAGREES
    saturated = {r: {(e, "msd_last"): 0.2 * r**2 * sp.SATURATION for e in (0.8, 1.2)} for r in sp.RADII}
    assert sp.diffusion_claim(_found(saturated)).verdict == NO_DATA  # saturated cells are not judged
    off = {5: {(1.2, "alpha_lo"): 1.3, (1.2, "alpha_hi"): 1.4, (1.2, "alpha"): 1.35, (1.2, "msd_last"): 0.2 * 25 * sp.SATURATION}}
    assert sp.diffusion_claim(_found(off)).verdict == AGREES  # the one bad cell is saturated: not judged
    ballistic = {r: {(e, c): v for e in (0.2, 0.4) for c, v in (("alpha", 2.0), ("alpha_lo", 1.9), ("alpha_hi", 2.05))}
                 for r in sp.RADII}
    assert sp.ballistic_claim(_found(ballistic)).verdict == AGREES
    assert sp.bounded_claim(_found(ballistic)).verdict == DISAGREES
    found = _found()
    for r in sp.RADII:  # the stroke independent of R: slope 0, not 2
        found[r][0].loc[np.isclose(found[r][0].energy, 0.2), "msd_first"] = 1e-4
        found[r][0].at[found[r][0].index[np.isclose(found[r][0].energy, 0.2)][0], "msd_first_boot"] = \
            1e-4 * np.random.default_rng(r).lognormal(0, 0.05, 200)
    assert sp.stroke_claim(found).verdict == DISAGREES
    found = _found()
    for r in sp.RADII:  # D as (L/R)^2: slope 2, not 4
        rows = found[r][0].energy >= sp.CHAOTIC_FROM
        found[r][0].loc[rows, "D_window"] = found[r][0].loc[rows, "D_window"] * (r / 2.0) ** 2
        for i in found[r][0].index[rows]:
            found[r][0].at[i, "D_boot"] = found[r][0].at[i, "D_boot"] * (r / 2.0) ** 2
    assert sp.coefficient_claim(found).verdict == DISAGREES
    apart = {20: {(0.8, "alpha"): 1.6, (0.8, "alpha_lo"): 1.55, (0.8, "alpha_hi"): 1.65}}
    assert sp.orientation_claim(_found(orientation_changes=apart)).verdict == DISAGREES


def test_no_run_means_no_data():
    empty = report.Runs({})
    assert {c.verdict for c in sp.claims(empty)} == {NO_DATA} and sp.figures(empty) == []


def test_the_claims_read_a_real_run(tmp_path):
    """A small sphere_swim_R5 run (two energies, 6 states, T = 2000): the swim and orientation tables feed
    the pooled fits, the judged claims get a verdict, the scaling laws (three radii needed) say no data,
    and the figures draw."""
    text = ('[study]\nname = "sphere_swim_R5"\n[model]\ngeometry = "sphere"\nradius = 5.0\n'
            '[initial]\nfamily = "microcanonical"\nenergy = [0.2, 1.2]\nstates_per_energy = 6\nreplicas = 1\n'
            '[integrate]\nduration = 2000.0\nintegrator = "verlet"\n[observe.msd]\nsegment = 400.0\nmoments = [2.0]\n'
            '[observe.swim]\nsegment = 400.0\n')
    store = Store(tmp_path / "store")
    runner.run(study_mod.parse(study_mod.tomllib.loads(text)), store, progress=False)
    runs = report.select_runs(store)
    found = sp.tables(runs)
    swim, orientation, _ = found[5]
    assert list(swim.energy) == [0.2, 1.2] and (swim.n == 6).all() and np.isfinite(swim.alpha).all()
    assert np.isfinite(orientation.alpha).all()
    verdicts = {c.paper: c.verdict for c in sp.claims(runs)}
    assert list(verdicts.values()).count(NO_DATA) == 3  # the two slopes and the planar comparison
    assert len(sp.figures(runs)) == 2
