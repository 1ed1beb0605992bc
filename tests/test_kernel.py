"""The Taichi ensemble kernel on the CPU: conservation, convergence order, agreement with an independent
NumPy integrator, the linear-mode spectrum, the paper's low-energy rotation rate, and status flags."""
import math

import numpy as np
import pytest

import reference
from engine import Ensemble, Parameters, initial, model, simulate
from engine import observables as ob
from engine.kernels.schedule import resolve_schedule
from engine.results import Status

INTEGRATORS = ("euler", "verlet", "yoshida4")


@pytest.fixture(scope="module")
def shell_states():
    q, v, _, _ = initial.energy_shell(Parameters(), 0.5, 8, seed=2)
    return q, v


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_conservation_over_a_million_steps(shell_states, integrator):
    """P and L stay at round-off (pairwise central forces, symplectic maps); the energy error is bounded:
    doubling the run leaves its running maximum nearly unchanged (no drift).

    A drift linear in t would double every trajectory's maximum, a round-off random walk raise it by
    sqrt(2).  A bounded error still grows its maximum where a chaotic orbit first reaches a region of
    larger truncation error (seen: one orbit of 8 by 1.42 in yoshida4, after a round-off change), so the
    criterion is on the median ratio, with every ratio below the linear drift's 2."""
    prm = Parameters()
    ens = Ensemble(prm, *shell_states, dt=0.01, integrator=integrator, diag_every=1)
    ens.advance(500_000)
    first = ens.result().energy_error_max
    ens.advance(500_000)
    res = ens.result()
    assert res.ok.all()
    # round-off: ~1e-16 per step, random-walk accumulated over 1e6 steps -> ~1e-13; allow 1e-11
    assert res.angular_momentum_max.max() < 1e-11
    assert res.linear_momentum_max.max() < 1e-11
    growth = res.energy_error_max / first
    assert np.median(growth) < 1.25
    assert np.all(growth < 2.0)
    # the kernel's final state agrees with the conserved quantities computed independently
    np.testing.assert_allclose(model.angular_momentum(prm, res.q, res.v), 0, atol=1e-11)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_energy_error_scales_with_the_order(shell_states, integrator):
    """Max |E - E0| over t <= 40 at dt = 0.04, 0.02, 0.01: halving dt divides it by 2^order."""
    order = {"euler": 1, "verlet": 2, "yoshida4": 4}[integrator]
    errs = []
    for dt in (0.04, 0.02, 0.01):
        ens = Ensemble(Parameters(), *shell_states, dt=dt, integrator=integrator, sample_stride=1, diag_every=1)
        ens.advance(round(40 / dt))
        errs.append(ens.result().energy_error_max)
    slopes = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(np.abs(slopes - order) < 0.15), slopes


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_kernel_matches_numpy_reference(integrator):
    """Same integrator, same steps, 1e4 steps, 7 trajectories (lane padding exercised): 1e-10."""
    prm = Parameters()
    q, v, _, _ = initial.energy_shell(prm, 0.3, 7, seed=5)
    res = simulate(q, v, dt=0.01, duration=100.0, integrator=integrator)
    q_ref, v_ref, theta_ref = reference.integrate(prm, q, v, 0.01, 10_000, integrator)
    np.testing.assert_allclose(res.q, q_ref, atol=1e-10, rtol=0)
    np.testing.assert_allclose(res.v, v_ref, atol=1e-10, rtol=0)
    np.testing.assert_allclose(res.theta, theta_ref, atol=1e-10, rtol=0)


def test_general_parameters_match_numpy_reference():
    prm = Parameters(masses=(1, 1.5, 0.8), stiffness=(1, 2, 0.5), rest_lengths=(2, 2.3, 1.7))
    q, v = initial.normal_modes(prm, [[0.3, 0.2, 0.4], [0.1, 0.5, 0.2]], [[0, 1, 2], [1, 0, 3]])
    res = simulate(q, v, dt=0.005, duration=20.0, params=prm, integrator="verlet")
    q_ref, v_ref, _ = reference.integrate(prm, q, v, 0.005, 4000, "verlet")
    np.testing.assert_allclose(res.q, q_ref, atol=1e-10, rtol=0)


def test_spread_outer_loop_integrates_every_trajectory_once(shell_states):
    """A small ensemble runs with a stretched outer loop (engine.ensemble.spread_factor): 80 copies of
    each of 8 states must all end bit-for-bit equal, and equal to a larger, less stretched ensemble."""
    prm = Parameters()
    q, v = (np.tile(x, (80, 1, 1)) for x in shell_states)
    small = Ensemble(prm, q, v, dt=0.01)
    assert small.spread > 1
    small.advance(2000)
    big = Ensemble(prm, np.tile(q, (100, 1, 1)), np.tile(v, (100, 1, 1)), dt=0.01)
    assert big.spread < small.spread
    big.advance(2000)
    res, ref = small.result(), big.result()
    copies = res.q.reshape(80, 8, 3, 2)
    np.testing.assert_array_equal(copies, np.broadcast_to(copies[:1], copies.shape))
    np.testing.assert_array_equal(res.q, ref.q[:640])
    np.testing.assert_array_equal(res.theta, ref.theta[:640])


def test_spread_factor_fills_every_thread():
    from engine.ensemble import CPU_BLOCK, spread_factor

    for threads in (1, 2, 16):
        for n_iter in (1, 7, 63, 500, 5000, 10**5):
            s = spread_factor(n_iter, threads, "cpu")
            blocks = math.ceil(n_iter * s / CPU_BLOCK)
            assert blocks >= min(n_iter, 16 * threads)  # at least 16 blocks per thread when there is work
            assert s == 1 or n_iter * s <= 2 * 16 * threads * CPU_BLOCK  # no pointless stretching
    assert spread_factor(5, 2, "cuda") == 1


def test_slices_and_lanes_do_not_change_the_numbers(shell_states):
    prm = Parameters()
    one = Ensemble(prm, *shell_states, dt=0.01)
    one.advance(20_000)
    sliced = Ensemble(prm, *shell_states, dt=0.01)
    for _ in range(20):
        sliced.advance(1000)
    a, b = one.result(), sliced.result()
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.theta, b.theta)
    narrow = Ensemble(prm, *shell_states, dt=0.01, lanes=1)
    narrow.advance(20_000)
    np.testing.assert_allclose(narrow.result().q, a.q, atol=1e-10, rtol=0)


@pytest.mark.parametrize("integrator,precision", [("euler", "f64"), ("yoshida4", "f64"), ("euler", "f32")])
def test_the_pipelined_schedule_gives_the_sequential_numbers(shell_states, integrator, precision):
    """Interleaving the two halves of the lanes (engine.kernels.schedule) reorders work between
    trajectories, never within one: every state, theta1, accumulator and diagnostic is bit-identical,
    with the Lyapunov shadows stepped alongside, the f32 momentum projection between blocks (diag_every
    = 2) and launches that end mid-way through the sample blocks' pattern."""
    prm = Parameters()
    observe = ob.ObserveConfig(msd=ob.MSDConfig(segment=7.0), lyapunov=ob.LyapunovConfig(renorm=0.35))
    runs = {}
    for schedule in ("sequential", "pipelined"):
        ens = Ensemble(prm, *shell_states, dt=0.01, integrator=integrator, precision=precision, observe=observe,
                       sample_stride=7, diag_every=2, schedule=schedule)
        for steps in (700, 2100, 70):
            ens.advance(steps)
        runs[schedule] = (ens.result(), ens.accumulators())
    (a, acc_a), (b, acc_b) = runs["sequential"], runs["pipelined"]
    for name in ("q", "v", "theta", "energy_error_max", "angular_momentum_max", "status"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    np.testing.assert_array_equal(acc_a, acc_b)


def test_the_schedule_is_checked():
    assert resolve_schedule(None, 16) == "pipelined"
    assert resolve_schedule(None, 1) == resolve_schedule(None, 5) == "sequential"
    q, v, _, _ = initial.energy_shell(Parameters(), 0.5, 4, seed=0)
    with pytest.raises(ValueError, match="even number of lanes"):
        Ensemble(Parameters(), q, v, dt=0.01, lanes=5, schedule="pipelined")
    with pytest.raises(ValueError, match="schedule must be one of"):
        Ensemble(Parameters(), q, v, dt=0.01, schedule="interleaved")


def test_linear_mode_frequencies_in_the_spectrum(paper):
    """A small-amplitude normal-mode run: the spectrum of r12(t) peaks at sqrt(3) and sqrt(3/2)."""
    q, v = initial.normal_modes(paper, [[0.01, 0.01, 0.01]], [[0.0, 0.0, 0.0]])
    ens = Ensemble(paper, q, v, dt=0.01, sample_stride=20)
    n, stride_time = 4096, 0.2
    r12 = np.empty(n)
    for i in range(n):
        ens.advance(20)
        r12[i] = model.pair_distances(ens.result().q)[0, 0]
    spec = np.abs(np.fft.rfft((r12 - r12.mean()) * np.hanning(n))) ** 2
    omega = 2 * np.pi * np.fft.rfftfreq(n, stride_time)
    resolution = omega[1]
    peaks = [i for i in range(1, len(spec) - 1) if spec[i] > spec[i - 1] and spec[i] >= spec[i + 1]]
    top = sorted(sorted(peaks, key=lambda i: -spec[i])[:2], key=lambda i: omega[i])
    assert omega[top[0]] == pytest.approx(math.sqrt(1.5), abs=resolution)
    assert omega[top[1]] == pytest.approx(math.sqrt(3), abs=resolution)


def test_low_energy_rotation_rate_constvel(paper):
    """Eq. `constVel`: mean rotation rate (1/16) sqrt(3/2) A1 A2 sin(phi1 - phi2) in `shape_modes`, A = 0.1,
    within 2% (the next correction is O(A^2) relative; the oscillation of theta is O(A^2) absolute)."""
    phases = np.array([[np.pi / 2, 0, 0], [np.pi / 3, 0, 0], [0.0, np.pi / 2, 0]])
    q, v = initial.shape_modes(paper, [[0.1, 0.1, 0.0]] * 3, phases)
    res = simulate(q, v, dt=0.01, duration=4000.0)
    predicted = np.sqrt(1.5) / 16 * 0.01 * np.sin(phases[:, 0] - phases[:, 1])
    rate = (res.theta - 0.0) / res.time
    np.testing.assert_allclose(rate, predicted, rtol=0.02)


def test_non_finite_trajectories_are_flagged_alone(paper):
    q, v, _, _ = initial.energy_shell(paper, 0.2, 3, seed=1)
    q[1, 1] = q[1, 0]  # masses 1 and 2 on top of each other: the force is 0/0
    res = simulate(q, v, dt=0.01, duration=1.0)
    assert res.status[1] & Status.NON_FINITE and res.status[0] == 0 and res.status[2] == 0
    assert np.all(np.isfinite(res.theta[[0, 2]]))


def test_a_time_step_too_large_for_the_energy_is_flagged(paper):
    """dt = 0.5 at E = 0.3 gives an energy error of tens of per cent: flagged INACCURATE_ENERGY and so
    excluded; dt = 0.01 stays near 1% and is not."""
    q, v, _, _ = initial.energy_shell(paper, 0.3, 4, seed=5)
    coarse = simulate(q, v, dt=0.5, duration=200.0, sample_stride=1)
    fine = simulate(q, v, dt=0.01, duration=200.0)
    assert (coarse.status & Status.INACCURATE_ENERGY).any() and (fine.status == 0).all()
    flagged = (coarse.status & Status.INACCURATE_ENERGY) > 0
    assert (coarse.energy_error_max[flagged] > 0.1 * np.abs(coarse.energy0[flagged])).all()
    assert "time step is too large" in Status.describe(Status.INACCURATE_ENERGY)


def test_undersampled_rotation_is_flagged(paper):
    q = model.equilibrium_positions(paper)
    v = 3.0 * np.stack([-q[..., 1], q[..., 0]], axis=-1)  # rigid rotation at 3 rad per time unit
    res = simulate(q, v, dt=0.01, duration=10.0, sample_stride=100)
    assert res.status[0] & Status.UNDERSAMPLED
    fine = simulate(q, v, dt=0.01, duration=10.0, sample_stride=10)
    assert fine.status[0] == 0
    # the springs stretch, so it turns slower than 3 rad/time, but it turns many times, unwrapped
    assert fine.theta[0] - np.arctan2(q[0, 0, 1] - q[0, 1, 1], q[0, 0, 0] - q[0, 1, 0]) > 10


@pytest.mark.parametrize("integrator", ["euler", "yoshida4"])
def test_certified_unwrapping_follows_theta1_through_near_collisions(integrator):
    """At E = 30 and 1e4 (collisions allowed) the pair (1, 2) passes near r12 = 0 at every reversal of its
    own rotation, where r12 turns by more than pi/2 within a step.  Sampling every step, the certificate
    (the chord passes farther from r12 = 0 than the path can stray from it) accepts those turns: every
    orbit is followed.  With sparser samples it fails for some orbits (flagged), and every orbit it does
    accept has the theta1 of the every-step run: the same discrete trajectory, so the same winding, to the
    turn angle's error near pi (1e-10 per turn), not off by 2 pi."""
    from engine import microcanonical

    prm = Parameters()
    for energy in (30.0, 1e4):
        q, v = microcanonical.sample(prm, energy, 32, seed=4)
        every = simulate(q, v, dt=0.002, duration=2000.0, sample_stride=1, params=prm, integrator=integrator)
        assert (every.status == 0).all()
        for stride in (4, 10):
            sparse = simulate(q, v, dt=0.002, duration=2000.0, sample_stride=stride, params=prm, integrator=integrator)
            assert (sparse.status & Status.UNDERSAMPLED).any()
            both = (sparse.status == 0) & (every.status == 0)
            assert both.sum() >= 3
            np.testing.assert_allclose(sparse.theta[both], every.theta[both], rtol=0, atol=1e-8)


def test_the_second_difference_bounds_of_the_integrators():
    """The certificate's kappa (engine.kernels.integrators.second_difference_bound): for Euler and Verlet
    the second difference of the positions is dt^2 a(x[n]) itself (kappa = 1), checked on the NumPy
    reference at E = 30; Yoshida-4's triple jump has kappa = 1.949 and its second differences stay
    within kappa dt^2 max |a|."""
    from engine import microcanonical
    from engine.kernels.integrators import second_difference_bound

    prm = Parameters()
    assert second_difference_bound("euler") == second_difference_bound("verlet") == 1.0
    assert second_difference_bound("yoshida4") == pytest.approx(1.949, abs=1e-3)
    q0, v0 = microcanonical.sample(prm, 30.0, 4, seed=2)
    dt = 0.05
    for integrator in INTEGRATORS:
        q, v, xs, acc = q0, v0, [q0], []
        for _ in range(400):
            acc.append(reference.acceleration(prm, q))
            q, v = reference.step(prm, q, v, dt, integrator)
            xs.append(q)
        x, a = np.array(xs), np.array(acc)
        second = x[2:] - 2 * x[1:-1] + x[:-2]
        if integrator == "yoshida4":
            assert np.abs(second).max() <= second_difference_bound(integrator) * dt * dt * np.abs(a).max()
        else:
            np.testing.assert_allclose(second, dt * dt * a[1:], rtol=0, atol=1e-12)


def test_turn_angle_matches_atan2(rng):
    """The atan2-free turn angle (engine.kernels.angles) equals numpy's arctan2 to 1e-14 for turns up to
    pi/2 (the kernel flags larger turns between samples), to 1e-9 up to 3 rad, and to 1e-6 next to pi,
    where |a||b| + a.b cancels."""
    import taichi as ti

    from engine import backend
    from engine.kernels.angles import turn_angle

    backend.ensure("cpu", "f64")
    a, b = rng.standard_normal((2, 1000, 2))
    b[:10] = -a[:10] * 0.5 + 1e-9  # turns of nearly pi
    out = ti.ndarray(ti.f64, shape=1000)
    a_nd, b_nd = ti.ndarray(ti.f64, shape=(1000, 2)), ti.ndarray(ti.f64, shape=(1000, 2))
    a_nd.from_numpy(a)
    b_nd.from_numpy(b)

    @ti.kernel
    def angles(a: ti.types.ndarray(), b: ti.types.ndarray(), out: ti.types.ndarray()):
        for i in range(out.shape[0]):
            out[i] = turn_angle(a[i, 0], a[i, 1], b[i, 0], b[i, 1])

    angles(a_nd, b_nd, out)
    expected = np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], np.sum(a * b, -1))
    got = out.to_numpy()
    accepted, wide = np.abs(expected) <= np.pi / 2, np.abs(expected) > 3.0
    middle = ~accepted & ~wide
    np.testing.assert_allclose(got[accepted], expected[accepted], atol=1e-14, rtol=0)
    np.testing.assert_allclose(got[middle], expected[middle], atol=1e-9, rtol=0)
    np.testing.assert_allclose(np.abs(got[wide]), np.abs(expected[wide]), atol=1e-6, rtol=0)


def test_chord_within_matches_the_distance_from_the_origin(rng):
    """The division-free certificate test (engine.kernels.angles.chord_within) agrees with the segment's
    distance from the origin computed in NumPy, away from the boundary (|distance^2 - r2| > 1e-9)."""
    import taichi as ti

    from engine import backend
    from engine.kernels.angles import chord_within

    backend.ensure("cpu", "f64")
    n = 4000
    a, b = rng.standard_normal((2, n, 2))
    b[:20] = a[:20]  # degenerate chords: a point
    b[20:40] = -a[20:40]  # through the origin
    r2 = rng.uniform(0.0, 1.0, n)
    a_nd, b_nd, r_nd = ti.ndarray(ti.f64, (n, 2)), ti.ndarray(ti.f64, (n, 2)), ti.ndarray(ti.f64, n)
    out = ti.ndarray(ti.i32, n)
    a_nd.from_numpy(a)
    b_nd.from_numpy(b)
    r_nd.from_numpy(r2)

    @ti.kernel
    def within(a: ti.types.ndarray(), b: ti.types.ndarray(), r2: ti.types.ndarray(), out: ti.types.ndarray()):
        for i in range(out.shape[0]):
            out[i] = ti.select(chord_within(a[i, 0], a[i, 1], b[i, 0], b[i, 1], r2[i]), 1, 0)

    within(a_nd, b_nd, r_nd, out)
    d = b - a
    dd = np.sum(d * d, -1)
    t = np.clip(np.divide(-np.sum(a * d, -1), dd, out=np.zeros(n), where=dd > 0), 0.0, 1.0)
    dist2 = np.sum((a + t[:, None] * d) ** 2, -1)
    clear = np.abs(dist2 - r2) > 1e-9
    np.testing.assert_array_equal(out.to_numpy()[clear].astype(bool), (dist2 <= r2)[clear])
    assert clear.sum() > 0.99 * n

def test_f32_runs_close_to_f64(shell_states):
    a = simulate(*shell_states, dt=0.01, duration=10.0, precision="f64")
    b = simulate(*shell_states, dt=0.01, duration=10.0, precision="f32")
    np.testing.assert_allclose(b.q, a.q, atol=1e-3)
    assert np.all(b.energy_error_max < 0.02)


@pytest.mark.parametrize("energy", [0.6, pytest.param(1.2, marks=pytest.mark.slow)])
def test_f32_keeps_zero_momenta_over_long_runs(energy):
    """In f32, L and P random-walk with round-off (|L| ~ 1e-4 after 2.5e7 steps without a correction,
    1e-2 after 2e8); the projection at every diagnostics point keeps both below 1e-5, and the energy
    error at the f64 level (the centre of mass no longer wanders off).  f64 needs no projection."""
    prm = Parameters()
    q, v, _ = initial.rescale_to_energy(prm, "normal_modes", [[1.3] * 3], [[0, np.pi / 8, 0]], [energy])
    q, v, _, _ = initial.replicas(prm, q, v, 16)
    runs = {}
    for precision in ("f32", "f64"):
        ens = Ensemble(prm, q, v, dt=0.01, precision=precision)
        ens.advance(20_000_000)
        runs[precision] = ens.result()
    f32 = runs["f32"]
    assert f32.ok.all()
    assert f32.angular_momentum_max.max() < 1e-5 and f32.linear_momentum_max.max() < 1e-5
    np.testing.assert_allclose(model.angular_momentum(prm, f32.q, f32.v), 0, atol=1e-5)
    assert np.median(f32.energy_error_max) < 1.5 * np.median(runs["f64"].energy_error_max)
    assert runs["f64"].angular_momentum_max.max() < 1e-11


def test_momentum_drift_is_flagged_and_excluded(paper):
    """A trajectory whose L has moved 0.01 from its initial value (here: the initial value in its
    checkpoint altered) is flagged MOMENTUM_DRIFT and left out of its group's statistics; a state that
    rotates rigidly from the start (L0 != 0) is not flagged, since only the drift counts."""
    from engine.tables import group_tables

    q, v, _, _ = initial.energy_shell(paper, 0.5, 4, seed=3)
    ens = Ensemble(paper, q, v, dt=0.01)
    ckpt = ens.checkpoint()
    ckpt.diag[0, 4, 1] += 0.01  # trajectory 1 (iteration 0, lane 1): L0 said to be 0.01
    ens.restore(ckpt)
    ens.advance(10_000)
    res = ens.result()
    assert res.status[1] & Status.MOMENTUM_DRIFT and (res.status[[0, 2, 3]] == 0).all()
    assert "drifted" in Status.describe(res.status[1])
    tables = group_tables(res, ens.accumulators(), ens.observers, np.zeros(4, int), np.arange(4), np.full(4, 0.5))
    assert tables.summary.n_excluded[0] == 1
    spin = model.equilibrium_positions(paper)
    turning = simulate(spin, 0.5 * np.stack([-spin[..., 1], spin[..., 0]], axis=-1), dt=0.01, duration=100.0)
    assert turning.status[0] == 0 and abs(model.angular_momentum(paper, spin, 0.5 * np.stack(
        [-spin[..., 1], spin[..., 0]], axis=-1))[0]) > 0.1


def test_an_unnamed_schedule_is_the_one_measured_faster_here(tmp_path, monkeypatch):
    """engine.calibration: a CPU ensemble that names no schedule and is large enough to matter times both
    schedules once, keeps the faster in the cache file with both speeds, and later ensembles (of any
    size) take the cached answer without measuring; a small ensemble before any measurement gets
    pipelined.  A cached answer is obeyed whichever it is (the schedules give the same bits); a damaged
    one is measured again."""
    import json

    from engine import calibration

    monkeypatch.setenv("THREEBODY_CACHE", str(tmp_path))
    monkeypatch.setattr(calibration, "CALIBRATION_TRAJECTORIES", 2048)
    monkeypatch.setattr(calibration, "WORTH_CALIBRATING", 4096)
    monkeypatch.setattr(calibration, "CALIBRATION_STEPS", 100)
    prm = Parameters()
    small = np.repeat(initial.normal_modes(prm, [[1.3, 1.3, 1.3]], [[0.0, np.pi / 8, 0.0]])[0], 64, axis=0)
    assert Ensemble(prm, small, np.zeros_like(small), dt=0.01).schedule == "pipelined"
    assert not calibration.cache_file().exists()
    big = np.repeat(small[:1], 4096, axis=0)
    chosen = Ensemble(prm, big, np.zeros_like(big), dt=0.01).schedule
    (entry,) = json.loads(calibration.cache_file().read_text()).values()
    assert entry["schedule"] == chosen == max(entry["steps_per_s"], key=entry["steps_per_s"].get)
    assert set(entry["steps_per_s"]) == {"pipelined", "sequential"} and min(entry["steps_per_s"].values()) > 0
    other = {"pipelined": "sequential", "sequential": "pipelined"}[chosen]
    key = next(iter(json.loads(calibration.cache_file().read_text())))
    calibration.cache_file().write_text(json.dumps({key: dict(entry, schedule=other)}))
    monkeypatch.setattr(calibration, "measure", lambda *a: pytest.fail("measured again despite the cache"))
    assert Ensemble(prm, small, np.zeros_like(small), dt=0.01).schedule == other
    assert Ensemble(prm, big, np.zeros_like(big), dt=0.01, schedule=chosen).schedule == chosen  # a named one stands
    calibration.cache_file().write_text(json.dumps({key: {"schedule": "bogus"}}))  # a damaged entry is measured again
    monkeypatch.setattr(calibration, "measure", lambda *a: {"pipelined": 1.0, "sequential": 2.0})
    assert Ensemble(prm, big, np.zeros_like(big), dt=0.01).schedule == "sequential"
