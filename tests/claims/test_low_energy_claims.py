"""reproduction.claims.low_energy: eq. constVel on the rate scale, the sections' fixed points, and the
measured-against-predicted figure."""
import math

import numpy as np
import pandas as pd
import pytest

from reproduction.claims import AGREES, DISAGREES
from reproduction.claims import low_energy

from .synthetic import constvel_inputs


def test_constvel_claim_measures_the_error_on_the_rate_scale():
    summary, traj = constvel_inputs()
    table = low_energy.constvel_table(summary, traj, 1000.0)
    assert np.abs(table.error).max() < 1e-12 and low_energy.constvel_claim(table).verdict == AGREES
    off = low_energy.constvel_table(*constvel_inputs(relative_error=0.1), 1000.0)
    assert low_energy.constvel_claim(off).verdict == DISAGREES and off.error.abs().max() == pytest.approx(0.1)


def fixed_point_inputs(rng):
    """The constVel groups plus the two placed on (0.25, pi) and (1, pi), and crossings on each point."""
    summary, _ = constvel_inputs()
    summary = pd.concat([summary, pd.DataFrame([{"group": 99, "amplitude_1": 0.1, "amplitude_2": 0.1 * math.sqrt(3),
                                                 "phase_1": np.pi, "phase_2": 0.0, "amplitude_ratio": math.sqrt(3)},
                                                {"group": 98, "amplitude_1": 0.1, "amplitude_2": 0.01,
                                                 "phase_1": np.pi, "phase_2": 0.0, "amplitude_ratio": 0.1}])])
    g = dict(zip(zip(summary.amplitude_ratio.round(3), np.round(summary.phase_1, 6)), summary.group))
    pts = []
    for (ratio, psi), j in (((1.0, np.pi / 2), 0.5), ((1.0, 3 * np.pi / 2), 0.5), ((1.732, np.pi), 0.25),
                            ((0.1, np.pi), 0.99)):
        n = 50
        pts.append(pd.DataFrame({"group": g[(ratio, round(psi, 6))], "trajectory": g[(ratio, round(psi, 6))],
                                 "J1_over_J2": j + 0.005 * rng.standard_normal(n),
                                 "psi1": psi + 0.02 * rng.standard_normal(n) if ratio != 0.1 else rng.uniform(0, 6, n),
                                 "energy": 0.001}))
    return summary, pd.concat(pts), g


def test_fixed_point_claims(rng):
    summary, poincare, _ = fixed_point_inputs(rng)
    assert [c.verdict for c in low_energy.fixed_point_claims(summary, poincare)] == [AGREES] * 4
    moved = poincare.assign(J1_over_J2=poincare.J1_over_J2 - 0.1)
    assert low_energy.fixed_point_claims(summary, moved)[0].verdict == DISAGREES


def test_constvel_figure_puts_measured_against_predicted():
    table = pd.DataFrame({"predicted": [-1e-3, 0.0, 1e-3], "measured": [-1.1e-3, 1e-5, 0.9e-3], "amplitude_1": 0.1,
                          "amplitude_2": [0.1, 0.2, 0.1], "phase_1": [4.7, 0.0, 1.57], "phase_2": 0.0})
    fig = low_energy.constvel_figure(table)
    assert list(fig.data[0].x) == [-1e-3, 0.0, 1e-3] and list(fig.data[0].y) == [-1.1e-3, 1e-5, 0.9e-3]
    assert fig.data[1].x[0] == -fig.data[1].x[1] == -fig.data[1].y[1]  # the identity line, symmetric
