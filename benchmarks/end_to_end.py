"""``threebody bench --end-to-end``: a whole study (plan, integration, checkpoints, fits, store) beside
the kernel alone on the same trajectories, at several sizes.

The study is the phase map of ``studies/phase_map_gpu.toml`` cut to a CPU: an (E, phase difference)
grid of N cells, one replica each, T = 200 (2e4 steps of dt = 0.01), MSD segments of 40 with the fit
window [2, 20], Lyapunov on, one chunk; each size runs twice, asking of the MSD what the map study asks
(``map``: the MSD alone) and every default (``paper``: 8 moments, the bilinear fit, every S_q row),
side by side (:data:`REQUESTS`).  Each size runs as ``threebody run`` in a fresh process, so
its peak resident memory is its own; the kernel-only figure integrates the same initial states with
the same observers in one launch, in this process.  Reported per size: the wall time of each phase
(from the run's manifest), end-to-end and kernel-only triangle-steps/s and their ratio, checkpoint
bytes written, peak RSS against the device state (N x bytes per trajectory).
"""
from __future__ import annotations

import json
import math
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

STUDY = """# written by threebody bench --end-to-end
[study]
name = "e2e_{n}"
description = "end-to-end benchmark: a {ne} x {np_} phase map, T = 200"

[initial]
family = "normal_modes"
amplitudes = [1.3, 1.3, 1.3]
phases = [0.0, 0.0, 0.0]
replicas = 1
seed = 3
energy_along_ray = "closed_form"

[[initial.grid]]
parameter = "energy"
start = 0.05
stop = 1.5
num = {ne}

[[initial.grid]]
parameter = "phase_difference"
start = 0.0
stop = 3.141592653589793
num = {np_}

[integrate]
dt = 0.01
duration = 200.0

[observe.msd]
segment = 40.0
window = [2.0, 20.0]
{msd_request}

[observe.lyapunov]

[run]
chunk_size = 4194304
n_boot = 50
"""


REQUESTS = {"map": 'moments = [2.0]\nrows = "msd"\n', "paper": ""}
"""What the study asks of the MSD observable: ``map`` as studies/phase_map_gpu.toml does (the MSD alone,
msd rows of the MSD only), ``paper`` every default (8 moments, the bilinear zeta fit, every S_q row)."""


def grid_shape(n: int) -> tuple[int, int]:
    """(energies, phase differences) with product n, as square as n allows (n a power of 10 here)."""
    ne = 10 ** (round(math.log10(n)) // 2)
    return ne, n // ne


def study_text(n: int, request: str = "map", duration: float = 200.0) -> str:
    """The study file of the N-cell map (:data:`STUDY`, :func:`grid_shape`), asking of the MSD what
    ``request`` names (:data:`REQUESTS`), over ``duration``."""
    ne, np_ = grid_shape(n)
    return STUDY.format(n=n, ne=ne, np_=np_, msd_request=REQUESTS[request]).replace(
        "duration = 200.0", f"duration = {duration!r}")


def kernel_only(study_path: Path) -> float:
    """Triangle-steps/s of one launch over the whole duration, same initial states and observers."""
    from engine import Ensemble, study as study_mod
    from engine.plan import plan

    st = study_mod.load(study_path)
    p = plan(st)
    it = st.integrate
    ens = Ensemble(st.params(), p.q, p.v, dt=it.dt, integrator=it.integrator, precision=it.precision,
                   sample_stride=it.sample_stride, observe=st.observe_config())
    ens.advance(it.sample_stride)  # compile and warm up
    t = time.perf_counter()
    ens.advance(it.n_steps - it.sample_stride)
    ens.result()
    return p.n_trajectories * (it.n_steps - it.sample_stride) / (time.perf_counter() - t)


def one_size(n: int, folder: Path, store: Path, request: str = "map") -> dict:
    from engine import study as study_mod
    from engine.store import Store

    path = folder / f"e2e_{n}.toml"
    path.write_text(study_text(n, request))
    t = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "engine.cli", "run", str(path), "--store", str(store), "--quiet"],
                         capture_output=True, text=True)
    elapsed = time.perf_counter() - t
    if out.returncode != 0:
        from engine.errors import RunError

        lines = out.stderr.strip().splitlines() or ["no message"]
        raise RunError(f"bench --end-to-end: the study of {n} cells failed: {lines[-1].removeprefix('threebody: error: ')}")
    rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024  # sizes run smallest first
    st = study_mod.load(path)
    s = Store(store)
    m = s.manifest(*s.find_run(f"e2e_{n}"))
    steps = n * st.integrate.n_steps
    device = n * st.observe_config().build(st.integrate.sample_dt, st.params()).bytes_per_trajectory()
    kernel = kernel_only(path)
    return {"N": n, "msd": request, "phases_s": m.phases, "wall_s": m.wall_s, "process_s": elapsed,
            "end_to_end_steps_per_s": steps / m.wall_s, "kernel_steps_per_s": kernel,
            "ratio": steps / m.wall_s / kernel, "checkpoint_bytes": m.checkpoint_bytes or 0,
            "peak_rss_bytes": rss, "device_bytes": device, "rss_over_device": rss / device}


def format_table(rows: list[dict]) -> str:
    head = ["N", "msd", "plan", "integrate", "checkpoint", "fit", "store", "wall", "e2e steps/s", "kernel steps/s",
            "e2e/kernel", "ckpt MB", "peak RSS MB", "RSS/device"]
    lines = [" ".join(f"{h:>13}" for h in head)]
    for r in rows:
        ph = r["phases_s"]
        cells = [f"{r['N']:.0e}", r.get("msd", "paper")] + [f"{ph.get(p, 0):.1f}" for p in ("plan", "integrate", "checkpoint", "fit", "store")]
        cells += [f"{r['wall_s']:.1f}", f"{r['end_to_end_steps_per_s']:.3g}", f"{r['kernel_steps_per_s']:.3g}",
                  f"{r['ratio']:.2f}", f"{r['checkpoint_bytes'] / 1e6:.0f}", f"{r['peak_rss_bytes'] / 1e6:.0f}",
                  f"{r['rss_over_device']:.2f}"]
        lines.append(" ".join(f"{c:>13}" for c in cells))
    return "\n".join(lines)


def main(args) -> int:
    from engine.errors import StoreError

    sizes = args.sizes or [10_000, 100_000, 1_000_000]
    if args.keep and Path(args.keep).exists() and not Path(args.keep).is_dir():
        raise StoreError(f"--keep {args.keep}: not a directory (a store to keep the runs in)")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        store = Path(args.keep) if args.keep else Path(tmp) / "store"
        for n in sorted(sizes):
            for request in args.msd_requests or ["map", "paper"]:
                rows.append(one_size(n, Path(tmp), store, request))
                print(format_table(rows[-1:]).splitlines()[-1] if len(rows) > 1 else format_table(rows), flush=True)
    print()
    print(format_table(rows))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"rows": rows}, f, indent=2)
    return 0
