"""How long a small request from the dashboard takes, submitted to answered, cold and warm.

``python -m benchmarks.request_latency``: a fresh store and a fresh worker (``threebody serve``), then
five requests one after another, each a single orbit (one group, two replicas, T = 1000, the MSD and a
kept series: what "replay this orbit" or a click on a section asks), timed from engine.requests.submit
to the state ``done`` seen on the store, as the jobs page sees it.  The first pays the worker's Taichi
start and kernel compilation (cold); the rest reuse them (warm).  Each request changes the energy so
that no two runs are alike.
"""
from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from engine import requests

STUDY = """[study]
name = "latency"

[initial]
family = "normal_modes"
amplitudes = [1.3, 1.3, 1.3]
phases = [0.0, 0.3927, 0.0]
energy = [{energy}]
replicas = 2

[integrate]
duration = 1000.0

[observe.msd]
segment = 100.0
window = [5.0, 40.0]

[observe.series]
stride = 1.0
groups = 1
capacity = 1024
"""


def main(n: int = 5) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        store = Path(tmp)
        worker = subprocess.Popen([sys.executable, "-m", "engine.cli", "serve", "--store", str(store)],
                                  stderr=subprocess.DEVNULL)
        try:
            times = []
            for i in range(n):
                t = time.perf_counter()
                r = requests.submit(store, STUDY.format(energy=0.5 + 0.01 * i), label=f"latency {i}")
                while requests.read(store, r.id).state not in ("done", "failed"):
                    time.sleep(0.01)
                times.append(time.perf_counter() - t)
                print(f"request {i}: {times[-1]:.2f} s ({requests.read(store, r.id).state})", flush=True)
            print(f"cold {times[0]:.2f} s, warm median {statistics.median(times[1:]):.2f} s")
        finally:
            worker.terminate()
            worker.wait(60)


if __name__ == "__main__":
    main()
