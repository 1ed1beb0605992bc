#!/usr/bin/env bash
# GPU check, under 5 minutes on one NVIDIA H100: correctness against the CPU on 1e3 trajectories, then
# throughput at 1e6 trajectories in f64 and f32 (symplectic Euler, MSD and moments on).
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
fi
