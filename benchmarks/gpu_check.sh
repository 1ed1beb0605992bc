#!/usr/bin/env bash
# GPU check, under 5 minutes on one NVIDIA H100: correctness against the CPU on 1e3 trajectories, then
# throughput at 1e6 trajectories in f64 and f32 (symplectic Euler, MSD and moments on), and the JAX peer
# (benchmarks/peers.py) on the same GPU where a CUDA-enabled jaxlib is installed.
# Usage: bash benchmarks/gpu_check.sh [cuda|vulkan]   (vulkan runs the correctness part on Mesa lavapipe)
set -euo pipefail
ARCH=${1:-cuda}
PY=${PYTHON:-python}
for prec in f64 f32; do
  $PY -m benchmarks.gpucheck --arch "$ARCH" --precision "$prec" --n 1000 --duration 20
done
if [ "$ARCH" = "cuda" ]; then
  $PY - <<'PY'
import json, time
from engine import Ensemble, Parameters, initial, observables as ob
prm = Parameters()
q, v, _, _ = initial.energy_shell(prm, 0.5, 1_000_000, seed=1)
for prec in ("f64", "f32"):
    for name, cfg in (("off", ob.ObserveConfig(msd=None)), ("msd", ob.ObserveConfig())):
        ens = Ensemble(prm, q, v, dt=0.01, arch="cuda", precision=prec, observe=cfg)
        ens.advance(100)
        ens.result()  # synchronise
        t = time.perf_counter(); ens.advance(10_000); ens.result(); el = time.perf_counter() - t
        print(json.dumps({"arch": "cuda", "precision": prec, "observers": name, "N": 1_000_000,
                          "steps_per_s": 1e6 * 10_000 / el}))
PY
  # the JAX peer on the same GPU, where a CUDA-enabled jaxlib is installed (pip install .[gpu])
  $PY - <<'PY'
import json, time
from benchmarks.peers import jax_euler_factory
from engine import Parameters, initial, observables as ob
peer = jax_euler_factory("gpu")
if peer is None:
    print(json.dumps({"peer": "jax", "skipped": "no CUDA-enabled jaxlib (pip install .[gpu])"}))
else:
    q, v, _, _ = initial.energy_shell(Parameters(), 0.5, 1_000_000, seed=1)
    segment, lags = ob.MSDConfig().segment_and_lags(0.1)
    for name, run in (("off", lambda: peer.euler(q, v, 0.01, 10_000)),
                      ("msd q=2", lambda: peer.euler_msd(q, v, 0.01, 1_000, 10, segment, lags))):
        run()  # compile
        t = time.perf_counter(); run(); el = time.perf_counter() - t
        print(json.dumps({"peer": "jax", "device": "gpu", "precision": "f64", "observers": name, "N": 1_000_000,
                          "steps_per_s": 1e6 * 10_000 / el}))
PY
fi
