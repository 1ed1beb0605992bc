"""Whether a Python thread can work while the engine's kernel runs in this process.

A thread counts in a pure-Python loop while the main thread sleeps (its speed: sleeping releases the
GIL), then while the main thread advances a real ensemble (engine.Ensemble, 10^5 triangles, the MSD
observable on, f64, all cores to Taichi, or ``--arch cuda``) by a slice of about ``--seconds`` and reads
its result back (on a GPU the launch returns at once, and the wait is in the read-back).  The ratio of
the counts per second is what a fitting thread would get of its speed beside the integration: ~1 where
the launch releases the GIL, ~0 where it holds it for the whole launch.  This
decides where engine.finishing.RowsAhead fits a run's tables while chunks integrate: beside workers in
other processes (Dask), not beside the kernel in this process.

Run: ``python -m benchmarks.gil_during_launch [--arch cpu|cuda|vulkan] [--seconds S] [--json PATH]``
(benchmarks/gpu_check.sh runs it on the GPU).
"""
from __future__ import annotations

import argparse
import json
import threading
import time

from engine import Ensemble, Parameters, initial, machine
from engine import observables as ob
from engine.integration import Integration


def _counting():
    """A thread counting as fast as Python goes; returns (count getter, stop)."""
    count, stop = [0], threading.Event()

    def spin():
        n = 0
        while not stop.is_set():
            n += 1
            if n & 1023 == 0:
                count[0] = n
        count[0] = n

    thread = threading.Thread(target=spin, daemon=True)
    thread.start()

    def finish():
        stop.set()
        thread.join()

    return (lambda: count[0]), finish


def rate_beside(work) -> tuple[float, float]:
    """(counts per second of the thread while ``work()`` runs in this thread, the work's seconds)."""
    read, finish = _counting()
    time.sleep(0.2)  # the thread is counting
    c0, t0 = read(), time.perf_counter()
    work()
    c1, t1 = read(), time.perf_counter()
    finish()
    return (c1 - c0) / (t1 - t0), t1 - t0


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=3.0, help="about how long each measurement runs")
    p.add_argument("--n", type=int, default=100_000, help="triangles in the ensemble")
    p.add_argument("--arch", default="cpu", help="Taichi arch of the ensemble")
    p.add_argument("--json", help="write the figures here")
    args = p.parse_args(argv)

    prm = Parameters()
    q, v, _, _ = initial.energy_shell(prm, 0.5, args.n, seed=1)
    ens = Ensemble(prm, q, v, integration=Integration(0.01, "euler", "f64", args.arch),
                   observe=ob.ObserveConfig(msd=ob.MSDConfig()))

    def advance(steps: int) -> None:
        ens.advance(steps)
        ens.result()  # read back: on a GPU, where the wait for the launch is

    advance(100)  # compiled, warm
    t = time.perf_counter()
    advance(1000)
    steps = max(100, int(1000 * args.seconds / (time.perf_counter() - t)) // 100 * 100)

    alone, _ = rate_beside(lambda: time.sleep(args.seconds))
    kernel, took = rate_beside(lambda: advance(steps))
    out = {"machine": machine.description(), "arch": args.arch, "n": args.n, "steps": steps,
           "kernel_seconds": round(took, 3), "counts_per_s_beside_sleep": alone,
           "counts_per_s_beside_kernel": kernel, "share_beside_kernel": kernel / alone}
    print(f"a Python thread beside a {took:.2f} s kernel launch ({args.n} triangles, {steps} steps): "
          f"{kernel:.3g} counts/s against {alone:.3g} beside a sleep: {100 * kernel / alone:.2f}% of its speed")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)
    return out


if __name__ == "__main__":
    main()
