"""Check a GPU arch against the CPU on the same initial conditions (``python -m benchmarks.gpucheck``).

Runs ``n`` trajectories from the energy shell at E = 0.3 (``--model sphere``: microcanonical states at J = 0 on
a sphere of radius 5, through the spherical kernel) for ``duration`` on the CPU (its default lanes) and on
the requested arch (one trajectory per thread) and prints the largest differences of the final state
and of theta1 as one JSON line; exits non-zero if they exceed the tolerance (1e-9 in f64, 1e-3 in f32:
the trajectories are regular at this energy, so differences stay at accumulated round-off).  ``--force``
picks the form of the springs' L / r (engine.kernels.forces) on both arches.  Each arch needs its own Taichi runtime, so the CPU reference runs in a child process.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys

import numpy as np

TOLERANCE = {"f64": 1e-9, "f32": 1e-3}


SPHERE_RADIUS = 5.0


def run(arch: str, precision: str, n: int, duration: float, model: str = "plane",
        force: str = "divide") -> dict[str, np.ndarray]:
    from engine import Parameters, initial, simulate
    from engine.integration import Integration

    prm = Parameters()
    if model == "sphere":  # the spherical kernel (RATTLE) on microcanonical states at J = 0
        from engine import sphere_microcanonical
        from engine.sphere_ensemble import SphereEnsemble

        x, v = sphere_microcanonical.sample(prm, 0.3, n, SPHERE_RADIUS, seed=5)
        ens = SphereEnsemble(prm, x, v, radius=SPHERE_RADIUS,
                             integration=Integration(0.01, "verlet", precision, arch, force=force))
        ens.advance(round(duration / 0.01))
        res = ens.result()
        return {"q": res.x, "theta": res.theta, "status": res.status}
    q, v, _, _ = initial.energy_shell(prm, 0.3, n, seed=5)
    res = simulate(q, v, dt=0.01, duration=duration, arch=arch, precision=precision, force=force)
    return {"q": res.q, "theta": res.theta, "status": res.status}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arch", default="vulkan", choices=["cuda", "vulkan", "cpu"])
    ap.add_argument("--precision", default="f64", choices=["f64", "f32"])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--model", default="plane", choices=["plane", "sphere"], help="the planar kernel or the sphere's")
    ap.add_argument("--force", default="divide", choices=["divide", "rsqrt"], help="the form of the springs' L / r")
    ap.add_argument("--dump", help=argparse.SUPPRESS)  # child mode: write results to this .npz
    args = ap.parse_args(argv)
    if args.dump:
        np.savez(args.dump, **run(args.arch, args.precision, args.n, args.duration, args.model, args.force))
        return 0
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        out = {}
        for arch in ("cpu", args.arch):
            path = f"{tmp}/{arch}.npz"
            subprocess.run([sys.executable, "-m", "benchmarks.gpucheck", "--arch", arch, "--precision", args.precision,
                            "--n", str(args.n), "--duration", str(args.duration), "--model", args.model,
                            "--force", args.force, "--dump", path],
                           check=True)
            out[arch] = dict(np.load(path))
    cpu, gpu = out["cpu"], out[args.arch]
    report = {
        "arch": args.arch, "model": args.model, "precision": args.precision, "force": args.force, "n": args.n,
        "duration": args.duration,
        "max_state_diff": float(np.abs(cpu["q"] - gpu["q"]).max()),
        "max_theta_diff": float(np.abs(cpu["theta"] - gpu["theta"]).max()),
        "flagged": int((gpu["status"] != 0).sum()),
    }
    report["ok"] = bool(report["max_state_diff"] < TOLERANCE[args.precision]
                        and report["max_theta_diff"] < TOLERANCE[args.precision] and report["flagged"] == 0)
    print(json.dumps(report))
    return 0 if report["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
