"""Robustness (SI Methods; studies/paper_robustness run with the paper's integration and variants of dt,
integrator and precision): alpha, nu, the spectra and the bout speeds do not depend on them."""
from __future__ import annotations

import numpy as np
import pandas as pd

from dashboard import figures as plots
from engine import comparison
from engine.observables.bouts import MEAN_PERIOD
from engine.paper import REFERENCE_SETTING
from engine.store import Manifest
from engine.tails import MIN_TAIL

from .base import NO_DATA, Claim, register, verdict
from .features import MIN_REPLICAS, MIN_SPEED_BOUTS, nu_at, replica_features, series_with

STUDIES = ("paper_robustness",)


def reference_and_variants(runs: list, nonempty: bool = False) -> tuple[list, list]:
    """The runs (tuples whose second item is the Manifest and third a table) with the paper's settings,
    and the others; with ``nonempty`` only those whose table has rows."""
    runs = [r for r in runs if len(r[2])] if nonempty else runs
    return ([r for r in runs if r[1].integration == REFERENCE_SETTING],
            [r for r in runs if r[1].integration != REFERENCE_SETTING])


def robustness_claim(runs: list[tuple[str, Manifest, pd.DataFrame]]) -> Claim:
    """SI Methods: the MSD is invariant to the time step, the integrator and the precision.

    ``runs``: (reference, manifest, summary) of runs of one study that differ only in [integrate].  The
    reference is the run with the paper's settings (euler, dt = 0.01, f64).  Ours: for every other run and
    group, the alpha difference to the reference and whether their 95% intervals, each widened by its
    alpha_sys (reproduction.claims.base.combined), overlap.  Criterion: for every group the two widened
    intervals overlap, or |d alpha| <= 0.02 (the paper quotes alpha to two decimals; a regular orbit's
    replicas are nearly identical, so its bootstrap interval is far narrower than that)."""
    paper = "alpha and D do not depend on dt, integrator or precision (SI Methods)"
    crit = f"every group: the 95% alpha intervals +- alpha_sys overlap, or |d alpha| <= {comparison.TIE:g}"

    ref, variants = reference_and_variants(runs)
    if not ref or not variants:
        return Claim("robustness", paper, f"{len(runs)} run(s): need the reference (euler, dt 0.01, f64) and at "
                     "least one variant (threebody run ... --set integrate.dt=0.005 etc.)", crit, NO_DATA)
    parts, ok = [], True
    for name, manifest, summary in variants:
        pairs = comparison.paired(ref[-1][2], summary)
        ok &= bool(pairs.consistent.all()) and len(pairs) == len(ref[-1][2]) == len(summary)
        parts.append(f"{manifest.variant}: max |d alpha| {np.nanmax(pairs.d_alpha.abs()):.3g}, "
                     f"{int(pairs.overlap.sum())}/{len(pairs)} overlap")
    return Claim("robustness", paper, "; ".join(parts), crit, verdict(ok),
                 ", ".join([ref[-1][0]] + [v[0] for v in variants]))


def with_tail(summary: pd.DataFrame) -> pd.DataFrame:
    """The groups whose nu was fitted on at least MIN_TAIL bouts above the cutoff."""
    return summary[summary.n_bouts_tail >= MIN_TAIL] if "n_bouts_tail" in summary else summary.iloc[:0]


def common_cutoff_pairs(ref: pd.DataFrame, ref_bouts: pd.DataFrame, bouts: pd.DataFrame) -> pd.DataFrame:
    """Per group with a fitted tail in the reference: nu of the reference and of a variant above the same
    cutoff (the reference's KS choice), from their tail scans; ``consistent`` where both have MIN_TAIL bouts
    there and the 95% intervals overlap or |d nu| <= 0.02."""
    def scan(table, group):
        return table[table.group == group] if len(table) and "group" in table else None

    rows = []
    for r in with_tail(ref).itertuples():
        a, ha, na = nu_at(scan(ref_bouts, r.group), r.nu_t_min)
        b, hb, nb = nu_at(scan(bouts, r.group), r.nu_t_min)
        if min(na, nb) >= MIN_TAIL:
            rows.append({"group": r.group, "t_min": r.nu_t_min, "nu_a": a, "nu_b": b,
                         "consistent": abs(a - b) <= ha + hb or abs(a - b) <= 0.02})
    return pd.DataFrame(rows, columns=["group", "t_min", "nu_a", "nu_b", "consistent"])


def nu_robustness_claim(runs: list[tuple[str, Manifest, pd.DataFrame]], bouts: dict[str, pd.DataFrame] | None = None
                        ) -> Claim:
    """SI Methods: "the PDF of bout durations ... do(es) not depend on dt, integrator or precision".

    Ours: the tail exponent nu of every group that has at least MIN_TAIL bouts above its cutoff in both the
    reference run (euler, dt 0.01, f64) and a variant.  Criterion, written before the run: every such
    group's 95% nu intervals overlap, or |d nu| <= 0.02; at least 3 groups compared.  Revised
    (docs/REPRODUCTION.md, after the first outcome): with ``bouts`` (each run's tail scan, by reference)
    nu is compared above a common cutoff, the reference's KS choice, because each run's own KS cutoff
    lands elsewhere on a curved tail (288 against 824 at E = 0.5) and compares two different parts of the
    PDF; the own-cutoff comparison, the first criterion, is shown beside."""
    paper = "the bout PDF (nu) does not depend on dt, integrator or precision (SI Methods)"
    crit = (f"every group with >= {MIN_TAIL} tail bouts in both above the reference's cutoff: the 95% nu intervals "
            "there overlap (or |d nu| <= 0.02); >= 3 groups" if bouts is not None else
            f"every group with >= {MIN_TAIL} tail bouts in both: the 95% nu intervals overlap (or |d nu| <= 0.02); >= 3 groups")
    ref, variants = reference_and_variants(runs)
    if not ref or not variants or "nu" not in ref[-1][2]:
        return Claim("robustness of nu", paper, f"{len(runs)} run(s) with bouts", crit, NO_DATA)
    parts, ok, total = [], True, 0
    for name, manifest, summary in variants:
        if "nu" not in summary:
            parts.append(f"{manifest.variant}: no bouts")
            continue
        own = comparison.paired(with_tail(ref[-1][2]), with_tail(summary), "nu")
        own_text = (f"{int(own.consistent.sum())}/{len(own)} agree at their own cutoffs, max |d nu| "
                    f"{np.nanmax(own.d_alpha.abs()) if len(own) else np.nan:.3g}")
        if bouts is None:
            total += len(own)
            ok &= bool(own.consistent.all())
            parts.append(f"{manifest.variant}: {own_text}")
            continue
        common = common_cutoff_pairs(ref[-1][2], bouts.get(ref[-1][0], pd.DataFrame()), bouts.get(name, pd.DataFrame()))
        total += len(common)
        ok &= bool(common.consistent.all())
        d = (common.nu_b - common.nu_a).abs()
        parts.append(f"{manifest.variant}: {int(common.consistent.sum())}/{len(common)} agree above the reference's "
                     f"cutoff, max |d nu| {d.max() if len(d) else np.nan:.3g} ({own_text})")
    return Claim("robustness of nu", paper, "; ".join(parts), crit, verdict(ok and total >= 3),
                 ", ".join([ref[-1][0]] + [v[0] for v in variants]))


PEAK_AGREE, SLOPE_AGREE, SPEED_AGREE = 0.02, 0.3, 0.1
"""Tolerances of the robustness claims beyond alpha: the velocity peak within 2% (relative), the
lowest-decade slope within 0.3 (the spectral-slope claim's tolerance), the median bout speed within 10%
(relative), each for the replica means of a group, unless their 95% intervals overlap."""


def _features_agree(pairs: pd.DataFrame, tolerance: float, relative: bool) -> pd.Series:
    """Per paired group (engine.comparison.paired on replica_features): the 95% intervals overlap, or the
    means differ by at most ``tolerance`` (relative to the reference's where ``relative``)."""
    scale = pairs.alpha_a.abs() if relative else 1.0
    return pairs.overlap | (pairs.d_alpha.abs() <= tolerance * scale)


def feature_robustness_claims(runs: list[tuple[str, Manifest, pd.DataFrame]]) -> list[Claim]:
    """SI Methods: the spectra and the bout speeds do not depend on dt, integrator or precision.

    ``runs``: (reference, manifest, replica_features) of paper_robustness runs, each keeping the series
    of several replicas per group.  Ours: each run's features paired group by group with the reference
    run's (euler, dt 0.01, f64).  Criteria (revised
    before this rerun, docs/REPRODUCTION.md; the first compared one trajectory per group): for every
    variant and every group with MIN_REPLICAS replicas in both, (spectra) the mean velocity peak within
    PEAK_AGREE (relative) and the mean lowest-decade slope within SLOPE_AGREE, each unless the 95%
    intervals overlap; (bout speeds) the mean of the replicas' median bout speeds within SPEED_AGREE
    (relative) unless the intervals overlap."""
    spectra_paper = "the spectra do not depend on dt, integrator or precision (SI Methods)"
    speed_paper = "the bout speeds do not depend on dt, integrator or precision (SI Methods)"
    crit_s = (f"every group (>= {MIN_REPLICAS} replicas): replica-mean velocity peak within {PEAK_AGREE:.0%} and "
              f"lowest-decade slope within {SLOPE_AGREE:g} of the reference, or their 95% intervals overlap")
    crit_b = (f"every group (>= {MIN_REPLICAS} replicas with >= {MIN_SPEED_BOUTS} bouts): replica-mean median bout "
              f"speed within {SPEED_AGREE:.0%} of the reference, or the 95% intervals overlap")
    ref, variants = reference_and_variants(runs, nonempty=True)
    if not ref or not variants:
        return [Claim("robustness of spectra", spectra_paper, f"{len(runs)} run(s) with series", crit_s, NO_DATA),
                Claim("robustness of bout speeds", speed_paper, f"{len(runs)} run(s) with series", crit_b, NO_DATA)]
    base = ref[-1][2]
    spectra_parts, speed_parts, spectra_ok, speed_ok, n_spectra, n_speed = [], [], True, True, 0, 0
    for _, manifest, mine in variants:
        name = manifest.variant
        peak, slope, speed = (comparison.paired(base, mine, c).dropna(subset=["lo_a", "lo_b"])
                              for c in ("peak", "slope", "speed"))
        ok_peak, ok_slope = _features_agree(peak, PEAK_AGREE, True), _features_agree(slope, SLOPE_AGREE, False)
        ok_speed = _features_agree(speed, SPEED_AGREE, True)
        spectra_ok &= bool(ok_peak.all() and ok_slope.all())
        speed_ok &= bool(ok_speed.all())
        n_spectra, n_speed = n_spectra + len(peak), n_speed + len(speed)
        largest = lambda p: (p.d_alpha / p.alpha_a).abs().max() if len(p) else np.nan  # noqa: E731
        spectra_parts.append(f"{name}: {int(ok_peak.sum())}/{len(peak)} peaks agree (max shift {largest(peak):.1%}), "
                             f"{int(ok_slope.sum())}/{len(slope)} slopes (max change "
                             f"{slope.d_alpha.abs().max() if len(slope) else np.nan:.3g})")
        speed_parts.append(f"{name}: {int(ok_speed.sum())}/{len(speed)} groups agree (max change {largest(speed):.1%})")
    source = ", ".join([ref[-1][0]] + [v[0] for v in variants])
    return [Claim("robustness of spectra", spectra_paper, "; ".join(spectra_parts), crit_s,
                  verdict(spectra_ok) if n_spectra else NO_DATA, source),
            Claim("robustness of bout speeds", speed_paper, "; ".join(speed_parts), crit_b,
                  verdict(speed_ok) if n_speed else NO_DATA, source)]


def _inputs(runs):
    """(ref, manifest, summary) per run with a summary; (ref, manifest, kept series) and (ref, manifest,
    replica features) per run; each run's bouts table by reference: computed once for the claims and the
    figures."""
    def compute():
        every = runs.all("paper_robustness")
        pairs = [(r.ref, r.manifest, s) for r in every if len(s := r.table("summary"))]
        bouts = {r.ref: r.table("bouts") for r in every}
        kept = [(r.ref, r.manifest, series_with(r, "energy")) for r in every]
        features = [(name, m, replica_features(s, MEAN_PERIOD * 2) if len(s) else pd.DataFrame()) for name, m, s in kept]
        return pairs, kept, features, bouts
    return runs.memo("robustness", compute)


def claims(runs) -> list[Claim]:
    pairs, _, features, bouts = _inputs(runs)
    return [robustness_claim(pairs), nu_robustness_claim(pairs, bouts), *feature_robustness_claims(features)]


def figures(runs) -> list:
    pairs, kept, features, _ = _inputs(runs)
    out = []
    ref = reference_and_variants(features, nonempty=True)[0]
    if ref:
        one = pd.concat([k[2][(k[2].group == k[2].group.max()) & (k[2].replica == 0)].assign(trajectory=k[1].variant)
                         for k in kept if len(k[2])], ignore_index=True)
        out.append(("Spectra of the highest-energy group's replica 0 for each integrator, time step and "
                    "precision (SI Methods)", plots.spectrum_figure(one)))
        for column, symbol, what, tolerance in (("peak", "ω_peak", "velocity-spectrum peak", PEAK_AGREE),
                                                ("speed", "bout speed", "median bout speed", SPEED_AGREE)):
            diffs = pd.concat([comparison.paired(ref[-1][2], f, column)
                               for _, m, f in features if len(f) and m is not ref[-1][1]], ignore_index=True)
            if len(diffs):  # coloured as the claim judges them
                diffs = diffs.assign(consistent=_features_agree(diffs, tolerance, relative=True))
            rule = f"intervals overlap or within {tolerance:.0%} of the reference: the claim's criterion"
            out.append((f"The replicas' mean {what} of each variant minus the reference's, per group, with "
                        "its 95% half-width (SI Methods)",
                        plots.comparison_figure(diffs, ("reference", "variant"), symbol, agree=rule)))
    if pairs:
        both = pd.concat([s.assign(run=m.variant) for _, m, s in pairs], ignore_index=True)
        out.append(("alpha(E) for each integrator, time step and precision", plots.alpha_energy_figure(both)))
        ref = reference_and_variants(pairs)[0]
        if ref and "nu" in ref[-1][2]:
            nu = pd.concat([comparison.paired(with_tail(ref[-1][2]), with_tail(s), "nu") for _, m, s in pairs
                            if m is not ref[-1][1] and "nu" in s],
                           ignore_index=True)
            out.append(("nu of each variant minus the reference's, per group (SI Methods)",
                        plots.comparison_figure(nu, ("reference", "variant"), "nu")))
    return out


register(__name__, STUDIES, claims, figures)
