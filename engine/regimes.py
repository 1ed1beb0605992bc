"""Motion classes of a trajectory (or a group of replicas), defined once for the claims, the atlas and
the dashboard.

From the long-window MSD exponent alpha (engine.analysis: the default window [d/20, d/2]) and the rms
turning angle at the window's longest lag:

* ``non-rotating``: alpha < NON_ROTATING_ALPHA and rms turn < pi: the orientation librates instead of
  rotating (no random walk at all; eq. constVel's sin(phi1 - phi2) = 0 family, islands of libration);
* ``ballistic``: alpha >= BALLISTIC_FROM (steady rotation, the paper's alpha ~ 2);
* ``Levy-like``: 1 + DIFFUSIVE_WITHIN < alpha < BALLISTIC_FROM (the paper's Levy-walk band);
* ``diffusive``: |alpha - 1| <= DIFFUSIVE_WITHIN (the band where D is reported);
* ``subdiffusive``: a rotating orbit with alpha < 1 - DIFFUSIVE_WITHIN (not a regime of the paper; a
  class of its own so that it is counted, not hidden);
* ``unfitted``: no alpha (no good trajectory, or too short a run).

A class is ``resolved`` where the group's 95% bootstrap interval of alpha, widened by alpha_sys on each
side, lies inside the class's band (for non-rotating orbits: below NON_ROTATING_ALPHA): the class is then
not an artefact of the estimator's scatter.  A group of one trajectory has no interval and is never resolved.

From the Lyapunov exponent: a finite-time exponent of a regular (quasi-periodic) orbit decays like
ln(T)/T (the shadow separates linearly), a chaotic one tends to lambda > 0, so a trajectory is called
``regular`` when lambda < REGULAR_FACTOR ln(T) / T (1.2e-3 at T = 1e5, 9e-3 at T = 1e4).
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from .analysis import DIFFUSIVE_TOLERANCE

BALLISTIC_FROM = 1.9
DIFFUSIVE_WITHIN = DIFFUSIVE_TOLERANCE
NON_ROTATING_ALPHA = 0.5
REGULAR_FACTOR = 10.0

CLASSES = ("ballistic", "Levy-like", "diffusive", "subdiffusive", "non-rotating", "unfitted")
"""Every class, in the order the atlas stacks them."""


def _column(summary: pd.DataFrame, name: str, default: float) -> pd.Series:
    return summary[name] if name in summary else pd.Series(default, index=summary.index)


def non_rotating(summary: pd.DataFrame) -> pd.Series:
    """Orbits that do not rotate: alpha < NON_ROTATING_ALPHA and rms turning angle < pi."""
    return (_column(summary, "alpha", np.nan) < NON_ROTATING_ALPHA) & (_column(summary, "rms_turn", 0.0) < np.pi)


def classify(summary: pd.DataFrame) -> pd.Series:
    """The motion class of each row (a categorical over :data:`CLASSES`)."""
    alpha = _column(summary, "alpha", np.nan).to_numpy(float)
    out = np.select([~np.isfinite(alpha), non_rotating(summary).to_numpy(), alpha >= BALLISTIC_FROM,
                     alpha > 1 + DIFFUSIVE_WITHIN, alpha >= 1 - DIFFUSIVE_WITHIN],
                    ["unfitted", "non-rotating", "ballistic", "Levy-like", "diffusive"], "subdiffusive")
    return pd.Series(pd.Categorical(out, categories=CLASSES), index=summary.index, name="regime")


BANDS = {"ballistic": (BALLISTIC_FROM, np.inf), "Levy-like": (1 + DIFFUSIVE_WITHIN, BALLISTIC_FROM),
         "diffusive": (1 - DIFFUSIVE_WITHIN, 1 + DIFFUSIVE_WITHIN), "subdiffusive": (-np.inf, 1 - DIFFUSIVE_WITHIN),
         "non-rotating": (-np.inf, NON_ROTATING_ALPHA)}
"""The alpha band of each class (the band edges belong to the classes as :func:`classify` assigns them)."""


def resolved(summary: pd.DataFrame, regime: pd.Series | None = None) -> pd.Series:
    """Whether each row's interval [alpha_lo - alpha_sys, alpha_hi + alpha_sys] lies inside the band of its
    class (``regime``, default :func:`classify`)."""
    regime = classify(summary) if regime is None else regime
    sys = _column(summary, "alpha_sys", 0.0).fillna(0.0)
    lo = _column(summary, "alpha_lo", np.nan) - sys
    hi = _column(summary, "alpha_hi", np.nan) + sys
    names = regime.astype(str)
    band_lo = names.map({k: v[0] for k, v in BANDS.items()}).astype(float)  # NaN for unfitted: never inside
    band_hi = names.map({k: v[1] for k, v in BANDS.items()}).astype(float)
    return ((lo >= band_lo) & (hi <= band_hi)).astype(bool).rename("resolved")


def regular_bound(duration: float) -> float:
    """The largest finite-time Lyapunov exponent still called regular after a run of ``duration``."""
    return REGULAR_FACTOR * np.log(duration) / duration


def regular(summary: pd.DataFrame, duration: float) -> pd.Series:
    """lambda < :func:`regular_bound` (False where no Lyapunov exponent was measured)."""
    return (_column(summary, "lyapunov", np.nan) < regular_bound(duration)).rename("regular")
