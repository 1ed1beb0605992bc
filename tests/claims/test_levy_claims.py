"""reproduction.claims.levy: alpha = 3 - nu near the loss of integrability, and its departure."""
import numpy as np
import pandas as pd

from reproduction.claims import AGREES, DISAGREES, NO_DATA
from reproduction.claims import levy


def test_levy_claim_on_the_papers_picture_and_on_an_exact_relation():
    """The paper's picture: alpha = 3 - nu near E = 0.4, departing as E (and nu) grow: both claims agree.
    A relation that gets better with energy does not depart, so the second claim disagrees."""
    e = np.linspace(0.4, 0.66, 20)
    nu = 1.1 + 0.8 * (e - 0.4)
    summary = pd.DataFrame({"energy": e, "nu": nu, "alpha": 3 - nu - 1.0 * (e - 0.4)})
    near, trend = levy.levy_claim(summary)
    assert near.verdict == AGREES and trend.verdict == AGREES
    converging = summary.assign(alpha=3 - nu - 0.5 * (0.66 - e))
    assert levy.levy_claim(converging)[1].verdict == DISAGREES
    assert levy.levy_claim(summary.assign(alpha=1.5))[0].verdict == DISAGREES
    # tails whose power law is ruled out (goodness-of-fit p < 0.1) do not enter the relation
    ruled_out = summary.assign(nu_gof_p=np.where(summary.energy < 0.5, 0.01, 0.5), nu_t_min=50.0)
    near = levy.levy_claim(ruled_out)[0]
    assert near.verdict == NO_DATA and f"{int((summary.energy < 0.5).sum())} ruled out" in near.ours
