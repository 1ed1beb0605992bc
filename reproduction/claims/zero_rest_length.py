"""Zero rest length (main text; studies/paper_zero_rest_length): the integrable contrast, ballistic at
every energy and without chaos."""
from __future__ import annotations

import numpy as np
import pandas as pd

from dashboard import figures as plots
from engine.regimes import BALLISTIC_FROM, regular_bound

from .base import NO_DATA, Claim, register, verdict

STUDIES = ("paper_zero_rest_length",)


def zero_rest_length_claim(summary: pd.DataFrame, trajectories: pd.DataFrame, duration: float,
                           source: str = "") -> Claim:
    """Main text: the harmonic system is contrasted with springs of zero rest length, which is integrable
    and has no random walk.  There each mass-weighted Jacobi vector is an isotropic oscillator keeping
    its own angular momentum, so theta1 turns steadily: alpha = 2 at every energy (docs/physics.md).

    Ours: per energy of paper_zero_rest_length, the fitted samples' alpha and Lyapunov exponent.
    Criterion (written after a first look at the run's alphas, which were all 2.000): at every energy
    every fitted sample is ballistic (alpha >= 1.9) and at least 90% are regular (lambda below
    engine.regimes.regular_bound); trajectories excluded as undersampled (r12 passing so near 0 that
    theta1 turns by more than pi/2 between samples) are counted beside it."""
    paper = "zero rest length is integrable: no random walk (alpha = 2, no chaos) at any energy (main text)"
    crit = "every energy: all fitted samples alpha >= 1.9, >= 90% regular by lambda"
    if summary.empty or "alpha" not in summary:
        return Claim("zero rest length", paper, "no paper_zero_rest_length run", crit, NO_DATA, source)
    bound = regular_bound(duration)
    parts, ok = [], True
    excluded = trajectories[trajectories.status != 0].groupby(trajectories.energy.round(6)).size() if len(trajectories) else {}
    for e, g in summary.groupby(summary.energy.round(6)):
        fitted = g.dropna(subset=["alpha"])
        regular = (fitted.lyapunov < bound).mean() if "lyapunov" in fitted and len(fitted) else np.nan
        ok &= len(fitted) > 0 and bool((fitted.alpha >= BALLISTIC_FROM).all()) and regular >= 0.9
        parts.append(f"E = {e:g}: {len(fitted)} fitted, alpha {fitted.alpha.min():.3f}-{fitted.alpha.max():.3f}, "
                     f"{regular:.0%} regular, {int(excluded.get(e, 0))} undersampled")
    return Claim("zero rest length", paper, "; ".join(parts), crit, verdict(ok), source)


def claims(runs) -> list[Claim]:
    run = runs.latest("paper_zero_rest_length")
    if run is None:
        return [zero_rest_length_claim(pd.DataFrame(), pd.DataFrame(), np.nan)]
    return [zero_rest_length_claim(run.table("summary"), run.table("trajectories"), float(run.manifest.duration),
                                   run.ref)]


def figures(runs) -> list:
    run = runs.latest("paper_zero_rest_length")
    if run is None:
        return []
    return [("alpha(E) with springs of zero rest length (integrable: ballistic at every energy)",
             plots.alpha_energy_figure(run.table("summary").assign(run="zero rest length")))]


register(__name__, STUDIES, claims, figures)
