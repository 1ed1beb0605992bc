"""The segment length (SI "Calculating the MSD"; studies/paper_segment_scan run at d = 1000 ... 25000):
alpha is robust to d for 1 << d << T."""
from __future__ import annotations

import pandas as pd

from dashboard import figures as plots
from engine import comparison
from engine.paper import SEGMENT
from engine.store import Manifest

from .base import NO_DATA, Claim, register, verdict

STUDIES = ("paper_segment_scan",)


def segment(m: Manifest) -> float:
    """The MSD segment length d a run used (NaN without the segment estimator)."""
    return m.segment


def segment_claim(runs: list[tuple[str, Manifest, pd.DataFrame]]) -> Claim:
    """SI (Calculating the MSD): the MSD exponent is robust to the segment length d for 1 << d << T.

    ``runs``: (reference, manifest, summary) of runs of paper_segment_scan that differ in
    observe.msd.segment only (the fit window follows d: [d/20, d/2]).  Ours: every group's alpha at each d
    against the d = 5000 run, as the robustness claim compares integrators (engine.comparison.paired).
    Criterion, written before the run: every group at every d agrees with d = 5000 (widened intervals
    overlap, or |d alpha| <= 0.02)."""
    paper = "alpha is robust to the segment length d for 1 << d << T (SI)"
    crit = f"every group at every d: the 95% alpha intervals +- alpha_sys overlap those at d = {SEGMENT:g}"
    ref = [r for r in runs if segment(r[1]) == SEGMENT]
    variants = sorted((r for r in runs if segment(r[1]) != SEGMENT), key=lambda r: segment(r[1]))
    if not ref or not variants:
        return Claim("segment length", paper, f"{len(runs)} run(s): need d = {SEGMENT:g} and another d", crit, NO_DATA)
    parts, ok = [], True
    for name, manifest, summary in variants:
        pairs = comparison.paired(ref[-1][2], summary)
        ok &= bool(pairs.consistent.all()) and len(pairs) == len(ref[-1][2])
        worst = pairs.loc[pairs.d_alpha.abs().idxmax()]
        parts.append(f"d = {segment(manifest):g}: {int(pairs.consistent.sum())}/{len(pairs)} agree, max |d alpha| "
                     f"{abs(worst.d_alpha):.3g} at E = {worst.energy:.3g}")
    return Claim("segment length", paper, "; ".join(parts), crit, verdict(ok),
                 ", ".join([ref[-1][0]] + [v[0] for v in variants]))


def _triples(runs):
    triples = [(r.ref, r.manifest, r.table("summary")) for r in runs.all("paper_segment_scan")]
    return [t for t in triples if len(t[2])]


def claims(runs) -> list[Claim]:
    return [segment_claim(_triples(runs))]


def figures(runs) -> list:
    triples = _triples(runs)
    if not triples:
        return []
    both = pd.concat([s.assign(run=f"d = {segment(m):g}") for _, m, s in triples], ignore_index=True)
    return [("alpha(E) for each segment length d (SI: robust for 1 << d << T)", plots.alpha_energy_figure(both))]


register(__name__, STUDIES, claims, figures)
