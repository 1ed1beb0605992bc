"""Which lane schedule (engine.kernels.schedule) and which form of the force (engine.kernels.forces) are
faster on this machine: measured once, then cached.

The two schedules give the same numbers to the bit, but not the same speed, and which one wins depends
on the CPU: on the 2-core AMD EPYC of 2026-12-15 interleaving the lanes (``pipelined``) took the bare f64
Euler step from 3.4e8 to 5.2e8 steps/s; on the 2-core AMD EPYC (family 25) of 2026-12-20 the same kernel
ran at 1.9-2.7e8 pipelined and 3.0-3.6e8 ``sequential`` (benchmarks/RESULTS.md).  So a large CPU
ensemble that does not name its schedule gets the one measured faster here: :func:`fastest_schedule`
times both on :data:`CALIBRATION_TRAJECTORIES` bare trajectories (no observers; best of
:data:`CALIBRATION_REPEATS` launches of :data:`CALIBRATION_STEPS` steps each) per precision, integrator,
lane count and thread count, and keeps the answer in ``schedules.json`` under the cache directory
(``$THREEBODY_CACHE``, else ``$XDG_CACHE_HOME/threebody``, else ``~/.cache/threebody``), keyed by the
machine and the code (:func:`machine_key`).  Delete the file to measure
again (after moving the cache between machines, say); ``threebody bench`` always times both.

The force's two forms differ at round-off, so unlike the schedule the choice changes the numbers: it is
made only where a study asks for ``integrate.force = "auto"`` (:func:`fastest_force`, when the run is
planned, on the study's arch), and the run records it (engine.store.Manifest.force), so that its chunks,
a resume and a replay use the same form wherever they run.  On the Intel Xeon of the issue that asked
for it the reciprocal square root was 1.16x faster; on this project's AMD EPYC the division is
(benchmarks/RESULTS.md).
"""
from __future__ import annotations

import dataclasses
import json
import os
import time
from pathlib import Path

import numpy as np

from . import machine
from .integration import FORCES, Integration
from .store import atomic_write_json

CALIBRATION_TRAJECTORIES = 1 << 14
"""Trajectories of the calibration launches (1024 outer iterations of 16 lanes: both threads busy)."""
CALIBRATION_STEPS = 1000
CALIBRATION_REPEATS = 3
WORTH_CALIBRATING = 1 << 14
"""Ensembles of fewer trajectories take the cached answer if there is one and ``pipelined`` otherwise:
they finish in well under the second a calibration costs (two kernel compilations and six launches)."""


def cache_file() -> Path:
    root = os.environ.get("THREEBODY_CACHE")
    if root:
        return Path(root) / "schedules.json"
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "threebody" / "schedules.json"


def machine_key() -> str:
    """What a cached answer belongs to: the machine (signature, model name, CPU family, model and
    stepping, core count) and the code that was timed (threebody and Taichi versions)."""
    import taichi

    from . import __version__

    return (f"{machine.signature()}|{machine.description()}|{machine.cpu_identity()}|cores={os.cpu_count()}"
            f"|threebody {__version__}|taichi {taichi.__version__}")


def _read(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}


def _write(path: Path, table: dict) -> None:
    """Atomically (engine.store.atomic_write_json): two processes calibrating at once leave one whole file."""
    try:
        atomic_write_json(path, table)
    except OSError:  # a read-only home: the answer is used, not kept
        pass


def measure(precision: str, integrator: str, lanes: int, threads: int | None) -> dict[str, float]:
    """Bare steps/s of each schedule on this machine (the same initial states for both)."""
    from .kernels.schedule import SCHEDULES

    return _time({schedule: dict(integration=Integration(0.01, integrator, precision), lanes=lanes,
                                 threads=threads, schedule=schedule) for schedule in SCHEDULES})


def measure_forces(integration: Integration, threads: int | None) -> dict[str, float]:
    """Bare steps/s of each form of the force with ``integration``'s integrator, precision and arch on
    this machine (each with its fastest schedule on the CPU)."""
    return _time({force: dict(integration=dataclasses.replace(integration, dt=0.01, sample_stride=10, force=force),
                              threads=threads) for force in FORCES})


def _time(variants: dict[str, dict]) -> dict[str, float]:
    """Steps/s of the planar kernel built with each variant's engine.ensemble.Ensemble arguments: the
    same :data:`CALIBRATION_TRAJECTORIES` states, no observers, best of :data:`CALIBRATION_REPEATS`
    launches of :data:`CALIBRATION_STEPS` steps after a warm-up launch that compiles."""
    from .ensemble import Ensemble
    from .model import Parameters
    from . import initial

    params = Parameters()
    amplitude = np.full((CALIBRATION_TRAJECTORIES, 3), 1.3)
    phases = np.zeros((CALIBRATION_TRAJECTORIES, 3))
    phases[:, 1] = np.linspace(0.0, np.pi, CALIBRATION_TRAJECTORIES)
    q, v = initial.normal_modes(params, amplitude, phases)
    speed = {}
    for name, kwargs in variants.items():
        ens = Ensemble(params, q, v, **kwargs)
        ens.advance(10)  # compile and warm up
        best = np.inf
        for _ in range(CALIBRATION_REPEATS):
            t = time.perf_counter()
            ens.advance(CALIBRATION_STEPS)
            best = min(best, time.perf_counter() - t)
        speed[name] = CALIBRATION_TRAJECTORIES * CALIBRATION_STEPS / best
    return speed


def _cached(key: str, field: str, allowed) -> str | None:
    """The choice ``field`` the cache keeps under ``key``, if it is one of ``allowed``."""
    known = _read(cache_file()).get(key)
    return known[field] if isinstance(known, dict) and known.get(field) in allowed else None


def _keep_fastest(key: str, field: str, speed: dict[str, float]) -> str:
    """The fastest of ``speed`` (name -> steps/s), written to the cache under ``key`` with the timings."""
    choice = max(speed, key=speed.get)
    path = cache_file()
    table = _read(path)
    table[key] = {field: choice, "steps_per_s": speed, "measured": time.strftime("%Y-%m-%dT%H:%M:%S")}
    _write(path, table)
    return choice


def fastest_schedule(precision: str, integrator: str, lanes: int, threads: int | None, n_trajectories: int) -> str:
    """The schedule measured faster on this machine for these settings (cached), measuring it first for
    an ensemble of at least :data:`WORTH_CALIBRATING` trajectories; ``pipelined`` for a smaller one
    before any measurement."""
    from .kernels.schedule import SCHEDULES

    key = f"{machine_key()}|{precision}|{integrator}|lanes={lanes}|threads={threads or 'all'}"
    known = _cached(key, "schedule", SCHEDULES)
    if known is not None:
        return known
    if n_trajectories < WORTH_CALIBRATING:
        return "pipelined"
    return _keep_fastest(key, "schedule", measure(precision, integrator, lanes, threads))


def fastest_force(integration: Integration, threads: int | None = None) -> str:
    """The form of the force (engine.kernels.forces: ``divide`` or ``rsqrt``) measured faster on this
    machine for ``integration``'s integrator, precision and arch (on the planar kernel, also for the
    sphere's); measured the first time (two kernel compilations, about two seconds), then cached, keyed
    by the CPU (:func:`machine_key`) and the arch but not the GPU model: delete the cache after changing
    GPUs."""
    key = (f"{machine_key()}|force|{integration.arch}|{integration.precision}|{integration.integrator}"
           f"|threads={threads or 'all'}")
    known = _cached(key, "force", FORCES)
    return known if known is not None else _keep_fastest(key, "force", measure_forces(integration, threads))
