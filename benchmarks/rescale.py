"""The exact-energy rescale of a million-cell map, E(s) built against E(s) in closed form, in one run.

The cells are those of ``studies/phase_map_gpu.toml`` (and of ``threebody bench --end-to-end``): the ray
A = (1.3, 1.3, 1.3) with phases (0, phi, 0), 1000 energies in [0.05, 1.5] x 1000 phase differences in
[0, pi].  Each way runs ``repeats`` times, alternating, on the same rays; reported: the wall time of each,
and how the closed form's states compare with the built ones (the share of identical scales, their
distance in units in the last place, the largest relative energy error of the built states, the
branches).  Usage::

    python -m benchmarks.rescale [--cells 1000000] [--repeats 2] [--json FILE]
"""
from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from engine import initial, machine, model
from engine.model import Parameters


def map_cells(n_cells: int):
    """Amplitudes, phases and target energies of an n_side x n_side (E, phase difference) map."""
    side = int(round(math.sqrt(n_cells)))
    energy = np.repeat(np.linspace(0.05, 1.5, side), side)
    phases = np.zeros((side * side, 3))
    phases[:, 1] = np.tile(np.linspace(0.0, math.pi, side), side)
    return np.full((side * side, 3), 1.3), phases, energy


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", type=int, default=1_000_000)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--json", help="also write the results here")
    args = ap.parse_args(argv)
    params = Parameters()
    amplitudes, phases, energy = map_cells(args.cells)
    seconds = {how: [] for how in initial.ENERGY_ALONG_RAY}
    found = {}
    for _ in range(args.repeats):
        for how in initial.ENERGY_ALONG_RAY:
            start = time.perf_counter()
            q, v, _, info = initial.rescale_to_energy(params, "normal_modes", amplitudes, phases, energy,
                                                      return_info=True, energy_along_ray=how)
            seconds[how].append(round(time.perf_counter() - start, 3))
            found[how] = (info, float(np.max(np.abs(model.energy(params, q, v) - energy) / energy)))
    (built, built_error), (closed, closed_error) = found["built"], found["closed_form"]
    ulps = np.abs(closed.scale - built.scale) / np.spacing(built.scale)
    out = {"machine": machine.description(), "cells": int(energy.size), "seconds": seconds,
           "identical_scales": float(np.mean(closed.scale == built.scale)),
           "ulps_median_p99_max": [float(np.median(ulps)), float(np.quantile(ulps, 0.99)), float(ulps.max())],
           "max_relative_energy_error": {"built": built_error, "closed_form": closed_error},
           "same_branches": bool(np.array_equal(closed.branch, built.branch))}
    print(json.dumps(out, indent=1))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)
    return out


if __name__ == "__main__":
    main()
