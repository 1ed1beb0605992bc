"""The SI's Poincare sections (studies/paper_poincare): regular at E = 0.0075, chaotic by E = 1, and the
features its caption names (sticking to J1/J2 = 0, its release, the trapping fixed point)."""
from __future__ import annotations

import numpy as np
import pandas as pd

from dashboard import figures as plots

from .base import NO_DATA, Claim, register, verdict

STUDIES = ("paper_poincare",)


def section_order_claim(poincare: pd.DataFrame, source: str = "") -> Claim:
    """SI sections: regular (invariant curves, one rotation sense) at E = 0.0075, chaotic at E = 1.

    Ours: per energy, the fraction of trajectories whose crossings all keep one rotation sense (psi1 in
    (0, pi) or in (pi, 2 pi)).  Criterion: >= 0.9 at the lowest energy, <= 0.3 at the highest."""
    paper = "sections regular at E = 0.0075, chaotic by E = 1 (islands shrink fast with E)"
    crit = "one-sense fraction >= 0.9 at the lowest E and <= 0.3 at the highest"
    if poincare.empty:
        return Claim("sections", paper, "no poincare table", crit, NO_DATA, source)
    upper = (poincare.psi1 > np.pi).groupby(poincare.trajectory)
    one_sense = (upper.all() | ~upper.any()).rename("one_sense")
    energy = poincare.groupby("trajectory").energy.first()
    frac = one_sense.groupby(energy.round(4)).mean().sort_index()
    ours = ", ".join(f"E = {e:g}: {f:.2f}" for e, f in frac.items())
    return Claim("sections", paper, "one-sense fraction " + ours, crit,
                 verdict(frac.iloc[0] >= 0.9 and frac.iloc[-1] <= 0.3), source)


STICK_BELOW, STICK_NEAR, STICK_SHARE = 0.1, 0.05, 0.9
TRAP_BOX = (0.15, 0.35, np.pi - 0.5, np.pi + 0.5)
"""(J1/J2 low, high, psi1 low, high) around the fixed point (0.25, pi)."""
TRAP_SHARE, TRAP_DENSITY = 0.5, 2.0


def _share_below(points: pd.DataFrame, below: float) -> pd.Series:
    return points.assign(low=points.J1_over_J2 < below).groupby("trajectory").low.mean()


def section_feature_claims(points: pd.DataFrame, source: str = "") -> list[Claim]:
    """SI Poincare caption: (a) at E = 0.0075 "the trajectory sticks to J1/J2 = 0"; (b) at E = 0.2193 "the
    J1/J2 = 0 line no longer traps trajectories"; (d) at E = 0.5605 "the J1/J2 = 0.25, psi1 = pi fixed
    point still traps trajectories".

    Ours, on the crossings of the random energy-shell states of paper_poincare (criteria written before the
    run): sticking = some trajectory that comes within STICK_NEAR of J1/J2 = 0 keeps at least STICK_SHARE of
    its crossings below STICK_BELOW; released = no trajectory does; trapped = some trajectory keeps at least
    TRAP_SHARE of its crossings in TRAP_BOX and the crossing density there is at least TRAP_DENSITY times
    the section's mean (over J1/J2 in [0, 1], psi1 in [0, 2 pi])."""
    out = []

    def at(e):
        if points.empty:
            return None
        es = points.energy.round(4).unique()
        near = min(es, key=lambda x: abs(x - e))
        return points[points.energy.round(4) == near] if abs(near - e) < 1e-3 else None

    for e, sticks in ((0.0075, True), (0.2193, False)):
        crit = (f"{'some' if sticks else 'no'} trajectory reaching J1/J2 < {STICK_NEAR:g} keeps >= {STICK_SHARE:.0%} "
                f"of its crossings below {STICK_BELOW:g}")
        paper = (f"E = {e}: " + ("the trajectory sticks to J1/J2 = 0" if sticks else "the J1/J2 = 0 line no longer traps"))
        pts = at(e)
        if pts is None or pts.empty:
            out.append(Claim("section features", paper, f"no crossings at E = {e}", crit, NO_DATA, source))
            continue
        near = pts.groupby("trajectory").J1_over_J2.min() < STICK_NEAR
        share = _share_below(pts, STICK_BELOW)[near]
        stuck = int((share >= STICK_SHARE).sum())
        out.append(Claim("section features", paper,
                         f"{int(near.sum())} of {pts.trajectory.nunique()} trajectories reach J1/J2 < {STICK_NEAR:g}; {stuck} "
                         f"keep >= {STICK_SHARE:.0%} of their crossings below {STICK_BELOW:g} (shares "
                         f"{', '.join(f'{x:.2f}' for x in np.sort(share.to_numpy())[::-1][:5])}"
                         f"{', ...' if len(share) > 5 else ''})", crit, verdict((stuck > 0) == sticks), source))
    crit = (f"a trajectory with >= {TRAP_SHARE:.0%} of its crossings in J1/J2 in [{TRAP_BOX[0]}, {TRAP_BOX[1]}], "
            f"psi1 in pi -+ 0.5, and a crossing density there >= {TRAP_DENSITY:g} x the mean")
    paper = "E = 0.5605: the fixed point (J1/J2, psi1) = (0.25, pi) still traps trajectories"
    pts = at(0.5605)
    if pts is None or pts.empty:
        out.append(Claim("section features", paper, "no crossings at E = 0.5605", crit, NO_DATA, source))
        return out
    inside = ((pts.J1_over_J2 >= TRAP_BOX[0]) & (pts.J1_over_J2 <= TRAP_BOX[1]) & (pts.psi1 >= TRAP_BOX[2])
              & (pts.psi1 <= TRAP_BOX[3]))
    share = inside.groupby(pts.trajectory).mean()
    area = (TRAP_BOX[1] - TRAP_BOX[0]) * (TRAP_BOX[3] - TRAP_BOX[2]) / (2 * np.pi)
    density = float(inside.mean() / area)
    trapped = int((share >= TRAP_SHARE).sum())
    out.append(Claim("section features", paper,
                     f"{trapped} of {len(share)} trajectories keep >= {TRAP_SHARE:.0%} of their crossings in the box "
                     f"(largest share {share.max():.2f}); crossing density in the box {density:.2f} x the mean",
                     crit, verdict(trapped > 0 and density >= TRAP_DENSITY), source))
    return out


def claims(runs) -> list[Claim]:
    run = runs.latest("paper_poincare")
    if run is None:
        return [Claim("sections", "the six sections", "no paper_poincare run", "", NO_DATA)]
    points = run.table("poincare")
    return [section_order_claim(points, run.ref), *section_feature_claims(points, run.ref)]


def figures(runs) -> list:
    run = runs.latest("paper_poincare")
    if run is None:
        return []
    points = run.table("poincare")
    out = [("The SI's Poincare figure: one panel per energy", plots.poincare_panels_figure(points))]
    for e, pts in points.groupby(points.energy.round(4)) if len(points) else []:
        out.append((f"Poincare section, E = {e:g} (SI Fig. Poincare maps)", plots.poincare_figure(pts, bins=200)))
    return out


register(__name__, STUDIES, claims, figures)
