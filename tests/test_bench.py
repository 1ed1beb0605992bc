"""`threebody bench` runs end to end and reports every engine row and the peers (not a timing test)."""
import json
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest


def test_bench_quick_runs_and_writes_json(tmp_path):
    out_json = tmp_path / "bench.json"
    out = subprocess.run([sys.executable, "-m", "engine.cli", "bench", "--quick", "--sizes", "512", "--steps", "200",
                          "--json", str(out_json)], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    result = json.loads(out_json.read_text())
    row = result["rows"][0]
    assert row["N"] == 512
    for key in ("engine f64 euler off", "engine f64 euler msd", "engine f64 euler msd q=2", "engine f32 euler off",
                "numpy f64 euler", "numba f64 euler", "jax f64 euler", "jax f64 euler msd q=2",
                "engine f64 euler off sequential", "engine f64 euler msd sequential"):
        assert row[key] > 0
    assert "engine f64 euler msd: pipelined / sequential" in out.stdout
    assert "engine f64 euler off / numpy f64 euler" in out.stdout
    assert "engine f64 euler msd q=2 / jax f64 euler msd q=2" in out.stdout
    assert result["bytes_per_trajectory"]["msd"] < 4096
    assert result["divider_peak"]["f32"] > result["divider_peak"]["f64"] > 0
    assert result["rsqrt_peak"]["f64"] > 0 and result["rsqrt_peak"]["f32"] > 0
    for energy, check in result["precision"].items():  # f32 against f64 on the same initial conditions
        lo, hi = check["f64"][1], check["f64"][2]
        assert lo < check["f64"][0] < hi and check["f32"][0] > 0
        assert check["agree"] == (lo <= check["f32"][0] <= hi)


def test_a_reinitialised_taichi_gets_new_kernels():
    """Switching the thread count re-initialises Taichi; kernels compiled for the old program must not be
    reused even when the new program gets the old one's id (that gave "argument not found" in the bench)."""
    from engine import Ensemble, Parameters, backend, initial

    q, v = initial.normal_modes(Parameters(), [[0.1, 0.1, 0.1]] * 4, [[0, 1, 2]] * 4)
    keys = []
    for threads in (1, None, 1):
        ens = Ensemble(Parameters(), q, v, dt=0.01, threads=threads)
        ens.advance(20)
        keys.append(backend.program_key())
        assert np.isfinite(ens.result().theta).all()
    assert len(set(keys)) == 3


def test_the_jax_peer_integrates_the_same_step_and_measures_the_same_msd():
    """The JAX peer (Jacobi coordinates) against the NumPy peer (Cartesian): the same symplectic Euler
    step, so after 500 steps the Jacobi vectors agree to 1e-12 (measured 4e-15); with theta1 and the
    segment MSD on, theta1 and the per-lag sums equal a NumPy loop written from the definition (the
    signed angle between successive r12, segments restarting every 50 samples) to 1e-12 relative."""
    from benchmarks.peers import jax_euler_factory, numpy_euler, to_jacobi
    from engine import Parameters, initial

    peer = jax_euler_factory()
    q, v, _, _ = initial.energy_shell(Parameters(), 0.5, 64, seed=1)
    rho, pi = peer.euler(q, v, 0.01, 500)
    q_ref, v_ref = numpy_euler(q, v, 0.01, 500)
    np.testing.assert_allclose(rho, to_jacobi(q_ref), rtol=0, atol=1e-12)
    np.testing.assert_allclose(pi, to_jacobi(v_ref), rtol=0, atol=1e-12)

    stride, segment, lags, samples = 10, 50, [1, 2, 4, 8, 16, 32, 49], 120
    _, _, theta, sums = peer.euler_msd(q, v, 0.01, samples, stride, segment, lags)
    x, u = q.copy(), v.copy()
    expected, origin, tau, ref = np.zeros(len(q)), np.zeros(len(q)), 0, np.zeros((len(q), len(lags)))
    for _ in range(samples):
        a = x[:, 0] - x[:, 1]
        x, u = numpy_euler(x, u, 0.01, stride)
        b = x[:, 0] - x[:, 1]
        expected += np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], (a * b).sum(axis=1))
        tau += 1
        if tau in lags:
            ref[:, lags.index(tau)] += (expected - origin) ** 2
        if tau == segment:
            origin, tau = expected.copy(), 0
    np.testing.assert_allclose(theta, expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sums, ref, rtol=1e-12)
    assert np.abs(expected).max() > 0.01  # the triangles turned: the comparison is not of zeros


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="reads /proc (Linux)")
def test_the_memory_timeline_finds_the_runs_peak():
    """benchmarks.memory_timeline on a 100-cell map: the peak (the high-water mark) is at least every
    sample and within 64 MiB of the largest (a 100-cell run has no large transient between two samples),
    the samples cover the plan (imports and Taichi: over 100 MiB) and the end, and the device state is
    N x the observers' bytes per trajectory."""
    from benchmarks.end_to_end import study_text
    from benchmarks.memory_timeline import timeline
    from engine import study as study_mod

    r = timeline(100, 40.0)
    largest = max(rss for _, rss in r["samples"])
    assert 100 < largest <= r["peak_MiB"] <= largest + 64
    assert r["phase_peaks_MiB"]["plan"] is not None and r["samples"][-1][0] > sum(r["phases_s"].values())
    st = study_mod.parse(tomllib.loads(study_text(100)))
    per_trajectory = st.observe_config().build(st.integrate.sample_dt, st.params()).bytes_per_trajectory()
    assert r["device_MiB"] == pytest.approx(100 * per_trajectory / 2**20)


def test_the_end_to_end_bench_brackets_the_run_with_the_kernel_alone(tmp_path):
    """`threebody bench --end-to-end` on a 100-cell map: the run stored, its phases and peak (its own,
    from wait4: a process that imported the engine and Taichi holds more than 50 MB), and the kernel alone
    timed in fresh processes just before and just after it, the ratio taken against their mean (not a
    timing test: only that every figure is there and consistent)."""
    out_json = tmp_path / "e2e.json"
    out = subprocess.run([sys.executable, "-m", "engine.cli", "bench", "--end-to-end", "--sizes", "100", "--msd-requests",
                          "map", "--keep", str(tmp_path / "store"), "--json", str(out_json)], capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr
    row, = json.loads(out_json.read_text())["rows"]
    assert row["N"] == 100 and row["msd"] == "map" and set(row["phases_s"]) >= {"plan", "integrate", "fit", "store"}
    before, after = row["kernel_before_steps_per_s"], row["kernel_after_steps_per_s"]
    assert before > 0 and after > 0 and row["kernel_steps_per_s"] == pytest.approx((before + after) / 2)
    assert row["kernel_drift"] == pytest.approx((after - before) / row["kernel_steps_per_s"])
    assert row["ratio"] == pytest.approx(row["end_to_end_steps_per_s"] / row["kernel_steps_per_s"])
    assert 50e6 < row["peak_rss_bytes"] < 2e9 and row["device_bytes"] > 0
    assert row["host_wall_s"] == pytest.approx(row["wall_s"] - row["phases_s"]["integrate"] - row["phases_s"]["checkpoint"])
    assert 0 < row["host_wall_s"] < row["wall_s"]
    assert list((tmp_path / "store" / "e2e_100").glob("*/summary.parquet"))
    assert "kernel drift" in out.stdout
