#!/usr/bin/env bash
# GPU check, under 5 minutes on one NVIDIA H100: correctness against the CPU on 1e3 trajectories (the
# planar kernel and the sphere's, and the planar kernel with the rsqrt force), then throughput at 1e6
# trajectories in f64 and f32 (symplectic Euler, MSD and moments on, with each form of the force; the
# spherical kernel with the swim), whether a Python thread runs beside a GPU slice (the tables beside the
# integration: benchmarks/gil_during_launch.py), and the JAX peer
# (benchmarks/peers.py) on the same GPU where a CUDA-enabled jaxlib is installed.
# Usage: bash benchmarks/gpu_check.sh [cuda|vulkan]   (vulkan runs the correctness part on Mesa lavapipe)
set -euo pipefail
ARCH=${1:-cuda}
PY=${PYTHON:-python}
for model in plane sphere; do
  for prec in f64 f32; do
    $PY -m benchmarks.gpucheck --arch "$ARCH" --precision "$prec" --n 1000 --duration 20 --model "$model"
  done
done
for prec in f64 f32; do
  $PY -m benchmarks.gpucheck --arch "$ARCH" --precision "$prec" --n 1000 --duration 20 --force rsqrt
done
if [ "$ARCH" = "cuda" ]; then
  $PY - <<'PY'
import json, time
from engine import Ensemble, Parameters, initial, observables as ob
from engine.integration import Integration
prm = Parameters()
q, v, _, _ = initial.energy_shell(prm, 0.5, 1_000_000, seed=1)
for prec in ("f64", "f32"):
    for force in ("divide", "rsqrt"):
        for name, cfg in (("off", ob.ObserveConfig(msd=None)), ("msd", ob.ObserveConfig())):
            ens = Ensemble(prm, q, v, integration=Integration(0.01, "euler", prec, "cuda", force=force), observe=cfg)
            ens.advance(100)
            ens.result()  # synchronise
            t = time.perf_counter(); ens.advance(10_000); ens.result(); el = time.perf_counter() - t
            print(json.dumps({"arch": "cuda", "precision": prec, "force": force, "observers": name, "N": 1_000_000,
                              "steps_per_s": 1e6 * 10_000 / el}))
# the spherical kernel (RATTLE, swim observable on) at 1e6 microcanonical states at J = 0, R = 5
from engine import sphere_microcanonical
from engine.sphere_ensemble import SphereEnsemble
x, u = sphere_microcanonical.sample(prm, 1.0, 1_000_000, 5.0, seed=1)
for prec in ("f64", "f32"):
    ens = SphereEnsemble(prm, x, u, radius=5.0, dt=0.01, arch="cuda", precision=prec,
                         observe=ob.ObserveConfig(msd=ob.MSDConfig(moments=(2.0,)), swim=ob.SwimConfig()))
    ens.advance(100)
    ens.result()
    t = time.perf_counter(); ens.advance(10_000); ens.result(); el = time.perf_counter() - t
    print(json.dumps({"arch": "cuda", "model": "sphere", "precision": prec, "observers": "msd q=2 + swim",
                      "N": 1_000_000, "steps_per_s": 1e6 * 10_000 / el}))
PY
  # whether a Python thread runs while a GPU slice runs in this process (the tables beside the integration)
  $PY -m benchmarks.gil_during_launch --arch cuda --n 1000000 --seconds 2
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
