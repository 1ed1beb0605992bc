"""alpha(E) and D(E) (paper Fig. alpha&D; studies paper_alpha_energy and paper_alpha_energy_random): the
three regimes and where they begin, the slope of D(E), and the fractional moments where alpha = 1; and
past the paper's E = 1.5 (paper_alpha_energy_high and _high_random, to E = 10), whether alpha stays 1."""
from __future__ import annotations

import numpy as np
import pandas as pd

from dashboard import figures as plots
from engine.observables.moments import zeta_columns
from engine.paper import D_SLOPE, REGIME_HIGH, REGIME_LOW
from engine.regimes import BALLISTIC_FROM, DIFFUSIVE_WITHIN, non_rotating

from .base import NO_DATA, Claim, combined, fmt, median_ci, register, verdict

STUDIES = ("paper_alpha_energy", "paper_alpha_energy_random", "paper_alpha_energy_high", "paper_alpha_energy_high_random")
HIGH = STUDIES[2:]
"""alpha(E) past the paper's E = 1.5, to 10."""


def regime_claims(summary: pd.DataFrame, source: str = "") -> list[Claim]:
    """alpha ~ 2 below E = 0.35, 1 < alpha < 2 for 0.35 < E < 0.7, alpha ~ 1 above (main text, Fig. alpha&D).

    Ours: the median alpha over the rotating initial conditions in each regime (non-rotating orbits,
    :func:`engine.regimes.non_rotating`, counted apart), with a 95% bootstrap interval over initial
    conditions widened by the median window systematic alpha_sys (:func:`combined`).  Criteria: that
    interval meets the regime's range: [1.9, 2.1] for "~ 2", (1.1, 1.9) for "between", [0.9, 1.1] for
    "~ 1" (the 0.1 of the motion classes)."""
    out = []
    bands = ((None, REGIME_LOW, "alpha ~ 2 (ballistic) for E < 0.35", (BALLISTIC_FROM, 2.1)),
             (REGIME_LOW, REGIME_HIGH, "1 < alpha < 2 (Levy walk) for 0.35 < E < 0.7", (1 + DIFFUSIVE_WITHIN, BALLISTIC_FROM)),
             (REGIME_HIGH, None, "alpha ~ 1 (diffusion) for E > 0.7", (1 - DIFFUSIVE_WITHIN, 1 + DIFFUSIVE_WITHIN)))
    for lo, hi, paper, (a, b) in bands:
        criterion = f"median's interval (+- alpha_sys) meets [{a:g}, {b:g}]"
        sel = summary
        if lo is not None:
            sel = sel[sel.energy > lo]
        if hi is not None:
            sel = sel[sel.energy < hi]
        if sel.empty or "alpha" not in sel:
            out.append(Claim("regimes", paper, "no initial conditions in this range", criterion, NO_DATA, source))
            continue
        still = non_rotating(sel)
        rot = sel[~still]
        med, mlo, mhi = median_ci(rot.alpha)
        sys = float(np.nanmedian(rot.alpha_sys)) if "alpha_sys" in rot and rot.alpha_sys.notna().any() else np.nan
        clo, chi = combined(mlo, mhi, sys)
        q16, q84 = np.nanpercentile(rot.alpha, [16, 84])
        out.append(Claim("regimes", paper, f"median {fmt(med, mlo, mhi)}, alpha_sys {sys:.2g}, over {len(rot)} rotating "
                         f"initial conditions (16-84%: {q16:.3g}-{q84:.3g}); {int(still.sum())} non-rotating apart",
                         criterion, verdict(clo <= b and chi >= a), source))
    out.extend(boundary_claims(summary, source))
    return out


ONSET_QUANTILE = 0.16
"""The low quantile of alpha per energy whose onset is judged beside the earliest family's: the lower end
of the 16-84% range the regime rows quote (a sixth of the initial conditions have left)."""


def boundary_claims(summary: pd.DataFrame, source: str = "") -> list[Claim]:
    """Where the regimes begin (paper: "at around E = 0.35 trajectories begin to change from ballistic
    angular motion to anomalous diffusion ... at around E = 0.7 trajectories begin to change to regular
    diffusion").

    "Begin" is the first departure, not the point where half have left (revised, docs/REPRODUCTION.md;
    the first criterion judged the pooled median).  Ours, over the rotating initial conditions: the onset
    of a statistic of alpha per energy is the lowest energy from which, at every higher energy of the grid,
    it is below 1.9 (no longer ballistic), respectively below 1.1 (diffusive).  Judged: the onset of the
    earliest family (each family's median per energy; one family per value of the summary's ``run``
    column) and the onset of the pooled ONSET_QUANTILE quantile per energy; shown beside them: the pooled
    median's onset and every family's.  Criterion: both judged onsets within 0.1 of the paper's value
    (the paper reads its boundaries off a plot)."""
    if summary.empty or "alpha" not in summary:
        return []
    rot = summary[~non_rotating(summary)]
    by_energy = rot.groupby(rot.energy.round(6)).alpha
    median, low = by_energy.median().sort_index(), by_energy.quantile(ONSET_QUANTILE).sort_index()
    spacing = float(np.median(np.diff(median.index))) if len(median) > 1 else np.nan
    families = rot.run if "run" in rot else pd.Series("all", index=rot.index)
    out = []
    for level, paper, e_paper in ((BALLISTIC_FROM, "ballistic motion begins to end around E = 0.35", REGIME_LOW),
                                  (1 + DIFFUSIVE_WITHIN, "regular diffusion (alpha = 1) begins around E = 0.7", REGIME_HIGH)):
        per = {k: _onset(g.groupby(g.energy.round(6)).alpha.median().sort_index(), level) for k, g in rot.groupby(families)}
        earliest_name = min(per, key=lambda k: per[k] if np.isfinite(per[k]) else np.inf)
        earliest, quantile, pooled = per[earliest_name], _onset(low, level), _onset(median, level)
        ours = (f"earliest family ({earliest_name}): median below {level:g} from E = {earliest:.3g}; {ONSET_QUANTILE:.0%} "
                f"quantile below {level:g} from E = {quantile:.3g}; pooled median from E = {pooled:.3g}; grid spacing "
                f"{spacing:.2g}; by family: " + ", ".join(f"{k}: {v:.3g}" for k, v in per.items()))
        ok = all(np.isfinite(x) and abs(x - e_paper) <= 0.1 + 1e-9 for x in (earliest, quantile))  # 0.45 - 0.35 > 0.1 in floats
        out.append(Claim("regimes", paper, ours,
                         f"onset of the earliest family's median and of the {ONSET_QUANTILE:.0%} quantile both within 0.1 of "
                         "the paper's value", verdict(ok), source))
    return out


def _onset(values: pd.Series, level: float) -> float:
    """The lowest index from which every value (in index order) is below ``level``; NaN if none."""
    below = (values < level).to_numpy()[::-1]
    run = np.cumprod(below)[::-1].astype(bool)  # True where this and every later value is below
    return float(values.index[np.argmax(run)]) if run.any() else np.nan


D_RANGES = ((0.7, 1.5), (0.9, 1.5), (1.1, 1.5), (0.7, 1.1))
"""Energy ranges of the D(E) slope: the first is the claim's, the others show its range dependence."""


def line_slope(x: np.ndarray, y: np.ndarray, n_boot: int = 2000, seed: int = 0) -> tuple[float, float, float]:
    """Unweighted least-squares slope of y on x, with a 95% bootstrap interval over the points."""
    if np.unique(x).size < 3:
        return np.nan, np.nan, np.nan
    slope = float(np.polyfit(x, y, 1)[0])
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, x.size, (n_boot, x.size))
    xb, yb = x[idx], y[idx]
    xm, ym = xb.mean(axis=1, keepdims=True), yb.mean(axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        boot = ((xb - xm) * (yb - ym)).sum(axis=1) / ((xb - xm) ** 2).sum(axis=1)
    lo, hi = np.nanpercentile(boot, [2.5, 97.5])
    return slope, float(lo), float(hi)


def d_slope_claim(summary: pd.DataFrame, source: str = "") -> Claim:
    """D grows linearly with E with slope 0.32 where alpha = 1 (main text, Fig. alpha&D).

    Ours: D = MSD / (2 t) over the fit window, stored only where |alpha - 1| <= 0.1 (a diffusion
    coefficient only there); an unweighted least-squares line D = a + b E through those initial
    conditions with 0.7 <= E <= 1.5, b with a 95% bootstrap interval over initial conditions; the same
    slope over the other D_RANGES, half their spread the range systematic.  Criterion: 0.32 inside the
    interval widened by the range systematic and by 0.005 (the paper's rounding).  The verdict follows the
    printed definition sigma^2 = 2 D t^alpha (SI); the text adds the slope a reading without the factor 2
    would give (twice ours)."""
    paper = "D linear in E with slope 0.32 in the alpha = 1 regime"
    crit = "0.32 inside our 95% interval +- range systematic (+- 0.005 rounding)"
    if summary.empty or "D" not in summary:
        return Claim("D(E)", paper, "no D in the runs", crit, NO_DATA, source)
    ok = summary.dropna(subset=["D"])
    slopes = {}
    for lo, hi in D_RANGES:
        sel = ok[(ok.energy >= lo - 1e-9) & (ok.energy <= hi + 1e-9)]
        slopes[(lo, hi)] = (line_slope(sel.energy.to_numpy(), sel.D.to_numpy()), len(sel))
    (slope, lo, hi), n = slopes[D_RANGES[0]]
    if not np.isfinite(slope):
        return Claim("D(E)", paper, f"only {n} diffusive initial conditions with 0.7 <= E <= 1.5", crit, NO_DATA, source)
    others = [v[0][0] for v in slopes.values() if np.isfinite(v[0][0])]
    sys = (max(others) - min(others)) / 2
    clo, chi = combined(lo, hi, sys)
    by_range = ", ".join(f"{a:g}-{b:g}: {v[0][0]:.3g} ({v[1]})" for (a, b), v in slopes.items())
    return Claim("D(E)", paper, f"slope {fmt(slope, lo, hi)} from {n} diffusive initial conditions, range "
                 f"systematic {sys:.2g}; by energy range (initial conditions): {by_range}; "
                 f"{len(summary[summary.energy >= 0.7]) - len(ok[ok.energy >= 0.7])} with E >= 0.7 not diffusive; "
                 f"read without the factor 2 (sigma^2 = D t) the slope would be {fmt(2 * slope, 2 * lo, 2 * hi)}, range "
                 f"systematic {2 * sys:.2g}", crit, verdict(clo - 0.005 <= D_SLOPE <= chi + 0.005), source)


ZETA_ENERGIES = (0.9, 1.3)
ZETA_DEPARTS = 0.1
"""A slope of zeta(q) departs from the uncorrelated walk's 1/2 when it differs by more than this: twice
the window systematic of alpha (= zeta(2)) in the diffusive regime."""


def diffusive_moments_claim(summary: pd.DataFrame, source: str = "") -> Claim:
    """SI (fractional moments) and main text: even where alpha = 1 "the deviation of higher order moments
    of the angular displacement from the expected linear relation of an uncorrelated random walk"
    remains: zeta(q) is not q/2 at high q.

    Ours: the bilinear fit of zeta(q) (slope below and above its break q_c) of every diffusive group
    (|alpha - 1| <= 0.1) at E = 0.9 and E = 1.3.  Criterion, written before the run: at both energies at
    least 2 diffusive groups, every one with its high-q slope above 1/2 + ZETA_DEPARTS (strong anomalous
    diffusion: the large displacements grow faster than the walk's), and their median low-q slope within
    ZETA_DEPARTS of 1/2 (the walk's scaling for the typical displacement).  An energy with fewer than 2
    groups at all (a run of one family) cannot be judged: no data, its slopes shown."""
    paper = "alpha = 1 yet zeta(q) departs from q/2 at high q (SI fractional moments)"
    crit = (f"at E = {ZETA_ENERGIES[0]} and {ZETA_ENERGIES[1]}: >= 2 diffusive groups, each with high-q slope > "
            f"{0.5 + ZETA_DEPARTS:g}, median low-q slope within {ZETA_DEPARTS:g} of 0.5")
    need = {"energy", "alpha", "zeta_slope_low", "zeta_slope_high", "zeta_q_c"}
    if summary.empty or not need <= set(summary.columns):
        return Claim("moments at alpha = 1", paper, "no fractional moments", crit, NO_DATA, source)
    key = summary["energy_target"] if "energy_target" in summary else summary["energy"]
    q_max = max(q for q, _ in zeta_columns(summary.columns))
    parts, ok, judged = [], True, True
    for e in ZETA_ENERGIES:
        there = summary[np.isclose(key, e, atol=0.026)]
        at = there[(there.alpha - 1).abs() <= DIFFUSIVE_WITHIN]
        if len(there) < 2:  # one initial condition (a one-family run): too few to judge, not a departure
            judged = False
            parts.append(f"E = {e}: {len(there)} group(s), too few to judge" + "".join(
                f" (high-q slope {r.zeta_slope_high:.2f}, low-q {r.zeta_slope_low:.2f}, alpha {r.alpha:.3f})"
                for r in there.itertuples()))
            continue
        if len(at) < 2:
            parts.append(f"E = {e}: {len(at)} diffusive group(s)")
            ok = False
            continue
        high, low = at.zeta_slope_high.to_numpy(), at.zeta_slope_low.to_numpy()
        ok &= bool(np.all(high > 0.5 + ZETA_DEPARTS) and abs(np.median(low) - 0.5) <= ZETA_DEPARTS)
        parts.append(f"E = {e}: {len(at)} diffusive groups, high-q slopes {', '.join(f'{x:.2f}' for x in np.sort(high))} "
                     f"(zeta(6) = {', '.join(f'{x:.2f}' for x in np.sort(at['zeta_6']))} against 3), median low-q slope "
                     f"{np.median(low):.2f}, median q_c {np.median(at.zeta_q_c):.2f}" + _kink_note(at, q_max))
    return Claim("moments at alpha = 1", paper, "; ".join(parts), crit, verdict(ok) if judged else NO_DATA, source)


def levy_kink(nu):
    """The order q_c above which a Levy walk's zeta(q) leaves its low-q scaling: nu for 1 < nu < 2 (zeta =
    q / nu below, q + 1 - nu above), 2 (nu - 1) for nu > 2 (zeta = q / 2 below, the same q + 1 - nu above:
    the two lines cross at q = 2 (nu - 1); Rebenshtok et al. 2014); NaN for nu <= 1."""
    nu = np.asarray(nu, float)
    return np.where(nu > 2, 2 * (nu - 1), np.where(nu > 1, nu, np.nan))


def _kink_note(groups: pd.DataFrame, q_max: float) -> str:
    """The tail nu of the groups and the q_c a Levy walk with it would bend zeta(q) at, against the
    largest order measured."""
    if "nu" not in groups or groups.nu.isna().all():
        return "; no bout exponents (run with [observe.bouts])"
    nu = float(np.nanmedian(groups.nu))
    q_c = float(levy_kink(nu))
    where = (f"inside the measured range (q <= {q_max:g})" if q_c <= q_max
             else f"beyond the measured range (q <= {q_max:g}): the kink cannot show")
    return f", median tail nu {nu:.2f} (cutoff {np.nanmedian(groups.nu_t_min):.3g}): a Levy walk's kink at q_c = {q_c:.2f}, {where}"


def family_label(summary: pd.DataFrame) -> pd.Series:
    """One series per initial-condition type: the phase difference, or 'random' for the energy shell."""
    if "phase_difference" in summary:
        return summary.phase_difference.map(lambda p: f"phase difference {p:.4g}")
    return pd.Series("random (energy shell)", index=summary.index)


def _tables(runs):
    """The runs of both studies and their summaries, one initial-condition family per series."""
    chosen = [r for r in (runs.latest(s) for s in STUDIES[:2]) if r is not None]
    tables = [(run, run.table("summary")) for run in chosen]
    parts = [s.assign(run=family_label(s)) for _, s in tables if len(s)]
    summary = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()
    grid = next((s for r, s in tables if r.study.startswith("paper_alpha_energy") and "energy_target" in s),
                pd.DataFrame())  # the normal-mode grid: exact energies
    return chosen, summary, grid


def high_energy_regime_claim(summary: pd.DataFrame, source: str = "") -> Claim:
    """The paper's "linear MSD at sufficiently high energy", past its E = 1.5: alpha ~ 1 from E = 0.7 to
    10 (paper_alpha_energy_high: the four phase-difference families and microcanonical states).

    Ours, per energy: the median alpha over the rotating initial conditions with its 95% bootstrap
    interval widened by the median alpha_sys (as the regime rows).  Criterion, written before the runs:
    at every energy that interval meets [0.9, 1.1]; the text names the energies where it does not, and
    the median D per energy."""
    paper = "alpha ~ 1 (diffusion) at sufficiently high energy: E from 0.7 to 10 (beyond Fig. alpha&D's 1.5)"
    crit = f"every energy: median's interval (+- alpha_sys) meets [{1 - DIFFUSIVE_WITHIN:g}, {1 + DIFFUSIVE_WITHIN:g}]"
    if summary.empty or "alpha" not in summary:
        return Claim("regimes", paper, "no paper_alpha_energy_high run", crit, NO_DATA, source)
    rot = summary[~non_rotating(summary)].dropna(subset=["alpha"])
    rows, leaves = [], []
    for e, g in rot.groupby(rot.energy_target if "energy_target" in rot and rot.energy_target.notna().all()
                            else rot.energy.round(3)):
        med, lo, hi = median_ci(g.alpha)
        sys = float(np.nanmedian(g.alpha_sys)) if g.alpha_sys.notna().any() else 0.0
        clo, chi = combined(lo, hi, sys)
        d = float(np.nanmedian(g.D)) if "D" in g and g.D.notna().any() else np.nan
        rows.append(f"{e:g}: {med:.3f} [{clo:.3f}, {chi:.3f}] (n {len(g)}, D {d:.3g})")
        if not (clo <= 1 + DIFFUSIVE_WITHIN and chi >= 1 - DIFFUSIVE_WITHIN):
            leaves.append(f"{e:g}")
    excluded = int(summary.alpha.isna().sum())
    ours = ("median alpha (interval +- alpha_sys) by E: " + "; ".join(rows)
            + f"; leaves [0.9, 1.1] at E = {', '.join(leaves)}" * bool(leaves) + f"; {excluded} groups without alpha")
    return Claim("regimes", paper, ours, crit, verdict(not leaves) if rows else NO_DATA, source)


def _high_tables(runs):
    chosen = [r for r in (runs.latest(s) for s in HIGH) if r is not None]
    parts = [r.table("summary") for r in chosen]
    parts = [p.assign(run=family_label(p)) for p in parts if len(p)]
    return chosen, pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()


def claims(runs) -> list[Claim]:
    chosen, summary, grid = _tables(runs)
    high_runs, high = _high_tables(runs)
    high_claim = high_energy_regime_claim(high, ", ".join(r.ref for r in high_runs))
    if not chosen:
        return [Claim("regimes", "alpha(E) regimes and D(E) slope", "no paper_alpha_energy run", "", NO_DATA), high_claim]
    source = ", ".join(r.ref for r in chosen)
    return [*regime_claims(summary, source), high_claim, d_slope_claim(summary, source),
            diffusive_moments_claim(grid, chosen[0].ref)]


def zeta_groups_figure(summary: pd.DataFrame):
    """zeta(q) of each group in ``summary`` (one line each, named by E, with its 95% bootstrap bars where
    the run stored them), with the uncorrelated walk's zeta = q/2 and the ballistic zeta = q (SI
    fractional moments)."""
    import plotly.graph_objects as go

    orders = zeta_columns(summary.columns)
    if summary.empty or not orders:
        return plots.empty_figure("no fractional moments")
    q, cols = np.array([o for o, _ in orders]), [c for _, c in orders]
    out = go.Figure()
    bounds = all(c + end in summary for c in cols for end in ("_lo", "_hi"))
    for _, row in summary.iterrows():
        points = pd.DataFrame({"zeta": row[cols].to_numpy(float)})
        if bounds:
            points["zeta_lo"], points["zeta_hi"] = (row[[c + end for c in cols]].to_numpy(float) for end in ("_lo", "_hi"))
        out.add_trace(go.Scatter(x=q, y=points.zeta, mode="lines+markers", error_y=plots.zeta_error(points),
                                 name=f"E = {row.energy:.3g}, group {int(row.group)}, α = {row.alpha:.2f}"))
    for slope, name, dash_ in ((0.5, "ζ = q/2 (uncorrelated walk)", "dash"), (1.0, "ζ = q (ballistic)", "dot")):
        out.add_trace(go.Scatter(x=[0, q.max()], y=[0, slope * q.max()], mode="lines", name=name,
                                 line=dict(color="gray", dash=dash_)))
    out.update_layout(xaxis_title="moment order q", yaxis_title="ζ(q)", template=plots.TEMPLATE)
    return out


def figures(runs) -> list:
    chosen, summary, grid = _tables(runs)
    if not chosen:
        return []
    out = [("alpha(E) by initial-condition type (paper Fig. alpha&D, top)", plots.alpha_energy_figure(summary)),
           ("D(E), the paper's slope 0.32 dashed (paper Fig. alpha&D, bottom)", plots.d_energy_figure(summary))]
    _, high = _high_tables(runs)
    if len(high):
        out += [("alpha(E) from 0.7 to 10, beyond the paper's E = 1.5", plots.alpha_energy_figure(high)),
                ("D(E) from 0.7 to 10, beyond the paper's E = 1.5", plots.d_energy_figure(high))]
    if len(grid):
        at = grid[np.isclose(grid.energy_target.to_numpy()[:, None], ZETA_ENERGIES, atol=0.026).any(axis=1)
                  & ((grid.alpha - 1).abs() <= DIFFUSIVE_WITHIN)]
        out.append((f"zeta(q) of the diffusive groups at E = {ZETA_ENERGIES[0]} and {ZETA_ENERGIES[1]} "
                    "(SI fractional moments)", zeta_groups_figure(at)))
    return out


register(__name__, STUDIES, claims, figures)
