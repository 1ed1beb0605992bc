"""reproduction.claims.unequal_masses: the equal-mass control turns, a changed mass stops the rotation."""
import numpy as np
import pandas as pd

from reproduction.claims import AGREES, DISAGREES, NO_DATA
from reproduction.claims import unequal_masses

from .synthetic import manifest


def run(masses, rate):
    m = manifest(duration=4e4, study={"model": {"masses": masses}})
    summary = pd.DataFrame({"group": [0, 1], "energy": 0.01, "phase_1": 0.0, "phase_2": [0.5, 4.7]})
    traj = pd.DataFrame({"group": [0, 0, 1, 1], "theta_final": np.repeat(np.array(rate) * 4e4, 2)})
    return (f"s/{masses[2]}", m, summary, traj)


def test_unequal_mass_claim_needs_the_control_to_turn_and_the_others_not():
    control = run([1.0, 1.0, 1.0], [3.8e-4, -7.6e-4])
    claim = unequal_masses.unequal_mass_claim
    assert claim([control, run([1.0, 1.0, 1.5], [1e-6, -2e-6])]).verdict == AGREES
    assert claim([control, run([1.0, 1.0, 1.5], [1e-4, -2e-4])]).verdict == DISAGREES  # still turns
    still = run([1.0, 1.0, 1.0], [1e-6, 1e-6])  # a control that does not turn proves nothing
    assert claim([still, run([1.0, 1.0, 1.5], [1e-7, 1e-7])]).verdict == DISAGREES
    assert claim([control]).verdict == NO_DATA


def test_rotation_rate_figure_draws_one_series_per_mass_set():
    rates = pd.concat([unequal_masses.rotation_rates(s, t, 4e4).assign(masses=str(m.parameters().masses.tolist()))
                       for _, m, s, t in (run([1.0, 1.0, 1.0], [3.8e-4, -7.6e-4]), run([1.0, 1.0, 1.5], [0, 0]))])
    fig = unequal_masses.rotation_rate_figure(rates)
    assert len(fig.data) == 2 and len(fig.data[0].y) == 2
