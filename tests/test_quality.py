"""engine.quality on real runs: the relative energy error of symplectic Euler is first order in dt
(bounded, set by the step), velocity Verlet's second order; L and P drift by round-off only; the
trajectories a too-large step spoils are listed with the reason and counted as the summary counts them."""
import copy

import numpy as np
import pytest

from engine import quality, runner, study as study_mod
from engine.results import ENERGY_LIMIT, MOMENTUM_LIMIT, Status
from engine.store import Store

STUDY = {"study": {"name": "quality"},
         "initial": {"energy": [0.3, 0.6, 1.2], "replicas": 3, "seed": 3},
         "integrate": {"dt": 0.01, "duration": 500.0},
         "observe": {"msd": {"segment": 50.0, "window": [5.0, 20.0]}},
         "run": {"n_boot": 20}}


def run(store, name, **integrate):
    raw = copy.deepcopy(STUDY)
    raw["study"]["name"] = name
    raw["integrate"].update(integrate)
    runner.run(study_mod.parse(raw), store, progress=False)
    cat = store.catalogue()
    run_id = cat[cat.study == name].run_id.iloc[0]
    return store.read_table(name, run_id, "trajectories"), store.read_table(name, run_id, "summary")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    store = Store(tmp_path_factory.mktemp("quality"))
    return {key: run(store, key.replace(" ", "-"), **kw) for key, kw in
            {"euler 0.01": dict(dt=0.01), "euler 0.02": dict(dt=0.02), "verlet 0.01": dict(dt=0.01, integrator="verlet"),
             "verlet 0.02": dict(dt=0.02, integrator="verlet"), "euler 0.5": dict(dt=0.5)}.items()}


def test_energy_error_follows_the_order_of_the_integrator(runs):
    """Halving dt halves symplectic Euler's bounded energy error (first order: its modified energy
    differs from E by O(dt)) and quarters Verlet's (second order).  Bounds: the ratio of two maxima
    over an orbit's oscillation, which at this size is within 25% of the order's 2 or 4 (measured
    1.87-2.05 for Euler)."""
    rel = {k: quality.per_group(t).energy_error_rel_max.to_numpy() for k, (t, _) in runs.items()}
    euler = rel["euler 0.02"] / rel["euler 0.01"]
    verlet = rel["verlet 0.02"] / rel["verlet 0.01"]
    assert np.all((euler > 1.5) & (euler < 2.5)), euler
    assert np.all((verlet > 3.0) & (verlet < 5.0)), verlet
    assert np.all(rel["euler 0.01"] < 0.03) and np.all(rel["verlet 0.01"] < rel["euler 0.01"] / 10)
    assert np.all(rel["euler 0.01"] > 1e-4)  # an error is measured at all: the diagnostics ran


def test_momenta_drift_by_round_off_only(runs):
    groups = quality.per_group(runs["euler 0.01"][0])
    assert (groups.angular_momentum_max < 1e-11).all() and (groups.linear_momentum_max < 1e-11).all()
    assert (groups.n_excluded == 0).all() and (groups.status_flags == "").all()
    assert MOMENTUM_LIMIT > 1e6 * groups.angular_momentum_max.max()


def test_a_too_large_step_is_listed_with_its_reason_and_counted_like_the_summary(runs):
    trajectories, summary = runs["euler 0.5"]
    groups = quality.per_group(trajectories)
    bad = quality.excluded(trajectories)
    assert len(bad) > 0 and len(bad) == int((trajectories.status != 0).sum())
    assert groups.n_excluded.tolist() == summary.sort_values("group").n_excluded.tolist()
    energy = bad[(bad.status.to_numpy() & int(Status.INACCURATE_ENERGY)) > 0]
    assert len(energy) and (energy.energy_error_rel_max > ENERGY_LIMIT).all()
    assert energy.status_flags.str.contains("INACCURATE_ENERGY").all()
    assert energy.reason.str.contains("time step is too large").all()
    flagged = groups[groups.n_excluded > 0]
    assert (flagged.status_flags != "").all() and (groups[groups.n_excluded == 0].status_flags == "").all()


def test_a_table_without_the_diagnostics_is_refused_plainly(runs):
    with pytest.raises(ValueError, match="no energy_error_max column"):
        quality.per_group(runs["euler 0.01"][0].drop(columns="energy_error_max"))
