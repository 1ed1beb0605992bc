"""How long a small request from the dashboard takes, submitted to answered, cold and warm.

``python -m benchmarks.request_latency``: for each kind of request, a fresh store and a fresh worker
(``threebody serve``), then five requests one after another, timed from engine.requests.submit to the
state ``done`` seen on the store, as the pages see it (they poll every dashboard.app.POLL_MS, which
adds up to one poll to what a user waits):

* ``orbit``: one group, two replicas, T = 1000, the MSD and a kept series;
* ``section click``: what a click on a Poincare section asks (engine.explore.section_orbit at the
  slider's shortest T = 1000: one trajectory, the MSD, the Lyapunov exponent and the crossings), each
  at another point of the section;
* ``replay``: "replay this orbit" (engine.orbit_replay) of a replica of a stored run of T = 1000 with
  the MSD, bouts, the Lyapunov exponent and the crossings, each of another replica.

The first request of a worker pays its Taichi start and kernel compilation (cold); the rest reuse them
(warm).  No two requests are alike.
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


SOURCE = """[study]
name = "latency_source"

[initial]
family = "normal_modes"
energy = [0.6]
replicas = 6

[integrate]
duration = 1000.0

[observe.msd]
segment = 100.0

[observe.bouts]

[observe.lyapunov]

[observe.poincare]
"""


def requests_of(kind: str, store: Path, n: int) -> list[tuple[str, str]]:
    """n (study TOML, label) of one kind, all different."""
    from engine import explore, orbit_replay

    if kind == "orbit":
        return [(STUDY.format(energy=0.5 + 0.01 * i), f"latency {i}") for i in range(n)]
    if kind == "section click":
        return [explore.section_orbit(0.6, 0.2 + 0.1 * i, 1.0 + 0.2 * i, duration=1000.0) for i in range(n)]
    from engine import runner, study
    from engine.store import Store

    path = runner.run(study.parse(study.tomllib.loads(SOURCE)), Store(store), progress=False)
    source = Store(store).manifest(path.parent.name, path.name).study
    return [orbit_replay.replay_study(source, 0, i, f"{path.parent.name}/{path.name}") for i in range(n)]


def timed(kind: str, n: int = 5) -> list[float]:
    with tempfile.TemporaryDirectory() as tmp:
        store = Path(tmp)
        asked = requests_of(kind, store, n)
        worker = subprocess.Popen([sys.executable, "-m", "engine.cli", "serve", "--store", str(store)],
                                  stderr=subprocess.DEVNULL)
        try:
            times = []
            for i, (text, label) in enumerate(asked):
                t = time.perf_counter()
                r = requests.submit(store, text, label=label)
                while requests.read(store, r.id).state not in ("done", "failed"):
                    time.sleep(0.01)
                times.append(time.perf_counter() - t)
                print(f"{kind} {i}: {times[-1]:.2f} s ({requests.read(store, r.id).state})", flush=True)
        finally:
            worker.terminate()
            worker.wait(60)
    return times


def main(n: int = 5) -> None:
    rows = {kind: timed(kind, n) for kind in ("orbit", "section click", "replay")}
    print("| request | cold (first of a fresh worker) | warm (median of the next) |\n|---|---|---|")
    for kind, times in rows.items():
        print(f"| {kind} | {times[0]:.2f} s | {statistics.median(times[1:]):.2f} s ({min(times[1:]):.2f}-{max(times[1:]):.2f}) |")


if __name__ == "__main__":
    main()
