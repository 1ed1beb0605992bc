"""Reading the device state back to the host (engine.kernels.readback): on the CPU in place, through a
view of each ndarray's own memory; elsewhere through staging arrays.  Both paths hand the fits the same
bits as a checkpoint does."""
import numpy as np
import pytest

from engine import Ensemble, Parameters, backend, initial, results
from engine.kernels import readback
from engine.observables import MSDConfig, ObserveConfig
from engine.results import Checkpoint, RunArrays


@pytest.mark.parametrize("dtype", ["f64", "f32", "i32"])
def test_a_host_view_is_the_arrays_memory(dtype):
    """The view equals to_numpy, follows later writes (it is the memory, not a copy), keeps the ndarray
    alive when the last other reference goes, and to_host is a copy that does not follow."""
    import taichi as ti

    backend.ensure("cpu", "f64")
    t, np_type = {"f64": (ti.f64, np.float64), "f32": (ti.f32, np.float32), "i32": (ti.i32, np.int32)}[dtype]
    a = ti.ndarray(t, shape=(5, 3, 4))
    values = np.arange(60, dtype=np_type).reshape(5, 3, 4)
    a.from_numpy(values)
    view, copy = readback.host_view(a), readback.to_host(a)
    assert view.dtype == np_type and view.shape == (5, 3, 4)
    np.testing.assert_array_equal(view, a.to_numpy())
    a.from_numpy(values + 1)
    np.testing.assert_array_equal(view, values + 1)
    np.testing.assert_array_equal(copy, values)
    del a
    np.testing.assert_array_equal(view, values + 1)


def test_writes_to_a_device_array_need_its_shape():
    """from_host writes in place on the CPU and never broadcasts (as from_numpy refuses another shape)."""
    import taichi as ti

    backend.ensure("cpu", "f64")
    a = ti.ndarray(ti.f64, shape=(4, 3))
    readback.from_host(a, np.arange(12.0).reshape(4, 3))
    np.testing.assert_array_equal(a.to_numpy(), np.arange(12.0).reshape(4, 3))
    readback.fill(a, 2.5)
    assert (a.to_numpy() == 2.5).all()
    for wrong in (np.zeros((1, 3)), np.zeros(12), np.zeros((4, 3, 1))):
        with pytest.raises(ValueError, match="cannot write an array of shape"):
            readback.from_host(a, wrong)
    assert (a.to_numpy() == 2.5).all()


def _ensemble():
    prm = Parameters()
    q, v, _, _ = initial.energy_shell(prm, 0.4, 53, seed=2)  # 53 trajectories: the last iteration is padded
    ens = Ensemble(prm, q, v, dt=0.01, sample_stride=5, observe=ObserveConfig(msd=MSDConfig(segment=1.0)), lanes=4)
    ens.advance(400)
    return ens


@pytest.mark.parametrize("block_bytes", [1 << 26, 1])
def test_copy_into_gives_the_checkpoints_bits_in_place_and_through_staging(monkeypatch, block_bytes):
    """copy_into on the CPU (views) and through staging arrays (the GPU path, forced here) fill a run's
    arrays exactly as the chunk's checkpoint does, in one block or one iteration at a time, with the
    chunk's trajectories scattered over the run and its accumulator columns picked."""
    monkeypatch.setattr(results, "COPY_BLOCK_BYTES", block_bytes)
    ens = _ensemble()
    members = np.arange(ens.n) * 2 + 1
    columns = np.arange(ens.observers.n_columns)[::-1].copy()
    reference = RunArrays(2 * ens.n + 1, columns.size)
    reference.add(members, ens.checkpoint(), columns)
    for views in (True, False):
        if not views:
            monkeypatch.setattr("engine.ensemble.host_view", lambda a: None)
        got = RunArrays(2 * ens.n + 1, columns.size)
        ens.copy_into(got, members, columns)
        for name in Checkpoint.DEVICE:
            np.testing.assert_array_equal(getattr(got, name), getattr(reference, name), err_msg=f"{name}, views={views}")
    assert reference.state[members].any() and not reference.state[0].any()


def _built_in_blocks_and_in_one_copy(monkeypatch, block: int, build):
    """Build an ensemble twice, its state laid out ``block`` lane rows at a time through the host views
    and in one copy through Taichi (the GPU path, forced); assert the state, theta and accumulators are
    the same bits both ways, and return the state."""
    from engine import ensemble

    made = {}
    for views in (True, False):
        with monkeypatch.context() as m:
            m.setattr(ensemble, "STATE_BLOCK", block)
            if not views:
                m.setattr("engine.ensemble.host_view", lambda a: None)
            ens = build()
        made[views] = {k: readback.to_host(getattr(ens, "_" + k)) for k in ("state", "theta", "acc")}
    for name, values in made[True].items():
        np.testing.assert_array_equal(values, made[False][name], err_msg=name)
    return made[True]["state"]


@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_the_initial_state_is_laid_out_block_by_block_as_in_one_copy(monkeypatch, precision):
    """On the CPU the initial state is written into the device memory a few lane rows at a time (no
    whole lane-ordered copy): with blocks of 3 lane rows over 53 trajectories (14 rows of 4 lanes, the
    last padded with trajectory 0) the device holds what one copy through Taichi (the GPU path, forced
    here) gives, bit for bit, in either precision, and so does the Lyapunov shadow's accumulator columns."""
    from engine.observables import LyapunovConfig

    prm = Parameters()
    q, v, _, _ = initial.energy_shell(prm, 0.4, 53, seed=2)
    observe = ObserveConfig(msd=None, lyapunov=LyapunovConfig())
    state = _built_in_blocks_and_in_one_copy(monkeypatch, 3, lambda: Ensemble(
        prm, q, v, dt=0.01, precision=precision, observe=observe, lanes=4, seed=5))
    assert state.dtype == (np.float64 if precision == "f64" else np.float32) and state.shape == (14, 12, 4)
    expected = np.concatenate([q.reshape(-1, 6), v.reshape(-1, 6)], axis=1)
    np.testing.assert_array_equal(state.transpose(0, 2, 1).reshape(-1, 12)[:53], expected.astype(state.dtype))
    np.testing.assert_array_equal(state[-1, :, 1:], np.repeat(expected[:1].T.astype(state.dtype), 3, axis=1))


@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_the_spheres_initial_state_is_laid_out_block_by_block_as_in_one_copy(monkeypatch, precision):
    """The same for the spherical model's 18 columns (positions and velocities in 3-D), with the swim's
    initial columns: 7 states of 4 lanes (the last row padded), blocks of one lane row, against one copy
    through Taichi, bit for bit."""
    from engine import sphere
    from engine.observables import SwimConfig
    from engine.sphere_ensemble import SphereEnsemble

    prm = Parameters()
    x, v = sphere.normal_modes(prm, [[0.1, 0.1, 0.1], [0.5, 0.5, 0.5]] * 3 + [[1.2, 1.2, 1.2]],
                               [[0.0, np.pi / 8, 0.0]] * 7, radius=5.0)
    state = _built_in_blocks_and_in_one_copy(monkeypatch, 1, lambda: SphereEnsemble(
        prm, x, v, radius=5.0, dt=0.01, precision=precision, lanes=4, observe=ObserveConfig(msd=None, swim=SwimConfig())))
    expected = np.concatenate([x.reshape(-1, 9), v.reshape(-1, 9)], axis=1).astype(state.dtype)
    assert state.shape == (2, 18, 4)
    np.testing.assert_array_equal(state.transpose(0, 2, 1).reshape(-1, 18)[:7], expected)
