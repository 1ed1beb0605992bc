"""Two facts about Taichi 1.7.4's CPU parallel loop that shape the kernel and the benchmark.

1. Blocks of 512: a parallel loop of n < 512 iterations runs on one thread whatever
   ``ti.loop_config(block_dim=...)`` says (engine.ensemble.spread_factor works around it).
2. Late second worker: on the project's VM a launch of a few milliseconds often gains nothing from a
   second thread -- the 12 ms case runs first (in a fresh runtime) and again after the long
   two-thread kernels; benchmarks.throughput.MIN_LAUNCH_WORK gives every timed launch more work.

Each row is a sqrt-chain micro-kernel timed with one and with two threads (each in its own process),
in the order listed.
Run: ``python benchmarks/cpu_scheduler.py``.
"""
import subprocess
import sys

# (iterations, square roots per iteration): 1e8 in all for the block rows
CASES = [(2048, 1000)] + [(n, 10**8 // n) for n in (2, 64, 256, 511, 1024, 4096)] + [(2048, 1000), (2048, 3000)]


def measure(threads: int) -> list[float]:
    """Median milliseconds of each case with ``threads`` CPU threads."""
    import time

    import numpy as np
    import taichi as ti

    ti.init(arch=ti.cpu, log_level=ti.WARN, cpu_max_num_threads=threads)

    @ti.kernel
    def chain(out: ti.types.ndarray(dtype=ti.f64, ndim=1), reps: ti.i32):
        ti.loop_config(block_dim=1)
        for i in range(out.shape[0]):
            s = ti.cast(i, ti.f64)
            for _ in range(reps):
                s = ti.sqrt(s + 1.0)
            out[i] = s

    out = []
    for n, reps in CASES:
        a = ti.ndarray(ti.f64, n)
        chain(a, 10)
        ti.sync()
        times = []
        for _ in range(5):
            t0 = time.perf_counter()
            chain(a, reps)
            ti.sync()
            times.append(time.perf_counter() - t0)
        out.append(1e3 * float(np.median(times)))
    return out


def main():
    runs = {}
    for threads in (1, 2):
        res = subprocess.run([sys.executable, __file__, "--threads", str(threads)], capture_output=True, text=True,
                             check=True)
        runs[threads] = res.stdout.split()[-len(CASES):]
    print(f"{'iterations':>10} {'sqrt each':>10} {'1 thread ms':>12} {'2 threads ms':>13}")
    for (n, reps), one, two in zip(CASES, runs[1], runs[2]):
        print(f"{n:>10} {reps:>10} {one:>12} {two:>13}")


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--threads":
        print(" ".join(f"{t:.1f}" for t in measure(int(sys.argv[2]))))
    else:
        main()
