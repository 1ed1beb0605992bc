"""``threebody bench``: the engine and its peers on the same initial conditions and steps, in one run.

Throughput is triangle-steps per second (one full step of one triangle; a 4th-order step counts once).
Peers (benchmarks.peers): a NumPy ensemble integrator vectorised over trajectories, a Numba
``njit(parallel=True)`` one with one trajectory per ``prange`` iteration and a JAX one (``jax.numpy``
over trajectories, ``lax.fori_loop`` over steps, XLA; numba and jax from ``pip install .[bench]``), all
symplectic Euler in f64 with no statistics -- the engine's "observers off" row still unwraps theta
and tracks E, L, P at every sample point, so the comparison favours the peers.  JAX also runs with
theta1 and the segment MSD at q = 2 (``jax f64 euler msd q=2``), beside the engine asked for the same
(``engine f64 euler msd q=2``: moments = [2.0]), the work of a map.
The rows without a schedule are what a user gets (on the CPU, the schedule measured faster on this
machine, engine.calibration); the "pipelined" and "sequential" rows name the lane schedule
(engine.kernels.schedule), the two alternatives measured beside each other; the "rsqrt" rows compute the
springs' L / r without a division (engine.kernels.forces, ``integrate.force``) beside the default's
division.
Each timing is warmed up first and repeated; the median is reported.
"""
from __future__ import annotations

import json
import os
import platform
import resource
import statistics as pystats
import subprocess
import sys
import tempfile
import time

import numpy as np

from engine import Ensemble, Parameters, initial
from engine.integration import Integration
from engine import observables as ob

from .peers import jax_euler_factory, numba_euler_factory, numpy_euler

OBSERVER_SETS = {
    "off": ob.ObserveConfig(msd=None),
    "msd": ob.ObserveConfig(),
    "msd q=2": ob.ObserveConfig(msd=ob.MSDConfig(moments=(2.0,))),
    "msd+rotation": ob.ObserveConfig(rotation=ob.RotationConfig()),
    "msd+ergodicity": ob.ObserveConfig(ergodicity=ob.ErgodicityConfig()),
    "msd+ergodicity+ages": ob.ObserveConfig(ergodicity=ob.ErgodicityConfig(ages=(1e4, 1e5))),
    "msd+bouts+poincare+lyapunov": ob.ObserveConfig(bouts=ob.BoutsConfig(), lyapunov=ob.LyapunovConfig(),
                                                     poincare=ob.PoincareConfig()),
}


# ----------------------------------------------------------------------------- timing

def _median_time(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return pystats.median(times)


def time_jax(peer, q, v, steps, repeat) -> dict:
    """The JAX peer's rows: bare, and with theta1 + the segment MSD at q = 2 on the engine's default lags
    (segment 5000, sampled every 10 steps of 0.01); each compiled for its step count first."""
    cfg = ob.MSDConfig()
    segment, lags = cfg.segment_and_lags(0.1)
    peer.euler(q, v, 0.01, steps)
    bare = len(q) * steps / _median_time(lambda: peer.euler(q, v, 0.01, steps), repeat)
    samples = steps // 10
    peer.euler_msd(q, v, 0.01, samples, 10, segment, lags)
    msd = len(q) * samples * 10 / _median_time(lambda: peer.euler_msd(q, v, 0.01, samples, 10, segment, lags), repeat)
    return {"jax f64 euler": bare, "jax f64 euler msd q=2": msd}


def time_engine(q, v, steps, repeat, integrator="euler", precision="f64", observers="off", threads=None,
                schedule=None, force="divide"):
    prm = Parameters()
    ens = Ensemble(prm, q, v, integration=Integration(0.01, integrator, precision, force=force),
                   observe=OBSERVER_SETS[observers], threads=threads, schedule=schedule)
    ens.advance(10)  # compile + warm-up
    t = _median_time(lambda: ens.advance(steps), repeat)
    return q.shape[0] * steps / t


def compile_times() -> dict:
    """Cold (empty offline cache) and cached compile+first-launch time of the default kernel, each in a
    fresh process so that nothing is reused in memory."""
    code = ("import time, numpy as np; t=time.perf_counter(); from engine import Parameters, initial, Ensemble; "
            "from engine import observables as ob; import taichi as ti; from engine import backend; "
            "q,v=initial.normal_modes(Parameters(), [[0.1,0.1,0.1]], [[0,1,2]]); t0=time.perf_counter(); "
            "e=Ensemble(Parameters(), q, v, dt=0.01, observe=ob.ObserveConfig()); e.advance(10); "
            "print(time.perf_counter()-t0)")
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, TI_OFFLINE_CACHE_FILE_PATH=cache)
        for label in ("cold", "cached"):
            res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600)
            out[label] = float(res.stdout.strip().splitlines()[-1]) if res.returncode == 0 else None
    return out


def divider_peak(precision: str, reps: int = 20000, kind: str = "divider") -> float:
    """The machine's measured peak of L / r per second, all cores, in the engine's SIMD pattern (a runtime
    loop over 16 lanes of independent operands): ``kind`` "divider" is ``c / sqrt(x)``, "rsqrt" the
    engine's reciprocal square root with its Newton steps.  A symplectic Euler step needs three, so
    peak / 3 bounds its steps/s."""
    import taichi as ti

    from engine import backend

    from .peak import build_peak

    backend.ensure("cpu", precision)
    real = ti.f64 if precision == "f64" else ti.f32
    lanes, n = 16, 4096
    kernel = build_peak(real, kind, lanes)
    arr = ti.ndarray(real, (n, lanes))
    arr.from_numpy(np.random.default_rng(0).uniform(0.5, 2.0, (n, lanes)).astype(np.float64 if precision == "f64"
                                                                                   else np.float32))
    kernel(arr, 10)
    ti.sync()

    def run():
        kernel(arr, reps)
        ti.sync()

    return n * lanes * reps / _median_time(run, 3)


def precision_check(energies=(0.6, 0.9), n=128, duration=20000.0) -> dict:
    """alpha [95% bootstrap interval] of one short measurement per energy in f64 and in f32, from the
    same initial conditions (MSD segments of 1000, the default fit window): f32 is only worth its speed
    if the exponent it gives agrees with f64 within the interval."""
    from engine import measure

    prm = Parameters()
    cfg = ob.ObserveConfig(msd=ob.MSDConfig(segment=1000.0))
    out = {}
    for energy in energies:
        q, v, _, _ = initial.energy_shell(prm, energy, n, seed=2)
        row = {}
        for prec in ("f64", "f32"):
            s = measure(q, v, group=np.zeros(n, int), replica=np.arange(n), dt=0.01, duration=duration,
                        observe=cfg, precision=prec).summary
            row[prec] = [float(s.alpha[0]), float(s.alpha_lo[0]), float(s.alpha_hi[0])]
        row["agree"] = bool(row["f64"][1] <= row["f32"][0] <= row["f64"][2])
        out[f"{energy:g}"] = row
    return out


def machine() -> dict:
    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")), cpu)
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(), "platform": platform.platform()}


MIN_LAUNCH_WORK = 20_000_000
"""Triangle-steps per timed launch at least (small N get more steps): on the 2-core VM a launch of a
few milliseconds often runs on one core, because the second Taichi worker thread starts late
(benchmarks/cpu_scheduler.py: a 12 ms kernel of four 3 ms tasks takes 12 ms on two threads in a fresh
runtime).  The runner's launches are seconds long; these are at least ~50 ms."""


def steps_for_size(n: int, steps: int, min_work: int) -> int:
    """``steps``, or more so that n x steps >= min_work; a multiple of the sample stride 10."""
    return max(steps, -(-min_work // (10 * n)) * 10)


def main(args) -> int:
    default_sizes = [1000, 10_000] if args.quick else [1000, 10_000, 100_000]
    sizes = args.sizes or default_sizes
    repeat = min(args.repeat, 2) if args.quick else args.repeat
    min_work = MIN_LAUNCH_WORK // 20 if args.quick else MIN_LAUNCH_WORK
    rows = []
    numba_run, jax_peer = numba_euler_factory(), jax_euler_factory()
    prm = Parameters()
    for n in sizes:
        q, v, _, _ = initial.energy_shell(prm, 0.5, n, seed=1)
        steps = steps_for_size(n, args.steps if not args.quick else min(args.steps, 1000), min_work)
        row = {"N": n, "steps": steps}
        for prec in ("f64", "f32"):
            for integ in ("euler", "verlet", "yoshida4"):
                if args.quick and integ != "euler":
                    continue
                row[f"engine {prec} {integ} off"] = time_engine(q, v, steps, repeat, integ, prec, "off")
            for obs in ("msd", "msd q=2", "msd+rotation", "msd+ergodicity", "msd+ergodicity+ages", "msd+bouts+poincare+lyapunov"):
                if (args.quick and obs in ("msd+rotation", "msd+ergodicity", "msd+ergodicity+ages",
                                           "msd+bouts+poincare+lyapunov")) or \
                        (obs == "msd q=2" and prec == "f32"):
                    continue
                row[f"engine {prec} euler {obs}"] = time_engine(q, v, steps, repeat, "euler", prec, obs)
            for obs in ("off", "msd"):  # both schedules by name, same run (engine.kernels.schedule)
                for schedule in ("pipelined", "sequential"):
                    row[f"engine {prec} euler {obs} {schedule}"] = time_engine(q, v, steps, repeat, "euler", prec, obs,
                                                                               schedule=schedule)
                if not args.quick:  # the force without the divider, beside the division
                    row[f"engine {prec} euler {obs} rsqrt"] = time_engine(q, v, steps, repeat, "euler", prec, obs,
                                                                          force="rsqrt")
        np_steps = max(10, min(steps, int(2e7 / n)))
        row["numpy f64 euler"] = n * np_steps / _median_time(lambda: numpy_euler(q, v, 0.01, np_steps), repeat)
        if numba_run is not None:
            numba_run(q[:8].copy(), v[:8].copy(), 0.01, 10)  # compile
            row["numba f64 euler"] = n * steps / _median_time(lambda: numba_run(q.copy(), v.copy(), 0.01, steps), repeat)
        if jax_peer is not None:
            row.update(time_jax(jax_peer, q, v, steps, repeat))
        rows.append(row)
    # both cores against one in the steady state: the largest size up to 1e5 (1e8 triangle-steps a launch)
    n_threads = max([n for n in sizes if n <= 100_000] or sizes[:1])
    q, v, _, _ = initial.energy_shell(prm, 0.5, n_threads, seed=1)
    steps = steps_for_size(n_threads, args.steps, min_work)
    threads = {"N": n_threads, "1 thread": time_engine(q, v, steps, repeat, threads=1),
               "all threads": time_engine(q, v, steps, repeat, threads=None)}
    result = {"machine": machine(), "steps": args.steps, "min_launch_work": min_work, "repeat": repeat, "rows": rows,
              "threads": threads,
              "bytes_per_trajectory": {k: c.build(0.1, Parameters()).bytes_per_trajectory() for k, c in OBSERVER_SETS.items()},
              "max_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}
    result["precision"] = precision_check(n=32, duration=5000.0) if args.quick else precision_check()
    result["divider_peak"] = {p: divider_peak(p, 2000 if args.quick else 20000) for p in ("f64", "f32")}
    result["rsqrt_peak"] = {p: divider_peak(p, 2000 if args.quick else 20000, "rsqrt") for p in ("f64", "f32")}
    if not args.quick:
        result["compile_s"] = compile_times()
    print(format_table(result))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)
    return 0


def format_table(result: dict) -> str:
    rows = result["rows"]
    keys = [k for k in rows[0] if k not in ("N", "steps")]
    lines = [f"machine: {result['machine']['cpu']} ({result['machine']['cores']} cores); at least {result['steps']} "
             f"steps and {result['min_launch_work']:.0e} triangle-steps per launch, median of {result['repeat']}", "",
             "steps/s".ljust(40) + "".join(f"N={r['N']:<11}" for r in rows),
             "steps per launch".ljust(40) + "".join(f"{r['steps']:<13}" for r in rows)]
    for k in keys:
        lines.append(k.ljust(40) + "".join(f"{r.get(k, float('nan')):<13.3g}" for r in rows))
    lines.append("")
    for peer in ("numpy f64 euler", "numba f64 euler", "jax f64 euler"):
        if peer in rows[0]:
            for k in ("engine f64 euler off", "engine f64 euler msd", "engine f64 euler msd q=2"):
                lines.append(f"{k} / {peer}".ljust(50) + "".join(f"{r[k] / r[peer]:<10.2f}" for r in rows))
    if "jax f64 euler msd q=2" in rows[0]:
        k = "engine f64 euler msd q=2"
        lines.append(f"{k} / jax f64 euler msd q=2".ljust(50)
                     + "".join(f"{r[k] / r['jax f64 euler msd q=2']:<10.2f}" for r in rows))
    for k in ("engine f32 euler off", "engine f32 euler msd"):
        f64 = k.replace("f32", "f64")
        lines.append(f"{k} / {f64}".ljust(50) + "".join(f"{r[k] / r[f64]:<10.2f}" for r in rows))
    for k in ("engine f64 euler off", "engine f64 euler msd", "engine f32 euler off", "engine f32 euler msd"):
        if f"{k} sequential" in rows[0]:
            lines.append(f"{k}: pipelined / sequential".ljust(50)
                         + "".join(f"{r[k + ' pipelined'] / r[k + ' sequential']:<10.2f}" for r in rows))
    for energy, row in result.get("precision", {}).items():
        a64, a32 = row["f64"], row["f32"]
        lines.append(f"alpha at E = {energy}: f64 {a64[0]:.3f} [{a64[1]:.3f}, {a64[2]:.3f}], f32 {a32[0]:.3f} "
                     f"[{a32[1]:.3f}, {a32[2]:.3f}]: {'agree' if row['agree'] else 'DISAGREE'}")
    for key, name in (("divider_peak", "c/sqrt(x)"), ("rsqrt_peak", "rsqrt + Newton")):
        for prec, peak in result.get(key, {}).items():
            bare = max(r[f"engine {prec} euler off"] for r in rows)
            lines.append(f"{name} peak {prec}: {peak:.3g}/s -> Euler limit {peak / 3:.3g} steps/s; "
                         f"engine reaches {3 * bare / peak:.0%}")
    t = result["threads"]
    lines.append(f"threads: all/1 = {t['all threads'] / t['1 thread']:.2f} (f64 euler off, N = {t['N']})")
    lines.append("bytes per trajectory: " + ", ".join(f"{k} {v}" for k, v in result["bytes_per_trajectory"].items()))
    if "compile_s" in result:
        lines.append(f"compile (default kernel, s): cold {result['compile_s']['cold']}, cached {result['compile_s']['cached']}")
    lines.append(f"peak RSS: {result['max_rss_mb']:.0f} MB")
    return "\n".join(lines)
