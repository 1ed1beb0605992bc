"""`threebody bench` runs end to end and reports every engine row and the peers (not a timing test)."""
import json
import subprocess
import sys

import numpy as np


def test_bench_quick_runs_and_writes_json(tmp_path):
    out_json = tmp_path / "bench.json"
    out = subprocess.run([sys.executable, "-m", "engine.cli", "bench", "--quick", "--sizes", "512", "--steps", "200",
                          "--json", str(out_json)], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    result = json.loads(out_json.read_text())
    row = result["rows"][0]
    assert row["N"] == 512
    for key in ("engine f64 euler off", "engine f64 euler msd", "engine f32 euler off", "numpy f64 euler",
                "engine f64 euler off sequential", "engine f64 euler msd sequential"):
        assert row[key] > 0
    assert "engine f64 euler msd: pipelined / sequential" in out.stdout
    assert "engine f64 euler off / numpy f64 euler" in out.stdout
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
