"""reproduction.claims.high_energy: lambda falls and alpha rises towards the integrable limit."""
import numpy as np
import pandas as pd

from reproduction.claims import AGREES, DISAGREES, NO_DATA
from reproduction.claims import high_energy


def test_high_energy_claims_look_for_the_integrable_limit():
    energies = np.repeat([1.5, 10.0, 1e4], 6)
    traj = pd.DataFrame({"energy": energies, "lyapunov": np.repeat([0.3, 0.1, 0.003], 6),
                         "status": np.r_[np.zeros(12, int), [2, 2, 0, 0, 0, 0]]})
    summary = pd.DataFrame({"energy": energies, "alpha": np.r_[np.ones(12), [np.nan, np.nan, 2, 2, 2, 2]]})
    claims = high_energy.high_energy_claims
    lam, alpha = claims(summary, traj)
    assert lam.verdict == AGREES and "lambda ~ E^-0.5" in lam.ours  # 0.1 -> 0.003 over 1e3 in E
    assert alpha.verdict == NO_DATA and "4 fitted, 2 excluded" in alpha.ours  # fewer than MIN_FITTED
    more = pd.concat([summary, pd.DataFrame({"energy": [1e4], "alpha": [2.0]})])
    assert claims(more, traj)[1].verdict == AGREES
    assert claims(summary, traj.assign(lyapunov=0.3))[0].verdict == DISAGREES
    bouts = summary.assign(n_bouts=np.repeat([100, 10, 1], 6), n_trajectories=1)  # per 1e3: 0.1 ... 0.001
    ours = claims(bouts, traj, duration=1e3)[1].ours
    assert "reverses 0.1, 0.01, 0.001 times per unit time, ~ E^-0.33 for E >= 10" in ours
    np.testing.assert_allclose(high_energy.reversal_rates(bouts, 1e3), [0.1, 0.01, 0.001])
    assert [c.verdict for c in claims(pd.DataFrame(), traj)] == [NO_DATA, NO_DATA]
    fig = high_energy.lyapunov_energy_figure(traj.assign(run="a"))
    assert len(fig.data) == 1 and min(fig.data[0].y) > 0  # drawn on a log axis


def test_secular_claim_measures_the_time_scale_the_kinds_and_alpha_below_it():
    """Two energies: at E = 10 theta1 reverses every 20 time units (no window of half a decade below the
    scale above 5 periods), at E = 1e4 every 1000 (window [33, 333]), ballistic below it; one regular,
    one periodically reversing, the rest chaotic."""
    duration = 1e5
    energies = np.repeat([10.0, 1e4], 6)
    reversals = np.r_[np.full(6, duration / 20 - 1), [0], np.full(5, duration / 1000 - 1)]
    summary = pd.DataFrame({"group": range(12), "energy": energies, "n_bouts": reversals})
    lam = np.r_[np.full(6, 0.1), [1e-5, 1e-5], np.full(4, 0.01)]
    traj = pd.DataFrame({"group": range(12), "energy": energies, "lyapunov": lam, "status": 0})
    lags = np.geomspace(1, 5000, 40)
    msd = pd.concat([pd.DataFrame({"group": g, "estimator": "segments", "lag": lags,
                                   "msd": lags ** 2 if g >= 6 else lags}) for g in range(12)])
    claim = high_energy.secular_claim(summary, traj, msd, duration)
    assert claim.verdict == AGREES
    assert "E = 10: tau 20," in claim.ours and "alpha below tau n/a" in claim.ours
    assert "E = 10000: tau 1e+03, kinds regular 17% / reversing 17% / chaotic 67%, alpha below tau 2.000 (6)" in claim.ours
    diffusive = msd.assign(msd=msd.lag)
    assert high_energy.secular_claim(summary, traj, diffusive, duration).verdict == DISAGREES
    assert high_energy.secular_claim(pd.DataFrame(), traj, msd, duration).verdict == NO_DATA
