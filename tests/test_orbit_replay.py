"""Replaying one stored trajectory (engine.orbit_replay): the explicit study it writes re-integrates the
stored initial state, and every per-trajectory statistic of the replay -- its row of the trajectories
table (theta at the end, the conservation checks, lambda, alpha_ta, the rotation rates at L != 0) and
its Poincare crossings -- equals the stored one to the bit, on the same arch and precision."""
import numpy as np
import pytest

from engine import orbit_replay, runner
from engine import study as study_mod
from engine.results import CROSSING_COLUMNS
from engine.store import Store
from engine.study import StudyError

MAP = """
[study]
name = "replayed"
[initial]
family = "microcanonical"
energy = [0.6, 1.1]
states_per_energy = 2
replicas = 3
seed = 4
{extra}
[integrate]
dt = 0.01
duration = 1000.0
precision = "{precision}"
[observe.msd]
segment = 200.0
[observe.lyapunov]
[observe.poincare]
{more}"""
MORE = "[observe.bouts]\n[observe.ergodicity]\nwindow = [10.0, 100.0]\n"
"""The observables the slow cases add (alpha_ta among the compared columns)."""


def _run(store, text):
    path = runner.run(study_mod.parse(study_mod.tomllib.loads(text)), store, progress=False)
    return path.parent.name, path.name


@pytest.mark.parametrize("precision, extra, more", [
    ("f64", "", ""), pytest.param("f64", "", MORE, marks=pytest.mark.slow),
    pytest.param("f32", "", MORE, marks=pytest.mark.slow),
    pytest.param("f64", "angular_momentum = 0.4", MORE, marks=pytest.mark.slow)])
def test_a_replay_equals_the_stored_trajectory_to_the_bit(tmp_path, precision, extra, more):
    store = Store(tmp_path / "store")
    study, run_id = _run(store, MAP.format(precision=precision, extra=extra, more=more))
    text, label = orbit_replay.replay_study(store.manifest(study, run_id).study, 2, 1, f"{study}/{run_id}")
    assert label == "replay of replayed, group 2, replica 1" and 'family = "explicit"' in text
    replay_study, replay_id = _run(store, text)
    stored = store.read_table(study, run_id, "trajectories")
    stored = stored[(stored.group == 2) & (stored.replica == 1)].iloc[0]
    replayed = store.read_table(replay_study, replay_id, "trajectories").iloc[0]
    table = orbit_replay.compare(stored, replayed)
    assert {"theta_final", "lyapunov", "energy_error_max"} | ({"alpha_ta"} if more else set()) <= set(table.column)
    if extra:
        assert {"rotation_rate", "rotation_rate_geometric"} <= set(table.column)
    assert table.same.all(), table[~table.same].to_string()
    crossings = store.read_table(study, run_id, "poincare")
    crossings = crossings[(crossings.group == 2) & (crossings.replica == 1)].reset_index(drop=True)
    again = store.read_table(replay_study, replay_id, "poincare")
    columns = list(CROSSING_COLUMNS[1:])  # all but the trajectory index
    assert len(crossings) > 5 and np.array_equal(crossings[columns].to_numpy(), again[columns].to_numpy())
    series = store.read_table(replay_study, replay_id, "series")
    assert series.time.iloc[-1] == 1000.0 and len(series) == 10_000  # every sample point after t = 0
    assert orbit_replay.same_bits(series.theta.iloc[-1], stored.theta_final)


def test_a_trajectory_the_run_does_not_have_is_refused_and_so_is_a_bad_explicit_study(tmp_path):
    store = Store(tmp_path / "store")
    study, run_id = _run(store, MAP.format(precision="f64", extra="", more=""))
    with pytest.raises(ValueError, match="has no trajectory of group 9, replica 0 .4 groups x 3 replicas"):
        orbit_replay.replay_study(store.manifest(study, run_id).study, 9, 0, f"{study}/{run_id}")
    bad = '[study]\nname = "x"\n[initial]\nfamily = "explicit"\nstates = [[1.0, 2.0]]\n'
    with pytest.raises(StudyError, match="each state is 12 numbers"):
        study_mod.parse(study_mod.tomllib.loads(bad))
    with pytest.raises(StudyError, match="replicas = 1"):
        study_mod.parse(study_mod.tomllib.loads(bad.replace("[[1.0, 2.0]]", "[" + str([0.1] * 12) + "]")))
    with pytest.raises(StudyError, match="states and shadows belong to the explicit family"):
        study_mod.parse(study_mod.tomllib.loads('[study]\nname = "x"\n[initial]\nstates = [' + str([0.1] * 12) + ']\n'))


def test_same_bits_tells_one_ulp_apart():
    assert orbit_replay.same_bits(0.1, 0.1) and orbit_replay.same_bits(np.nan, float("nan"))
    assert not orbit_replay.same_bits(1.0, np.nextafter(1.0, 2.0)) and not orbit_replay.same_bits(0.0, -0.0)
