"""reproduction.claims.zero_rest_length: ballistic and regular at every energy."""
import numpy as np
import pandas as pd

from reproduction.claims import AGREES, DISAGREES, NO_DATA
from reproduction.claims import zero_rest_length


def test_zero_rest_length_claim_needs_every_sample_ballistic_and_regular():
    summary = pd.DataFrame({"energy": np.repeat([1.0, 5.0], 4), "alpha": 2.0, "lyapunov": 1e-6})
    traj = pd.DataFrame({"energy": np.repeat([1.0, 5.0], 4), "status": [0] * 7 + [2]})
    claim = zero_rest_length.zero_rest_length_claim(summary, traj, 1e5)
    assert claim.verdict == AGREES and "1 undersampled" in claim.ours
    chaotic = summary.assign(lyapunov=np.r_[np.full(4, 1e-6), np.full(4, 0.05)])
    assert zero_rest_length.zero_rest_length_claim(chaotic, traj, 1e5).verdict == DISAGREES
    assert zero_rest_length.zero_rest_length_claim(summary.assign(alpha=1.5), traj, 1e5).verdict == DISAGREES
    assert zero_rest_length.zero_rest_length_claim(pd.DataFrame(), traj, 1e5).verdict == NO_DATA
