"""The paper's own numbers, in one place (Katz-Saporta & Efrati, PRL 122, 024102; docs/physics.md).

What the paper states or prints, read by the dashboard (reference lines, shaded regimes) and by the
reproduction report (the claims' targets).  Our own thresholds (the motion classes) are in
:mod:`engine.regimes`; what a run used is in its manifest.  No Taichi, no plotting.
"""
from __future__ import annotations

import math

REGIME_LOW, REGIME_HIGH = 0.35, 0.7
"""The regime boundaries of Fig. alpha&D: alpha ~ 2 below E = 0.35, 1 < alpha < 2 up to 0.7, ~ 1 above."""
D_SLOPE = 0.32
"""The slope of D(E) in the alpha = 1 regime (main text, Fig. alpha&D)."""
ALPHA_MSD_EXAMPLE = 1.85
"""The SI's MSD example: alpha at A1 = A2 = A3 = 1.3, phi2 = pi/8 (SI "Calculating the MSD")."""
MSD_EXAMPLE_ENERGY = 0.464488
"""The energy of that initial condition with the paper's parameters (not printed in the paper; computed
from the normal modes, engine.initial.normal_modes, and checked against it by the tests)."""
OMEGA_DEGENERATE = math.sqrt(1.5)
"""The degenerate pair's linear frequency sqrt(3/2) (the main text prints sqrt(3)/2, a typo)."""
OMEGA_STRETCH = math.sqrt(3.0)
"""The symmetric stretch's linear frequency."""
CONSTVEL = math.sqrt(1.5) / 16
"""eq. constVel: the mean rotation rate is (1/16) sqrt(3/2) A1 A2 sin(phi1 - phi2) in the shape modes."""
COLLINEAR_ENERGY = 2 / 3
"""The least energy of a collinear triangle (paper's parameters): no reflection below it."""
FIXED_POINTS = ((1.0, math.pi / 2, 0.5, math.pi / 2), (1.0, 3 * math.pi / 2, 0.5, 3 * math.pi / 2),
                (math.sqrt(3), math.pi, 0.25, math.pi), (0.1, math.pi, 1.0, math.pi))
"""The sections' fixed points (SI): (A2/A1, phi1 - phi2) of a shape-mode initial condition on each, and the
point (J1/J2, psi1): steady rotation at (0.5, pi/2) and (0.5, 3 pi/2), no mean rotation at (0.25, pi)
and (1, pi)."""
REFERENCE_SETTING = ("euler", 0.01, "f64")
"""The paper's integration: symplectic Euler, dt = 0.01, double precision (SI Methods)."""
SEGMENT = 5000.0
"""The paper's MSD segment d (SI "Calculating the MSD")."""
DURATION = 1e7
"""The paper's run length T."""
REPLICAS = 10
"""Replicas per initial condition in the paper's runs."""
