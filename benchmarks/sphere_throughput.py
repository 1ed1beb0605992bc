"""The spherical kernel's throughput beside the planar kernel's, in the same run
(``python -m benchmarks.sphere_throughput [--n 16384] [--json out.json]``).

Both integrate N microcanonical states (the plane's at L = 0, the sphere's at J = 0, R = 5, E = 1) with
velocity Verlet (the sphere: RATTLE, its constrained form) at dt = 0.01, sample stride 10, in f64 and
f32, with no observer and with the orientation's MSD (q = 2) plus, on the sphere, the swim.  The step on
the sphere does three more square roots and six more divisions (the drift multiplier and the tangent
projection of every mass) on nine components instead of six.
"""
from __future__ import annotations

import argparse
import json
import platform
import time


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=16384)
    ap.add_argument("--steps", type=int, default=20_000)
    ap.add_argument("--json")
    args = ap.parse_args(argv)
    from engine import Ensemble, Parameters, microcanonical, sphere_microcanonical
    from engine import observables as ob
    from engine.sphere_ensemble import SphereEnsemble

    prm = Parameters()
    q, v = microcanonical.sample(prm, 1.0, args.n, seed=1)
    x, u = sphere_microcanonical.sample(prm, 1.0, args.n, 5.0, seed=1)
    msd = ob.MSDConfig(moments=(2.0,), segment=1000.0)
    rows = []
    for prec in ("f64", "f32"):
        for observers in ("none", "msd q=2 (+ swim)"):
            on = observers != "none"
            for model in ("plane", "sphere"):
                if model == "plane":
                    ens = Ensemble(prm, q, v, dt=0.01, integrator="verlet", precision=prec,
                                   observe=ob.ObserveConfig(msd=msd if on else None))
                else:
                    ens = SphereEnsemble(prm, x, u, radius=5.0, dt=0.01, precision=prec,
                                         observe=ob.ObserveConfig(msd=msd if on else None,
                                                                  swim=ob.SwimConfig(segment=1000.0) if on else None))
                ens.advance(1000)  # compile and warm
                t = time.perf_counter()
                ens.advance(args.steps)
                ens.accumulators()
                rate = args.n * args.steps / (time.perf_counter() - t)
                rows.append({"model": model, "precision": prec, "observers": observers, "N": args.n,
                             "steps_per_s": rate})
                print(json.dumps(rows[-1]), flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"machine": platform.processor() or platform.machine(), "rows": rows}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
