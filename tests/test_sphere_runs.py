"""The spherical model through the same study files, runner and store as the plane
(``model.geometry = "sphere"``): the numbers the runner stores are the kernel's on the plan's states, a
stopped run resumes to them, and what the sphere does not run is refused with one line."""
import numpy as np
import pandas as pd
import pytest

from engine import observables as ob
from engine import runner, study as study_mod
from engine.plan import plan
from engine.sphere_ensemble import SphereEnsemble
from engine.store import Store

SPHERE = """
[study]
name = "sphere_tiny"

[model]
geometry = "sphere"
radius = 5.0

[initial]
family = "microcanonical"
energy = [0.4, 1.2]
states_per_energy = 3
replicas = 2
seed = 4

[integrate]
dt = 0.01
duration = 1000.0
integrator = "verlet"
slice_steps = 20000

[observe.msd]
segment = 200.0
moments = [2.0]

[observe.swim]
segment = 200.0

[observe.series]
stride = 10.0
groups = 2

[run]
chunk_size = 5
n_boot = 20
checkpoint_every = 300.0
"""


@pytest.fixture(scope="module")
def sphere_study(tmp_path_factory):
    path = tmp_path_factory.mktemp("study") / "sphere_tiny.toml"
    path.write_text(SPHERE)
    return study_mod.load(path)


@pytest.fixture(scope="module")
def sphere_run(sphere_study, tmp_path_factory):
    store = Store(tmp_path_factory.mktemp("store"))
    return store, runner.run(sphere_study, store, progress=False)


def test_the_runner_stores_the_kernels_numbers(sphere_study, sphere_run):
    """Three chunks of at most 5 trajectories give, to the bit, what one SphereEnsemble of all 12 gives
    on the plan's states (each lane is integrated alone, so chunking cannot change a number); the swim
    table's means agree to round-off."""
    store, path = sphere_run
    summary, trajectories, swim = (store.read_table("sphere_tiny", path.name, t) for t in ("summary", "trajectories", "swim"))
    prep = plan(sphere_study)
    assert len(prep.chunks) == 3 and prep.q.shape == (12, 3, 3)
    it = sphere_study.integrate
    ens = SphereEnsemble(sphere_study.params(), prep.q, prep.v, radius=5.0, integration=it.integration,
                         observe=sphere_study.observe_config())
    ens.advance(it.n_steps)
    res = ens.result()
    assert np.array_equal(trajectories.theta_final.to_numpy(), res.theta)
    assert (trajectories.status == 0).all() and trajectories.constraint_error_max.max() < 1e-13 * 5.0
    assert trajectories.angular_momentum_max.max() < 1e-11
    direct = ens.readouts()["swim"]
    s2 = direct.m.sums[:, :, list(direct.m.moments).index(2.0)] / direct.m.counts
    first = swim[swim.group == 0].msd.to_numpy()
    np.testing.assert_allclose(first, s2[prep.group == 0].mean(axis=0), rtol=1e-14)  # a mean: summed in another order
    assert {"swim_alpha", "swim_D", "swim_speed", "swim_saturation", "alpha"} <= set(summary.columns)
    series = store.read_table("sphere_tiny", path.name, "series")  # the chunk with the series: its own layout
    assert sorted(series.trajectory.unique()) == [0, 2] and {"z1", "z3"} <= set(series.columns)
    last = series[series.trajectory == 2].iloc[-1]
    assert np.array_equal(last[["x1", "y1", "z1", "x2", "y2", "z2", "x3", "y3", "z3"]].to_numpy(float),
                          res.x[2].reshape(-1))
    assert np.isfinite(summary.swim_alpha).all() and (summary.swim_saturation < 0.1).all()
    manifest = store.manifest("sphere_tiny", path.name)
    assert manifest.status == "complete"


def test_a_stopped_sphere_run_resumes_to_the_same_numbers(sphere_study, sphere_run, tmp_path, capfd):
    """The stopped run's checkpoint (the sphere's 18 state rows) is taken up, not recomputed, and the
    resumed run ends with the uninterrupted run's tables."""
    ref_store, ref_path = sphere_run
    store = Store(tmp_path)
    with pytest.raises(runner.Interrupted):
        runner.run(sphere_study, store, progress=False, stop_after_slices=2)
    assert any(tmp_path.rglob("chunk_*.npz"))
    path = runner.run(sphere_study, store, resume=True, progress=False)
    assert "recomputed" not in capfd.readouterr().err
    for table in ("summary", "trajectories", "swim", "series"):
        pd.testing.assert_frame_equal(store.read_table("sphere_tiny", path.name, table),
                                      ref_store.read_table("sphere_tiny", ref_path.name, table))


REFUSED = {
    "planar family": ("[initial]\nfamily = 'energy_shell'\nenergy = [0.3]\n", "is planar"),
    "euler": ("[integrate]\nintegrator = 'euler'\n", "no constrained form"),
    "lyapunov": ("[observe.lyapunov]\n", "observe.lyapunov belongs to the planar model"),
    "rescaled modes": ("[initial]\nenergy = [0.3]\n", "not rescaled"),
    "angular momentum": ("[initial]\nangular_momentum = 0.5\n", "J = 0"),
}


@pytest.mark.parametrize("case", sorted(REFUSED))
def test_what_the_sphere_does_not_run_is_refused(tmp_path, case):
    text, expected = REFUSED[case]
    path = tmp_path / "s.toml"
    path.write_text("[study]\nname = 's'\n[model]\ngeometry = 'sphere'\nradius = 5.0\n" + text +
                    ("" if "integrator" in text else "[integrate]\nintegrator = 'verlet'\n"))
    with pytest.raises(study_mod.StudyError, match=expected):
        study_mod.load(path)


@pytest.mark.parametrize("text, expected", [
    ("[model]\ngeometry = 'sphere'\n", "needs its radius"),
    ("[model]\nradius = 5.0\n", "only a sphere has one"),
    ("[observe.swim]\n", "observe.swim measures the swim on a sphere"),
])
def test_the_model_and_the_swim_go_together(tmp_path, text, expected):
    path = tmp_path / "s.toml"
    path.write_text("[study]\nname = 's'\n" + text)
    with pytest.raises(study_mod.StudyError, match=expected):
        study_mod.load(path)


def test_a_planar_study_reads_as_before():
    """geometry and radius are quiet defaults: a planar study's dump, and so its fingerprint, has
    neither."""
    st = study_mod.Study.model_validate({"study": {"name": "p"}})
    assert "geometry" not in st.model_dump()["model"] and "radius" not in st.model_dump()["model"]
    assert ob.SwimConfig.name not in st.model_dump()["observe"]
