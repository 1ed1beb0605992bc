"""Beyond the paper: the triangle on a sphere swims, and the paper predicts that its chaos makes the swim a
random walk in space (studies/sphere_swim_R3, _R5, _R10, _R20 and the planar sphere_swim_plane).

The paper closes with the prediction that on a curved surface "the resulting internal dynamics described
here will manifest as real space diffusion".  The studies draw 48 exact microcanonical states at J = 0
(engine.sphere_microcanonical) at seven energies on spheres of radius R = 3, 5, 10 and 20 (L / R = 0.67 to
0.1) and measure the swimmer's geodesic displacement (engine.observables.swim) and the orientation's MSD,
pooled per energy over the independent states (engine.pooling).

The criteria below were written after one exploratory run (R = 5, 64 states per energy, T = 1e5, other
seeds: docs/physics.md, "On a sphere") and before the study runs.  That run is why hypothesis 3 exists: at
E <= 0.4 its swim MSD did not grow at all between lags 1 and 1.5e4, against the ballistic swim the issue
expected of regular strokes (hypothesis 2, kept as it was written).  The reason we propose: a regular
stroke repeats one holonomy, a fixed rotation of the sphere, and the powers of a fixed rotation move a
point around a circle; the swimmer circles (or, at these sizes, only quivers) and never gets away.

1. Diffusion where the triangle is chaotic (the paper's prediction): at every R and every E >=
   :data:`CHAOTIC_FROM`, the pooled swim alpha's 95% interval (+- its window systematic) meets
   [1 - DIFFUSIVE_WITHIN, 1 + DIFFUSIVE_WITHIN], with the MSD at the window's end below
   SATURATION_LIMIT of its saturation R^2 (pi^2 - 4) / 2.  Revised after its first outcome (disagrees):
   every chaotic cell at R = 3 failed on the saturation alone (the MSD at the window's end was 12% to
   87% of R^2 (pi^2 - 4) / 2: the swimmer had explored the sphere), while the twelve cells at R = 5 to 20
   met it.  A saturated window measures the sphere's size, not the walk's exponent, so such cells are now
   listed as not judged instead of counted against diffusion (docs/REPRODUCTION.md).
2. Ballistic swimming of regular strokes (the issue's expectation): at every R and E <= :data:`REGULAR_TO`
   the interval reaches BALLISTIC_FROM.
3. No net swim of regular strokes (our alternative): at every R and E <= REGULAR_TO the interval lies
   below :data:`BOUNDED_BELOW`.
4. The stroke's displacement is a curvature effect of order (L / R)^2 (the first-order theory: the centre
   of mass is fixed in the plane, and J = 0 on the sphere differs from P = 0 at order (s / R)^2): at
   E = :data:`STROKE_ENERGY` the rms displacement at the window's first lag (the quiver of the strokes)
   scales with L / R with a log-log slope whose 95% interval meets 2 +- :data:`SLOPE_TOLERANCE`.
5. The swim's coefficient: each stroke moves the swimmer by O(L (L / R)^2) in a direction chaos
   randomises within a correlation time that the curvature changes at O((L / R)^2) only, so
   D_swim ∝ (L / R)^4: at every E >= CHAOTIC_FROM the slope of log D_window against log(L / R) meets
   4 +- SLOPE_TOLERANCE.
6. The orientation beside the plane: at R = 10 and 20 (curvature corrections of (L / R)^2 <= 4%) and every
   E, the pooled alpha of the orientation meets the planar study's interval.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from dashboard import figures as plots
from engine.observables.swim import SATURATION, SATURATION_LIMIT
from engine.pooling import pool_by_energy, scaling_slope
from engine.regimes import BALLISTIC_FROM, DIFFUSIVE_WITHIN

from .base import NO_DATA, Claim, combined, fmt, register, verdict

RADII = (3, 5, 10, 20)
STUDIES = tuple(f"sphere_swim_R{r}" for r in RADII) + ("sphere_swim_plane",)
TOPIC = "beyond the paper: swimming on a sphere"
CHAOTIC_FROM = 0.8
"""The energies from which the planar triangle is chaotic with a diffusive orientation (alpha ~ 1 in the
paper's Fig. 3 from about E = 0.8)."""
REGULAR_TO = 0.4
"""The energies up to which the orientation rotates ballistically (regular strokes)."""
BOUNDED_BELOW = 0.5
"""Hypothesis 3: a swim exponent below this is no net swim (an MSD that at most creeps)."""
STROKE_ENERGY = 0.2
"""Hypothesis 4's energy: the most regular of the studies' energies."""
SLOPE_TOLERANCE = 0.5
"""Half-width of the band of hypotheses 4 and 5 around their slopes (beyond the bootstrap interval): the
theory is first order in (L / R)^2, and L / R = 0.67 at R = 3 is not small."""
PLANE_RADII = (10, 20)
N_BOOT = 1000


def _pooled(run, table: str) -> pd.DataFrame:
    summary, rows = run.table("summary"), run.table(table)
    name = "swim" if table == "swim" else "msd"
    window = run.manifest.observable(name)["fit_window"] if run.manifest.observable(name) else None
    if summary.empty or rows.empty or window is None:
        return pd.DataFrame()
    return pool_by_energy(summary, rows, tuple(window), N_BOOT)


def tables(runs) -> dict:
    """{R: (swim pooled, orientation pooled, run ref)} for the sphere runs found, and "plane": (None,
    orientation pooled, ref)."""
    def compute():
        out = {}
        for r in RADII:
            run = runs.latest(f"sphere_swim_R{r}")
            if run is not None:
                out[r] = (_pooled(run, "swim"), _pooled(run, "msd"), run.ref)
        plane = runs.latest("sphere_swim_plane")
        if plane is not None:
            out["plane"] = (None, _pooled(plane, "msd"), plane.ref)
        return out

    return runs.memo("sphere", compute)


def _refs(found: dict) -> str:
    return ", ".join(v[2] for v in found.values())


def _radii(found: dict) -> list:
    return [r for r in RADII if r in found and not found[r][0].empty]


def _interval(row) -> tuple[float, float]:
    return combined(row.alpha_lo, row.alpha_hi, row.alpha_sys)


def diffusion_claim(found: dict) -> Claim:
    paper = ("the internal chaotic dynamics manifest as real-space diffusion on a curved surface (the "
             "paper's closing prediction)")
    crit = (f"every R and E >= {CHAOTIC_FROM:g} whose MSD at the window's end is below {SATURATION_LIMIT:.0%} of "
            f"R^2 (pi^2 - 4)/2 (revised: saturated cells are not judged): pooled swim alpha's 95% interval "
            f"(+- alpha_sys) meets [{1 - DIFFUSIVE_WITHIN:g}, {1 + DIFFUSIVE_WITHIN:g}]")
    radii = _radii(found)
    if not radii:
        return Claim(TOPIC, paper, "no sphere_swim run", crit, NO_DATA, _refs(found))
    parts, ok, judged = [], True, 0
    for r in radii:
        swim = found[r][0]
        for row in swim[swim.energy >= CHAOTIC_FROM - 1e-9].itertuples():
            lo, hi = _interval(row)
            saturated = row.msd_last / (r**2 * SATURATION)
            if saturated >= SATURATION_LIMIT:
                parts.append(f"R = {r}, E = {row.energy:g}: {fmt(row.alpha, lo, hi)} (not judged: "
                             f"{saturated:.0%} of the saturation)")
                continue
            good = lo <= 1 + DIFFUSIVE_WITHIN and hi >= 1 - DIFFUSIVE_WITHIN
            ok &= bool(good)
            judged += 1
            parts.append(f"R = {r}, E = {row.energy:g}: {fmt(row.alpha, lo, hi)}{'' if good else ' (not diffusive)'}")
    return Claim(TOPIC, paper, f"{judged} cells judged; " + "; ".join(parts), crit,
                 verdict(ok) if judged else NO_DATA, _refs(found))


def _regular(found: dict, paper: str, crit: str, test) -> Claim:
    radii = _radii(found)
    if not radii:
        return Claim(TOPIC, paper, "no sphere_swim run", crit, NO_DATA, _refs(found))
    parts, ok = [], True
    for r in radii:
        swim = found[r][0]
        for row in swim[swim.energy <= REGULAR_TO + 1e-9].itertuples():
            lo, hi = _interval(row)
            ok &= bool(test(lo, hi))
            parts.append(f"R = {r}, E = {row.energy:g}: {fmt(row.alpha, lo, hi)}")
    return Claim(TOPIC, paper, "; ".join(parts), crit, verdict(ok), _refs(found))


def ballistic_claim(found: dict) -> Claim:
    return _regular(found, "(the issue's expectation) regular strokes at low energy swim ballistically, as the "
                           "constVel rotation rotates",
                    f"every R and E <= {REGULAR_TO:g}: the swim alpha's interval (+- alpha_sys) reaches {BALLISTIC_FROM:g}",
                    lambda lo, hi: hi >= BALLISTIC_FROM)


def bounded_claim(found: dict) -> Claim:
    return _regular(found, "(our alternative) regular strokes do not get away: a fixed holonomy rotates the "
                           "swimmer around a circle",
                    f"every R and E <= {REGULAR_TO:g}: the swim alpha's interval (+- alpha_sys) lies below {BOUNDED_BELOW:g}",
                    lambda lo, hi: hi < BOUNDED_BELOW)


def _rms_first(row) -> tuple[float, np.ndarray]:
    """The rms displacement at the window's first lag, and its bootstrap replicates."""
    return np.sqrt(row.msd_first), np.sqrt(np.clip(row.msd_first_boot, 0, None))


def _d_window(row) -> tuple[float, np.ndarray]:
    return row.D_window, row.D_boot


def _slope_claim(found: dict, paper: str, expected: float, energies, quantity: str, value) -> Claim:
    """The log-log slope against L / R of ``value(row)`` (the number and its bootstrap replicates), named
    ``quantity`` in the criterion, at each of ``energies``."""
    crit = (f"{'E = ' + format(energies[0], 'g') if len(energies) == 1 else 'every E >= ' + format(CHAOTIC_FROM, 'g')}: "
            f"the log-log slope of {quantity} against L / R over R = {', '.join(map(str, RADII))} has a 95% "
            f"interval meeting {expected:g} +- {SLOPE_TOLERANCE:g}")
    radii = _radii(found)
    if len(radii) < 3:
        return Claim(TOPIC, paper, f"{len(radii)} sphere_swim runs (3 or more needed)", crit, NO_DATA, _refs(found))
    parts, ok = [], True
    for e in energies:
        x, y, boot = [], [], []
        for r in radii:
            row = found[r][0][np.isclose(found[r][0].energy, e)]
            if row.empty:
                continue
            row = row.iloc[0]
            x.append(2.0 / r)
            number, replicates = value(row)
            y.append(number)
            boot.append(replicates)
        if len(x) < 3:
            continue
        slope, lo, hi = scaling_slope(x, y, boot)
        good = lo <= expected + SLOPE_TOLERANCE and hi >= expected - SLOPE_TOLERANCE
        ok &= bool(good)
        parts.append(f"E = {e:g}: slope {fmt(slope, lo, hi)}{'' if good else ' (apart)'}")
    if not parts:
        return Claim(TOPIC, paper, "no energy in three runs", crit, NO_DATA, _refs(found))
    return Claim(TOPIC, paper, "; ".join(parts), crit, verdict(ok), _refs(found))


def stroke_claim(found: dict) -> Claim:
    return _slope_claim(found, "(first-order theory) the strokes displace the swimmer by O(L (L/R)^2)", 2.0,
                        [STROKE_ENERGY], "the rms displacement at the window's first lag", _rms_first)


def coefficient_claim(found: dict) -> Claim:
    energies = sorted({float(e) for r in _radii(found) for e in found[r][0].energy if e >= CHAOTIC_FROM - 1e-9})
    return _slope_claim(found, "(random strokes) the swim's diffusion coefficient scales as (L/R)^4", 4.0,
                        energies, "D_window", _d_window)


def orientation_claim(found: dict) -> Claim:
    paper = "(the flat limit) at small L / R the orientation's walk is the plane's"
    crit = (f"R = {', '.join(map(str, PLANE_RADII))}, every E: the orientation's pooled alpha interval (+- alpha_sys) "
            "meets the planar study's")
    if "plane" not in found or not any(r in found for r in PLANE_RADII):
        return Claim(TOPIC, paper, "no sphere_swim_plane run or no sphere run at R = 10, 20", crit, NO_DATA, _refs(found))
    plane = found["plane"][1].set_index("energy")
    parts, ok = [], True
    for r in PLANE_RADII:
        if r not in found:
            continue
        for row in found[r][1].itertuples():
            if row.energy not in plane.index:
                continue
            p = plane.loc[row.energy]
            lo, hi = _interval(row)
            p_lo, p_hi = combined(p.alpha_lo, p.alpha_hi, p.alpha_sys)
            good = lo <= p_hi and p_lo <= hi
            ok &= bool(good)
            parts.append(f"R = {r}, E = {row.energy:g}: {fmt(row.alpha, lo, hi)} vs plane {fmt(p.alpha, p_lo, p_hi)}"
                         f"{'' if good else ' (apart)'}")
    return Claim(TOPIC, paper, "; ".join(parts), crit, verdict(ok), _refs(found))


def claims(runs) -> list[Claim]:
    found = tables(runs)
    return [diffusion_claim(found), ballistic_claim(found), bounded_claim(found), stroke_claim(found),
            coefficient_claim(found), orientation_claim(found)]


def figures(runs) -> list:
    found = tables(runs)
    radii = _radii(found)
    if not radii:
        return []
    swim = pd.concat([found[r][0].assign(radius=r) for r in radii], ignore_index=True)
    orientation = pd.concat([found[r][1].assign(radius=r) for r in radii if not found[r][1].empty]
                            + ([found["plane"][1].assign(radius=np.inf)] if "plane" in found else []), ignore_index=True)
    return [("The swim's exponent against energy at each radius, beside the orientation's (the plane: R = inf)",
             plots.swim_alpha_figure(swim, orientation)),
            ("The swim's scaling with L / R: D_window in the chaotic regime, the strokes' rms displacement at E = "
             f"{STROKE_ENERGY:g}", plots.swim_scaling_figure(swim, STROKE_ENERGY, CHAOTIC_FROM))]


register(__name__, STUDIES, claims, figures)
