"""``threebody bench --end-to-end``: a whole study (plan, integration, checkpoints, fits, store) beside
the kernel alone on the same trajectories, at several sizes.

The study is the phase map of ``studies/phase_map_gpu.toml`` cut to a CPU: an (E, phase difference)
grid of N cells, one replica each, T = 200 (2e4 steps of dt = 0.01), MSD segments of 40 with the fit
window [2, 20], Lyapunov on, one chunk; each size runs twice, asking of the MSD what the map study asks
(``map``: the MSD alone) and every default (``paper``: 8 moments, the bilinear fit, every S_q row),
side by side (:data:`REQUESTS`).  Each size runs as ``threebody run`` in a fresh process, so
its peak resident memory is its own (``wait4``'s, from this small parent).  The kernel-only figure
integrates the same initial states with the same observers in one launch of :data:`KERNEL_SHARE` of the
steps, in a fresh process just before the run and again just after it: the VM's speed drifts by more
than the 10% the ratio is judged by over minutes, so the ratio is taken against the mean of the two,
and their spread says how far the machine moved meanwhile.  Reported per size: the wall time of each
phase (from the run's manifest: fit and store overlap, each counted busy) and the host phases' wall
time (the run's wall time less its integration and checkpoints), end-to-end and kernel-only
triangle-steps/s and their ratio, the kernel's drift, checkpoint bytes written, peak RSS against the
device state (N x bytes per trajectory).
"""
from __future__ import annotations

import json
import math
import os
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


KERNEL_SHARE = 0.25
"""Share of the study's steps in each kernel-only launch (before and after the run): once compiled, the
kernel's rate does not depend on the launch's length, and the two launches together cost half the run's
integration instead of one whole one."""


def kernel_only(study_path: Path, share: float = 1.0) -> float:
    """Triangle-steps/s of one launch over ``share`` of the duration (whole sample strides), same initial
    states and observers, after a first stride that compiles and warms up."""
    from engine import Ensemble, study as study_mod
    from engine.plan import plan

    st = study_mod.load(study_path)
    p = plan(st)
    it = st.integrate
    ens = Ensemble(st.params(), p.q, p.v, dt=it.dt, integrator=it.integrator, precision=it.precision,
                   sample_stride=it.sample_stride, observe=st.observe_config())
    ens.advance(it.sample_stride)  # compile and warm up
    strides = max(1, round(share * (it.n_steps - it.sample_stride) / it.sample_stride))
    t = time.perf_counter()
    ens.advance(strides * it.sample_stride)
    ens.result()
    return p.n_trajectories * strides * it.sample_stride / (time.perf_counter() - t)


def _child(args: list[str], what: str) -> tuple[str, int]:
    """Run ``python args`` in a fresh process: (its stdout, its own peak resident bytes from ``wait4``);
    RunError with the last line of its stderr if it fails."""
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        child = subprocess.Popen([sys.executable, *args], stdout=out, stderr=err, text=True)
        try:
            _, status, usage = os.wait4(child.pid, 0)
        except BaseException:  # Ctrl-C: the child goes too
            child.kill()
            child.wait()
            raise
        child.returncode = os.waitstatus_to_exitcode(status)  # reaped here: Popen is told, not asked
        out.seek(0), err.seek(0)
        if child.returncode != 0:
            from engine.errors import RunError

            lines = err.read().strip().splitlines() or ["no message"]
            raise RunError(f"bench --end-to-end: {what} failed: {lines[-1].removeprefix('threebody: error: ')}")
        return out.read(), usage.ru_maxrss * 1024


def kernel_in_a_fresh_process(study_path: Path, share: float) -> float:
    """:func:`kernel_only` in a process of its own (this one stays small, so the run's peak is its own)."""
    text, _ = _child(["-m", "benchmarks.end_to_end", "--kernel-only", str(study_path), "--share", str(share)],
                     f"the kernel alone on {study_path.name}")
    return float(text.strip().splitlines()[-1])


def one_size(n: int, folder: Path, store: Path, request: str = "map") -> dict:
    from engine import study as study_mod
    from engine.store import Store

    path = folder / f"e2e_{n}.toml"
    path.write_text(study_text(n, request))
    before = kernel_in_a_fresh_process(path, KERNEL_SHARE)
    t = time.perf_counter()
    _, rss = _child(["-m", "engine.cli", "run", str(path), "--store", str(store), "--quiet"], f"the study of {n} cells")
    elapsed = time.perf_counter() - t
    after = kernel_in_a_fresh_process(path, KERNEL_SHARE)
    st = study_mod.load(path)
    s = Store(store)
    m = s.manifest(*s.find_run(f"e2e_{n}"))
    steps = n * st.integrate.n_steps
    device = n * st.observe_config().build(st.integrate.sample_dt, st.params()).bytes_per_trajectory()
    kernel = (before + after) / 2
    host = m.wall_s - m.phases["integrate"] - m.phases["checkpoint"]  # the phases overlap: their sum is more
    return {"N": n, "msd": request, "phases_s": m.phases, "wall_s": m.wall_s, "host_wall_s": host, "process_s": elapsed,
            "end_to_end_steps_per_s": steps / m.wall_s, "kernel_steps_per_s": kernel,
            "kernel_before_steps_per_s": before, "kernel_after_steps_per_s": after,
            "kernel_drift": (after - before) / kernel, "ratio": steps / m.wall_s / kernel,
            "checkpoint_bytes": m.checkpoint_bytes or 0, "peak_rss_bytes": rss, "device_bytes": device,
            "rss_over_device": rss / device}


def format_table(rows: list[dict]) -> str:
    head = ["N", "msd", "plan", "integrate", "checkpoint", "fit", "store", "host wall", "wall", "e2e steps/s",
            "kernel steps/s", "kernel drift", "e2e/kernel", "ckpt MB", "peak RSS MB", "RSS/device"]
    lines = [" ".join(f"{h:>13}" for h in head)]
    for r in rows:
        ph = r["phases_s"]
        cells = [f"{r['N']:.0e}", r.get("msd", "paper")] + [f"{ph.get(p, 0):.1f}" for p in ("plan", "integrate", "checkpoint", "fit", "store")]
        cells += [f"{r['host_wall_s']:.1f}", f"{r['wall_s']:.1f}", f"{r['end_to_end_steps_per_s']:.3g}",
                  f"{r['kernel_steps_per_s']:.3g}", f"{r['kernel_drift']:+.0%}", f"{r['ratio']:.2f}",
                  f"{r['checkpoint_bytes'] / 1e6:.0f}", f"{r['peak_rss_bytes'] / 1e6:.0f}", f"{r['rss_over_device']:.2f}"]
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


if __name__ == "__main__":  # the kernel alone in a fresh process (kernel_in_a_fresh_process)
    import argparse

    parser = argparse.ArgumentParser(description="triangle-steps/s of the kernel alone on a study's initial states")
    parser.add_argument("--kernel-only", type=Path, required=True, metavar="STUDY")
    parser.add_argument("--share", type=float, default=1.0, help="share of the study's steps in the timed launch")
    cli = parser.parse_args()
    print(kernel_only(cli.kernel_only, cli.share))
