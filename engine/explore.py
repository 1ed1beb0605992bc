"""Studies the dashboard asks for when one explores (engine.requests queues them, engine.service runs
them): each is written out as the TOML of an ordinary study, so every explored orbit is a stored,
reproducible run with a label saying where it came from.  No Taichi here.

* :func:`section_orbit`: the orbit through a clicked point of a Poincare section (InteractiveDynamics'
  ``interactive_poincaresos``): the ``section`` family at energy E seeded at the click's Birkhoff
  coordinates (J1/J2, psi1), with the rest stated: the degenerate pair holds ``pair_share`` of E in
  the linearised sense, psi2 = 0 and p3 > 0 takes the rest of the exact energy
  (engine.initial.section_states).  One trajectory, integrated for ``duration``, its crossings of the
  same section (dw3 = 0 upward) kept, its alpha and Lyapunov exponent fitted.
* :func:`refined_map`: a boxed region of a phase map at a finer resolution (``interactive_orbitdiagram``'s
  "we don't just zoom"): the run's own study with its two map axes replaced by ``num`` points across
  the box, everything else (model, family, replicas, integration, observables) as it was run.
"""
from __future__ import annotations

import copy
import math

import tomli_w

SECTION_ORIGIN = "dashboard: poincare click"
"""The ``origin`` of the requests made by a click on a section (the page overlays their orbits)."""
DURATIONS = (1000.0, 3000.0, 10000.0, 30000.0, 100000.0)
"""Integration times offered for an explored orbit (the slider)."""
REFINE_ORIGIN = "dashboard: phase map box"
"""The ``origin`` of the requests made by a box on a phase map (the page draws their cells over it)."""
RESOLUTIONS = (8, 16, 32)
"""Points per axis offered for a boxed region."""


def _toml_float(x: float) -> str:
    return repr(float(x))


def section_orbit(energy: float, j1_over_j2: float, psi1: float, duration: float = 10000.0,
                  pair_share: float = 0.5) -> tuple[str, str]:
    """(study TOML, label) of the orbit through (J1/J2, psi1) on the section at ``energy``."""
    if not (math.isfinite(energy) and energy > 0):
        raise ValueError(f"energy must be finite and > 0; got {energy!r}")
    x = min(max(float(j1_over_j2), 0.0), 1.0)
    psi = float(psi1) % (2 * math.pi)
    segment = max(100.0, duration / 20)
    text = f"""# an orbit launched from the dashboard's Poincare page (engine.explore.section_orbit)
[study]
name = "explore_section"
description = "orbit through J1/J2 = {x:.4f}, psi1 = {psi:.4f} on the section at E = {energy:g}"

[initial]
family = "section"
energy = [{_toml_float(energy)}]
pair_share = {_toml_float(pair_share)}
psi2 = 0.0
replicas = 1

[[initial.grid]]
parameter = "J1_over_J2"
values = [{_toml_float(x)}]

[[initial.grid]]
parameter = "psi1"
values = [{_toml_float(psi)}]

[integrate]
dt = 0.01
duration = {_toml_float(duration)}

[observe.msd]
segment = {_toml_float(segment)}
moments = [2.0]

[observe.lyapunov]

[observe.poincare]
"""
    return text, f"orbit at J1/J2 = {x:.3f}, psi1 = {psi:.3f}, E = {energy:g}"


def without_none(value):
    """A study's JSON dump without its None entries (TOML has no null: an absent key is the default)."""
    if isinstance(value, dict):
        return {k: without_none(v) for k, v in value.items() if v is not None}
    if isinstance(value, list):
        return [without_none(v) for v in value]
    return value


def grid_parameter(column: str) -> str:
    """The grid parameter a summary column comes from (the energy axis is stored as ``energy_target``)."""
    return "energy" if column == "energy_target" else column


def refined_map(study: dict, x: str, y: str, x_range, y_range, num: int = 16,
                force: str | None = None) -> tuple[str, str]:
    """(study TOML, label) of the region x_range x y_range of a map over summary columns ``x`` and ``y``,
    ``num`` points per axis (both ends included), from ``study``, the run's study as its manifest keeps
    it (engine.store.Manifest.study).  The two axes replace the study's own (an energy list among them);
    its other axes and every other setting stay, and a study's ``integrate.force = "auto"`` becomes
    ``force``, the form the run recorded (engine.store.Manifest.force), so the finer map integrates as its
    parent did.  ValueError if x or y is not one of its axes."""
    if num not in RESOLUTIONS:
        raise ValueError(f"resolution must be one of {', '.join(map(str, RESOLUTIONS))}; got {num!r}")
    d = copy.deepcopy(without_none(study))
    ini = d.setdefault("initial", {})
    grid = ini.get("grid", [])
    axes = {ax["parameter"] for ax in grid} | ({"energy"} if ini.get("energy") else set())
    px, py = grid_parameter(x), grid_parameter(y)
    missing = [c for c, p in ((x, px), (y, py)) if p not in axes]
    if missing or px == py:
        raise ValueError(f"{' and '.join(missing) or x} is not an axis of this run's grid: a box refines the run's "
                         "own two map axes")
    if "energy" in (px, py):
        ini.pop("energy", None)
    if d.get("integrate", {}).get("force") == "auto" and force is not None:
        d["integrate"]["force"] = force
    ini["grid"] = [ax for ax in grid if ax["parameter"] not in (px, py)] + [
        {"parameter": p, "start": float(min(r)), "stop": float(max(r)), "num": int(num)}
        for p, r in ((px, x_range), (py, y_range))]
    name = d["study"]["name"]
    d["study"]["name"] = (name if name.endswith("_refined") else name + "_refined")[:100]
    d["study"]["description"] = (f"finer map of {name}: {px} {min(x_range):.4g} to {max(x_range):.4g}, {py} "
                                 f"{min(y_range):.4g} to {max(y_range):.4g}, {num} x {num}")
    label = f"finer map: {px} {min(x_range):.3g}-{max(x_range):.3g}, {py} {min(y_range):.3g}-{max(y_range):.3g} ({num}x{num})"
    return "# a boxed region of a phase map, from the dashboard (engine.explore.refined_map)\n" + tomli_w.dumps(d), label
