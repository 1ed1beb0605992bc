"""Studies the dashboard asks for when one explores (engine.requests queues them, engine.service runs
them): each is written out as the TOML of an ordinary study, so every explored orbit is a stored,
reproducible run with a label saying where it came from.  No Taichi here.

* :func:`section_orbit`: the orbit through a clicked point of a Poincare section (InteractiveDynamics'
  ``interactive_poincaresos``): the ``section`` family at energy E seeded at the click's Birkhoff
  coordinates (J1/J2, psi1), with the rest stated: the degenerate pair holds ``pair_share`` of E in
  the linearised sense, psi2 = 0 and p3 > 0 takes the rest of the exact energy
  (engine.initial.section_states).  One trajectory, integrated for ``duration``, its crossings of the
  same section (dw3 = 0 upward) kept, its alpha and Lyapunov exponent fitted.
"""
from __future__ import annotations

import math

SECTION_ORIGIN = "dashboard: poincare click"
"""The ``origin`` of the requests made by a click on a section (the page overlays their orbits)."""
DURATIONS = (1000.0, 3000.0, 10000.0, 30000.0, 100000.0)
"""Integration times offered for an explored orbit (the slider)."""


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
