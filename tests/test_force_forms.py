"""The two forms of the springs' L / r (engine.kernels.forces): ``divide`` and ``rsqrt`` (an f32 reciprocal
square root and two Newton steps), and ``auto``, the form measured faster here, resolved once per run and
recorded, so that a resume and a replay integrate with the form the run started with."""
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import reference
from engine import Ensemble, Parameters, calibration, initial, orbit_replay, runner, simulate
from engine import study as study_mod
from engine.integration import FORCES, Integration
from engine.store import Store

TINY = Path(__file__).parent / "studies" / "tiny.toml"


@pytest.fixture(scope="module")
def shell_states():
    q, v, _, _ = initial.energy_shell(Parameters(), 0.5, 64, seed=3)
    return q, v


@pytest.mark.parametrize("integrator", ["euler", "verlet"])
def test_rsqrt_follows_the_numpy_reference(integrator):
    """As the division does (tests/test_kernel.py): 1e4 steps of 7 trajectories at E = 0.3 to 1e-10."""
    prm = Parameters()
    q, v, _, _ = initial.energy_shell(prm, 0.3, 7, seed=5)
    res = simulate(q, v, dt=0.01, duration=100.0, integrator=integrator, force="rsqrt")
    q_ref, v_ref, theta_ref = reference.integrate(prm, q, v, 0.01, 10_000, integrator)
    np.testing.assert_allclose(res.q, q_ref, atol=1e-10, rtol=0)
    np.testing.assert_allclose(res.v, v_ref, atol=1e-10, rtol=0)
    np.testing.assert_allclose(res.theta, theta_ref, atol=1e-10, rtol=0)


@pytest.mark.parametrize("precision, tolerance", [("f64", 1e-13), ("f32", 1e-4)])
def test_the_forms_differ_at_round_off(shell_states, precision, tolerance):
    """After 100 steps the two forms' states differ by round-off grown over the steps (each evaluation of
    L / r within a few ulp), and they do differ: the setting reaches the kernel.  Their energy errors
    over 1e4 Verlet steps are the same to 1% (the truncation error, not the rounding, sets it)."""
    prm = Parameters()
    runs = {}
    for force in FORCES:
        ens = Ensemble(prm, *shell_states, integration=Integration(0.01, "verlet", precision, force=force))
        ens.advance(100)
        runs[force] = ens.result()
        assert ens.integration.force == force
    diff = np.abs(runs["divide"].q - runs["rsqrt"].q).max()
    assert 0 < diff < tolerance
    if precision == "f64":
        errors = []
        for force in FORCES:
            ens = Ensemble(prm, *shell_states, integration=Integration(0.01, "verlet", force=force), diag_every=1)
            ens.advance(10_000)
            errors.append(ens.result().energy_error_max)
        np.testing.assert_allclose(errors[1], errors[0], rtol=1e-2)


def test_auto_is_measured_once_and_cached(tmp_path, monkeypatch):
    """engine.calibration.fastest_force times both forms once per machine and settings, keeps the faster
    with both speeds, and later resolutions read the cache (whichever it says); a given force (a run's
    recorded one) is taken without measuring, and a named force is never replaced."""
    monkeypatch.setenv("THREEBODY_CACHE", str(tmp_path))
    monkeypatch.setattr(calibration, "CALIBRATION_TRAJECTORIES", 2048)
    monkeypatch.setattr(calibration, "CALIBRATION_STEPS", 100)
    auto = Integration(0.01, force="auto")
    chosen = auto.with_force().force
    entries = [e for e in json.loads(calibration.cache_file().read_text()).values() if "force" in e]
    assert len(entries) == 1 and entries[0]["force"] == chosen == max(entries[0]["steps_per_s"],
                                                                      key=entries[0]["steps_per_s"].get)
    assert set(entries[0]["steps_per_s"]) == set(FORCES) and min(entries[0]["steps_per_s"].values()) > 0
    other = {"divide": "rsqrt", "rsqrt": "divide"}[chosen]
    table = json.loads(calibration.cache_file().read_text())
    table = {k: (dict(e, force=other) if "force" in e else e) for k, e in table.items()}
    calibration.cache_file().write_text(json.dumps(table))
    monkeypatch.setattr(calibration, "measure_forces", lambda *a: pytest.fail("measured again despite the cache"))
    assert auto.with_force().force == other
    assert auto.with_force("rsqrt").force == "rsqrt"
    assert Integration(0.01, force="divide").with_force().force == "divide"
    with pytest.raises(ValueError, match="force must be one of divide, rsqrt"):
        auto.with_force("fast")


def _summary(path: Path) -> pd.DataFrame:
    return pd.read_parquet(path / "trajectories.parquet").sort_values(["group", "replica"]).reset_index(drop=True)


def test_a_run_records_its_force_and_a_resume_keeps_it(tmp_path, monkeypatch):
    """A study asking for ``auto`` runs with the form resolved when it was planned and records it; a
    resume on a machine that would now choose the other form continues with the recorded one, and ends
    with the numbers of an uninterrupted run with that form named (to the bit), unlike the other form's."""
    store = Store(tmp_path)
    monkeypatch.setattr(calibration, "fastest_force", lambda integration, threads=None: "rsqrt")
    auto = study_mod.load(TINY, ["integrate.force=auto", "run.checkpoint_every=300.0"])
    with pytest.raises(runner.Interrupted):
        runner.run(auto, store, progress=False, stop_after_slices=4)
    (run_dir,) = [p.parent for p in tmp_path.glob("tiny/*/manifest.json")]
    assert store.manifest("tiny", run_dir.name).force == "rsqrt"
    monkeypatch.setattr(calibration, "fastest_force", lambda integration, threads=None: "divide")
    resumed = runner.run(auto, store, resume=True, progress=False)
    assert resumed == run_dir and store.manifest("tiny", run_dir.name).force == "rsqrt"
    named = {force: runner.run(study_mod.load(TINY, [f"integrate.force={force}"]), store, progress=False)
             for force in FORCES}
    assert store.manifest("tiny", named["divide"].name).force == "divide"
    pd.testing.assert_frame_equal(_summary(resumed), _summary(named["rsqrt"]))
    assert not _summary(resumed).theta_final.equals(_summary(named["divide"]).theta_final)

    text, _ = orbit_replay.replay_study(store.manifest("tiny", run_dir.name).study, 1, 2, f"tiny/{run_dir.name}",
                                        store.manifest("tiny", run_dir.name).force)
    assert study_mod.parse(study_mod.tomllib.loads(text)).integrate.force == "rsqrt"
    with pytest.raises(ValueError, match="needs the form its manifest records"):
        orbit_replay.replay_study(store.manifest("tiny", run_dir.name).study, 1, 2, f"tiny/{run_dir.name}")


def test_the_setting_is_checked_and_left_out_where_it_is_the_default():
    """A study without the key fingerprints as before the key existed (runs stored then still resume);
    an unknown form is refused in one line."""
    plain = study_mod.load(TINY)
    assert "force" not in plain.model_dump(mode="json")["integrate"]
    assert study_mod.load(TINY, ["integrate.force=divide"]).fingerprint() == plain.fingerprint()
    assert study_mod.load(TINY, ["integrate.force=rsqrt"]).fingerprint() != plain.fingerprint()
    with pytest.raises(study_mod.StudyError, match="force"):
        study_mod.load(TINY, ["integrate.force=fast"])


def test_auto_is_refused_for_a_cluster_and_a_finer_map_keeps_the_recorded_form(tmp_path):
    """``auto`` measures the machine that plans, so a run on a Dask scheduler must name the form (one line,
    nothing stored); a finer map of an ``auto`` run (engine.explore.refined_map) states the form its
    parent recorded."""
    from engine import explore

    with pytest.raises(study_mod.StudyError, match="with --scheduler name the form"):
        runner.run(study_mod.load(TINY, ["integrate.force=auto"]), Store(tmp_path), scheduler="tcp://127.0.0.1:9",
                   progress=False)
    assert not any(tmp_path.rglob("manifest.json"))
    parent = study_mod.load(Path(__file__).parents[1] / "studies" / "phase_map_cpu.toml",
                            ["integrate.force=auto"]).model_dump(mode="json")
    axes = [ax["parameter"] for ax in parent["initial"]["grid"]]
    text, _ = explore.refined_map(parent, axes[0], axes[1], [0.5, 0.6], [0.1, 0.2], 8, force="rsqrt")
    assert study_mod.parse(study_mod.tomllib.loads(text)).integrate.force == "rsqrt"
