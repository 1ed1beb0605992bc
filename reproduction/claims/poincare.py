"""The SI's Poincare sections (studies/paper_poincare): regular at E = 0.0075, chaotic by E = 1, and the
features its caption names (sticking to J1/J2 = 0, its release, and, with seeds on and around it from
studies/paper_poincare_trapping, the trapping fixed point)."""
from __future__ import annotations

import numpy as np
import pandas as pd

from dashboard import figures as plots

from .base import NO_DATA, Claim, register, verdict

STUDIES = ("paper_poincare", "paper_poincare_trapping")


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
TRAP_SHARE = 0.5


def _share_below(points: pd.DataFrame, below: float) -> pd.Series:
    return points.assign(low=points.J1_over_J2 < below).groupby("trajectory").low.mean()


def section_feature_claims(points: pd.DataFrame, source: str = "") -> list[Claim]:
    """SI Poincare caption: (a) at E = 0.0075 "the trajectory sticks to J1/J2 = 0"; (b) at E = 0.2193 "the
    J1/J2 = 0 line no longer traps trajectories" ((d), the trapping fixed point: :func:`trapping_claim`).

    Ours, on the crossings of the random energy-shell states of paper_poincare (criteria written before the
    run): sticking = some trajectory that comes within STICK_NEAR of J1/J2 = 0 keeps at least STICK_SHARE of
    its crossings below STICK_BELOW; released = no trajectory does."""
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
    return out


def in_trap_box(points: pd.DataFrame) -> pd.Series:
    """Crossings inside TRAP_BOX, the box about the fixed point (J1/J2, psi1) = (0.25, pi)."""
    return ((points.J1_over_J2 >= TRAP_BOX[0]) & (points.J1_over_J2 <= TRAP_BOX[1]) & (points.psi1 >= TRAP_BOX[2])
            & (points.psi1 <= TRAP_BOX[3]))


TRAP_AREA = (TRAP_BOX[1] - TRAP_BOX[0]) * (TRAP_BOX[3] - TRAP_BOX[2]) / (2 * np.pi)
"""The box's share of the section's (J1/J2, psi1) rectangle [0, 1] x [0, 2 pi]."""


def trap_residence(points: pd.DataFrame, seeds: pd.DataFrame) -> pd.DataFrame:
    """Per seeded trajectory: its seed (J1_over_J2, psi1 of its group in ``seeds``, the run's summary),
    whether the seed lies in TRAP_BOX, the share of its crossings in the box, and its first exit (the time
    of its first crossing outside the box; the run's last crossing time plus one if it never leaves)."""
    inside = in_trap_box(points)
    by = points.assign(inside=inside).sort_values("time").groupby("trajectory")
    rows = []
    seed = seeds.set_index("group")
    for trajectory, df in by:
        g = int(df.group.iloc[0])
        out_times = df.time[~df.inside]
        rows.append({"trajectory": trajectory, "group": g, "J1_over_J2": float(seed.J1_over_J2.get(g, np.nan)),
                     "psi1": float(seed.psi1.get(g, np.nan)), "share": float(df.inside.mean()),
                     "first_exit": float(out_times.iloc[0]) if len(out_times) else float(df.time.iloc[-1]) + 1.0,
                     "duration": float(df.time.iloc[-1])})
    out = pd.DataFrame(rows)
    if len(out):
        out["seed_in_box"] = in_trap_box(out)
    return out


def trapping_claim(seeded: list[tuple[str, float, pd.DataFrame]], random_points: pd.DataFrame | None = None,
                   source: str = "") -> Claim:
    """SI Poincare caption (d): at E = 0.5605 "the J1/J2 = 0.25, psi1 = pi fixed point still traps
    trajectories".

    ``seeded``: (reference, pair_share, trap_residence table) of paper_poincare_trapping runs, seeds on
    the section on and around the fixed point.  Criterion (revised, written before those runs; the first
    criterion read paper_poincare's random shell states, which measure the island's share of the shell):
    some seed inside TRAP_BOX keeps at least TRAP_SHARE of its crossings in the box over the whole run.
    Beside it: each in-box seed's first exit, and the share of the outside seeds' crossings that fall in
    the box against the box's area share (TRAP_AREA: a sea that fills the section uniformly)."""
    paper = "E = 0.5605: the fixed point (J1/J2, psi1) = (0.25, pi) still traps trajectories"
    crit = (f"a seed in the box J1/J2 in [{TRAP_BOX[0]}, {TRAP_BOX[1]}], psi1 in pi -+ 0.5 keeps >= {TRAP_SHARE:.0%} "
            "of its crossings there over the run (seeds on the section: paper_poincare_trapping)")
    seeded = [(ref, share, t) for ref, share, t in seeded if len(t)]
    if not seeded:
        return Claim("section features", paper, "no paper_poincare_trapping run", crit, NO_DATA, source)
    parts, trapped = [], False
    for ref, pair_share, t in seeded:
        inner, outer = t[t.seed_in_box], t[~t.seed_in_box]
        kept = inner[inner.share >= TRAP_SHARE]
        trapped |= len(kept) > 0
        at = inner[np.isclose(inner.J1_over_J2, 0.25) & np.isclose(inner.psi1, np.pi)]
        parts.append(f"pair share {pair_share:g}: {len(kept)} of {len(inner)} seeds in the box keep >= {TRAP_SHARE:.0%} "
                     f"(shares {', '.join(f'{x:.2f}' for x in np.sort(inner.share.to_numpy())[::-1])}); the seed on the fixed "
                     f"point {'never leaves' if len(at) and at.first_exit.iloc[0] > at.duration.iloc[0] else f'leaves at t = {at.first_exit.iloc[0]:.3g}' if len(at) else 'is missing'}"
                     f", median first exit of the in-box seeds {np.median(inner.first_exit):.3g} (T = {t.duration.max():.3g}); "
                     f"outside seeds put {outer.share.mean():.3f} of their crossings in the box (its area share {TRAP_AREA:.3f})")
    if random_points is not None and len(random_points):
        share = in_trap_box(random_points).groupby(random_points.trajectory).mean()
        parts.append(f"paper_poincare's {len(share)} random shell states: largest share {share.max():.2f}")
    return Claim("section features", paper, "; ".join(parts), crit, verdict(trapped),
                 ", ".join([r for r, _, _ in seeded] + ([source] if source else [])))


def _seeded(runs) -> list:
    out = []
    for r in runs.all("paper_poincare_trapping"):
        pair_share = float((r.manifest.study.get("initial") or {}).get("pair_share", 0.5))
        out.append((r.ref, pair_share, trap_residence(r.table("poincare"), r.table("summary"))))
    return out


def claims(runs) -> list[Claim]:
    run = runs.latest("paper_poincare")
    if run is None:
        return [Claim("sections", "the six sections", "no paper_poincare run", "", NO_DATA),
                trapping_claim(_seeded(runs))]
    points = run.table("poincare")
    e = points.energy.round(4) if len(points) else pd.Series(dtype=float)
    return [section_order_claim(points, run.ref), *section_feature_claims(points, run.ref),
            trapping_claim(_seeded(runs), points[np.isclose(e, 0.5605)] if len(points) else None, run.ref)]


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
