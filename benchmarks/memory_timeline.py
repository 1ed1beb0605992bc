"""Resident memory of a 10^6-cell map's run over time: where its peak is.

``python -m benchmarks.memory_timeline [--cells N] [--duration T] [--json PATH]`` runs the end-to-end
bench's map study (benchmarks.end_to_end.STUDY, the MSD alone) as ``threebody run`` in a fresh process,
samples its resident set (VmRSS) and its high-water mark (VmHWM) every 50 ms from /proc, and reports, per
phase of the run's manifest (plan, integrate, fit + store, the end: the summary printed), the largest
sample, beside the peak (the last high-water mark read, within 50 ms of the exit) and the device state (N
x bytes per trajectory).  The operating system's ``ru_maxrss`` of the child is recorded too: it also
counts the parent's peak at the fork (Linux keeps the pre-exec image's), so it is the run's only from a
small parent, as here.  The phases are placed on the process's clock from the manifest's phase times, counted from
the first sample above 100 MiB (the imports' end, within about half a second).  Linux only (it reads /proc).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.end_to_end import study_text


def _rss_mib(pid: int) -> tuple[float, float] | None:
    """(VmRSS, VmHWM) of process ``pid`` in MiB; None once it is exiting (its memory gone) or gone."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return None
    if "VmHWM:" not in status:
        return None
    return tuple(int(status.split(key)[1].split()[0]) / 1024 for key in ("VmRSS:", "VmHWM:"))


def timeline(cells: int, duration: float) -> dict:
    """The run's samples ((seconds, VmRSS MiB)), its peak, and the largest sample of each phase."""
    with tempfile.TemporaryDirectory() as folder:
        return _timeline(Path(folder), cells, duration)


def _timeline(folder: Path, cells: int, duration: float) -> dict:
    from engine import study as study_mod
    from engine.store import Store

    path = folder / "map.toml"
    path.write_text(study_text(cells, duration=duration))
    run = subprocess.Popen([sys.executable, "-m", "engine.cli", "run", str(path), "--store", str(folder / "store"),
                            "--quiet"], stdout=subprocess.DEVNULL)
    start, samples, peak = time.time(), [], 0.0
    while True:
        pid, status, usage = os.wait4(run.pid, os.WNOHANG)
        if pid:
            break
        read = _rss_mib(run.pid)
        if read is not None:
            samples.append((time.time() - start, read[0]))
            peak = max(peak, read[1])
        time.sleep(0.05)
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"memory_timeline: threebody run failed (exit {os.waitstatus_to_exitcode(status)})")
    st = study_mod.load(path)
    store = Store(folder / "store")
    m = store.manifest(*store.find_run(st.study.name))
    device = cells * st.observe_config().build(st.integrate.sample_dt, st.params()).bytes_per_trajectory() / 2**20
    first = next((s for s, rss in samples if rss > 100), 0.0)  # the imports' end: the phases count from it
    ends = first + np.cumsum([m.phases["plan"], m.phases["integrate"], m.phases["fit"] + m.phases["store"]])
    edges = [0.0, *ends, float("inf")]
    peaks = {phase: max((r for s, r in samples if lo <= s < hi), default=None)
             for phase, lo, hi in zip(("plan", "integrate", "fit_store", "end"), edges[:-1], edges[1:])}
    return {"cells": cells, "duration": duration, "device_MiB": device, "peak_MiB": peak,
            "peak_over_device": peak / device, "ru_maxrss_MiB": usage.ru_maxrss / 1024, "phase_peaks_MiB": peaks,
            "phases_s": m.phases, "samples": samples}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, default=1_000_000)
    parser.add_argument("--duration", type=float, default=40.0)
    parser.add_argument("--json", help="write the result (with every sample) here")
    args = parser.parse_args()
    r = timeline(args.cells, args.duration)
    print(f"{r['cells']:.0e} cells, T = {r['duration']:g}: device state {r['device_MiB']:.0f} MiB, peak "
          f"{r['peak_MiB']:.0f} MiB ({r['peak_over_device']:.2f}x; ru_maxrss {r['ru_maxrss_MiB']:.0f} MiB)")
    for phase, mb in r["phase_peaks_MiB"].items():
        print(f"  {phase:10s} largest sample {mb:.0f} MiB" if mb is not None else f"  {phase:10s} -")
    print("  phases (s): " + ", ".join(f"{k} {v:.2f}" for k, v in r["phases_s"].items()))
    if args.json:
        Path(args.json).write_text(json.dumps(r, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
