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


def scan(masses, rates, duration=4e5):
    """A paper_unequal_masses_lock-like run: one group per energy (grid energies in energy_target)."""
    energies = [2.5e-4, 1e-3, 4e-3, 1.6e-2][: len(rates)]
    m = manifest(duration=duration, study={"model": {"masses": masses}})
    summary = pd.DataFrame({"group": range(len(rates)), "energy": np.array(energies) * (1 + 1e-9),
                            "energy_target": energies, "phase_1": 0.0, "phase_2": np.pi / 2})
    traj = pd.DataFrame({"group": range(len(rates)), "theta_final": np.array(rates) * duration})
    return (f"lock/{masses[2]}", m, summary, traj)


def test_lock_claim_finds_the_threshold_and_judges_below_it():
    control = scan([1.0, 1.0, 1.0], [1.4e-5, 5e-5, 2e-4, 8e-4])  # the lowest makes less than a turn
    lock = unequal_masses.lock_claim
    # m3 = 1.1 stops below E = 4e-3 (3e-6: a bounded theta1) and turns, faster, against the control above
    claim = lock([control, scan([1.0, 1.0, 1.1], [3e-6, 3e-6, -3e-4, -1.3e-3])], amplitude_at=4e-3)
    assert claim.verdict == AGREES
    assert "from E = 0.004 (amplitude 0.1) on" in claim.ours and "against equal masses' sense: 2 of 2" in claim.ours
    assert "equal masses make a full turn from E = 0.001" in claim.ours
    # turning at an energy below the threshold's run of locked energies: the linear regime turns too
    assert lock([control, scan([1.0, 1.0, 1.1], [3e-6, 4e-5, 1e-6, -1.3e-3])]).verdict == DISAGREES
    assert lock([control]).verdict == NO_DATA
