"""The run arrays the fits read (engine.results.RunArrays): copied chunk by chunk, or, for a run of one
chunk, made of the chunk's own device memory re-laid in trajectory order (no second copy).  Both give
the fits the same bits."""
import numpy as np
import pandas as pd
import pytest

from engine import Ensemble, Parameters, finishing, initial, results, runner, study as study_mod
from engine.kernels import readback
from engine.observables import LyapunovConfig, MSDConfig, ObserveConfig
from engine.results import Checkpoint, LaneLayout, RunArrays, in_trajectory_order
from engine.store import Store


@pytest.mark.parametrize("n, columns, lanes", [(53, 7, 16), (64, 12, 16), (5, 1, 4), (9, 3, 1), (1, 2, 8)])
@pytest.mark.parametrize("block_bytes", [1 << 26, 1, 200])
def test_re_laid_in_place_equals_the_lane_layouts_trajectory_order(monkeypatch, n, columns, lanes, block_bytes):
    """in_trajectory_order gives what LaneLayout.from_lanes gives (a copy), in the array's own memory,
    whatever the block size; a 2-D (n_iter, lanes) array is already in trajectory order."""
    monkeypatch.setattr(results, "COPY_BLOCK_BYTES", block_bytes)
    layout = LaneLayout(n, lanes)
    a = np.random.default_rng(n).normal(size=(layout.n_iter, columns, lanes))
    expected = layout.from_lanes(a).copy()  # (a view where the layout allows one)
    got = in_trajectory_order(a, n)
    np.testing.assert_array_equal(got, expected)
    assert np.shares_memory(got, a) and got.shape == (n, columns)
    flat = np.arange(layout.n_iter * lanes, dtype=np.int32).reshape(layout.n_iter, lanes)
    np.testing.assert_array_equal(in_trajectory_order(flat, n), np.arange(n))


def _ensemble(precision="f64"):
    prm = Parameters()
    q, v, _, _ = initial.energy_shell(prm, 0.4, 53, seed=2)  # 53 trajectories: the last iteration is padded
    ens = Ensemble(prm, q, v, dt=0.01, sample_stride=5, precision=precision, lanes=4,
                   observe=ObserveConfig(msd=MSDConfig(segment=1.0), lyapunov=LyapunovConfig()))
    ens.advance(400)
    return ens


def _copied(ckpt: Checkpoint, n: int, n_columns: int) -> RunArrays:
    arrays = RunArrays(n, n_columns)
    arrays.add(np.arange(n), ckpt)
    return arrays


@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_adopted_arrays_hold_the_copys_bits_from_a_checkpoint_and_from_the_device(precision):
    """A checkpoint's arrays and a live CPU ensemble's own memory, adopted, equal the block-by-block copy
    (the state in the run's precision: result() gives f64, the same values); the adopted arrays are
    the memory they came from, not a copy."""
    ens = _ensemble(precision)
    ckpt = ens.checkpoint()
    reference = _copied(ckpt, ens.n, ens.observers.n_columns)
    want = reference.result(ens.samples, 5, 0.01)
    sources = {"checkpoint": {k: getattr(ckpt, k).copy() for k in Checkpoint.DEVICE}, "device": ens.host_arrays()}
    for source, device in sources.items():
        adopted = RunArrays.adopt(device, ens.n)
        for name in Checkpoint.DEVICE:
            np.testing.assert_array_equal(getattr(adopted, name), getattr(reference, name), err_msg=f"{source}: {name}")
            assert np.shares_memory(getattr(adopted, name), device[name]), (source, name)
        got = adopted.result(ens.samples, 5, 0.01)
        for field in ("q", "v", "theta", "energy0", "energy_error_max", "status"):
            np.testing.assert_array_equal(getattr(got, field), getattr(want, field), err_msg=f"{source}: {field}")
        assert got.q.dtype == np.float64


def test_read_only_memory_is_not_adopted_and_stays_as_it_was():
    ckpt = _ensemble().checkpoint()
    device = {k: getattr(ckpt, k).copy() for k in Checkpoint.DEVICE}
    device["acc"].setflags(write=False)
    before = {k: a.copy() for k, a in device.items()}
    assert RunArrays.adopt(device, 53) is None
    for name, a in device.items():
        np.testing.assert_array_equal(a, before[name], err_msg=name)


STUDY = """
[study]
name = "one_chunk"
[initial]
family = "normal_modes"
amplitudes = [1.3, 1.3, 1.3]
phases = [0.0, 0.39269908169872414, 0.0]
energy = [0.3, 0.6, 1.2]
replicas = 3
seed = 2
[integrate]
dt = 0.01
duration = 200.0
[observe.msd]
segment = 20.0
window = [1.0, 8.0]
[observe.bouts]
[observe.lyapunov]
[run]
n_boot = 20
"""


def _from_the_device(a: np.ndarray) -> bool:
    """Whether ``a`` is a view of a Taichi ndarray's memory (engine.kernels.readback.host_view)."""
    while isinstance(a, np.ndarray):
        a = a.base
    return isinstance(a, readback._Buffer)


def _spy_on_adopt(monkeypatch) -> list:
    """Record, for every RunArrays.adopt call, (adopted, from the live device's memory)."""
    adopt, calls = RunArrays.adopt, []

    def spy(device, *args, **kwargs):
        arrays = adopt(device, *args, **kwargs)
        calls.append((arrays is not None, _from_the_device(device["acc"])))
        return arrays

    monkeypatch.setattr(RunArrays, "adopt", spy)
    return calls


def _assert_same_tables(run, other):
    for name in ("summary", "trajectories", "msd", "bouts"):
        pd.testing.assert_frame_equal(pd.read_parquet(run / f"{name}.parquet"), pd.read_parquet(other / f"{name}.parquet"),
                                      check_exact=True, obj=name)


def test_a_one_chunk_run_adopts_its_device_memory_and_stores_what_a_copy_gives(tmp_path, monkeypatch):
    """A run of one chunk in run order is fitted from its own device memory (adopt is called and
    succeeds), and every table it stores equals, to the bit, that of the same run fitted from a copy."""
    path = tmp_path / "one_chunk.toml"
    path.write_text(STUDY)
    study = study_mod.load(path)
    adopted = _spy_on_adopt(monkeypatch)
    first = runner.run(study, Store(tmp_path / "a"), progress=False)
    assert adopted == [(True, True)]  # the live ensemble's own memory
    monkeypatch.setattr(RunArrays, "adopt", lambda *a, **k: None)
    second = runner.run(study, Store(tmp_path / "b"), progress=False)
    _assert_same_tables(first, second)


def test_only_a_whole_run_in_order_is_adopted(tmp_path):
    """Several chunks, a chunk whose columns are not the run's layout, or one that also carries a kept
    series' buffer, are copied."""
    from engine.plan import plan

    path = tmp_path / "one_chunk.toml"
    path.write_text(STUDY)
    study = study_mod.load(path)
    prep = plan(study)
    n = study.observe_config().standard().build(study.integrate.sample_dt, study.params()).n_columns
    assert finishing.holds_the_run(prep, prep.chunks[0], n, np.arange(n), n)
    assert not finishing.holds_the_run(prep, prep.chunks[0], n, np.arange(n)[::-1], n)
    assert not finishing.holds_the_run(prep, prep.chunks[0], n + 5, np.arange(n), n)
    several = plan(study_mod.load(path, ["run.chunk_size=4"]))
    assert len(several.chunks) == 3
    assert not finishing.holds_the_run(several, several.chunks[0], n, np.arange(n), n)


def test_a_run_that_keeps_every_series_is_copied_and_stores_the_same(tmp_path, monkeypatch):
    """Every trajectory keeping its series makes one chunk whose accumulators also hold the series
    buffer (with no observable after the series in column order, its run columns are 0 .. n - 1): not
    the run's layout, so it is copied (adopt is never asked), and every series is stored whole."""
    path = tmp_path / "kept.toml"
    path.write_text(STUDY.replace("[observe.bouts]\n[observe.lyapunov]\n", "")
                    + "[observe.series]\nstride = 1.0\ngroups = 3\nreplicas = 3\n")
    study = study_mod.load(path)
    asked = []
    monkeypatch.setattr(RunArrays, "adopt", lambda *a, **k: asked.append(1))
    stored = runner.run(study, Store(tmp_path / "a"), progress=False)
    assert not asked
    series = pd.read_parquet(stored / "series.parquet")
    assert series.trajectory.nunique() == 9 and len(series) == 9 * 200


def test_a_resume_adopts_the_final_checkpoint_and_stores_what_a_straight_run_does(tmp_path, monkeypatch):
    """A run whose fits failed after its final checkpoint was written resumes without integrating: its
    one chunk's checkpoint, read from disk, is adopted (not copied), and the tables equal a straight
    run's to the bit."""
    path = tmp_path / "one_chunk.toml"
    path.write_text(STUDY + "checkpoint_every = 0.001\n")  # the integration is saved before the fits
    study = study_mod.load(path)
    straight = runner.run(study, Store(tmp_path / "straight"), progress=False)
    store = Store(tmp_path / "store")

    def broken(*args, **kwargs):
        raise RuntimeError("the fits failed")

    with monkeypatch.context() as m:
        m.setattr(runner, "GroupStatistics", broken)
        with pytest.raises(RuntimeError, match="the fits failed"):
            runner.run(study, store, progress=False)
    assert list((store.root / "one_chunk").glob("*/chunks/chunk_00000.npz"))
    adopted = _spy_on_adopt(monkeypatch)
    resumed = runner.run(study, store, resume=True, progress=False)
    assert adopted == [(True, False)]  # adopted, and not the live device's memory: the checkpoint's arrays
    _assert_same_tables(resumed, straight)
