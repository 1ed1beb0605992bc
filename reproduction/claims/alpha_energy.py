"""alpha(E) and D(E) (paper Fig. alpha&D; studies paper_alpha_energy and paper_alpha_energy_random): the
three regimes and where they begin, the slope of D(E), and the fractional moments where alpha = 1."""
from __future__ import annotations

import numpy as np
import pandas as pd

from dashboard import figures as plots
from engine.paper import D_SLOPE, REGIME_HIGH, REGIME_LOW
from engine.regimes import BALLISTIC_FROM, DIFFUSIVE_WITHIN, non_rotating

from .base import NO_DATA, Claim, combined, fmt, median_ci, register, verdict

STUDIES = ("paper_alpha_energy", "paper_alpha_energy_random")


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


def boundary_claims(summary: pd.DataFrame, source: str = "") -> list[Claim]:
    """Where the regimes begin (paper: "at around E = 0.35 trajectories begin to change from ballistic
    angular motion to anomalous diffusion ... at around E = 0.7 trajectories begin to change to regular
    diffusion").

    Ours: the onset from the median alpha over the rotating initial conditions of each energy: the
    lowest energy from which, at every higher energy of the grid, the median is below 1.9 (no longer
    ballistic), respectively below 1.1 (diffusive); each family's onset beside it when the summary has a
    ``run`` column (one label per initial-condition family).  Criterion: the pooled onset within 0.1 of
    the paper's value (the paper reads its boundaries off a plot)."""
    if summary.empty or "alpha" not in summary:
        return []
    rot = summary[~non_rotating(summary)]
    median = rot.groupby(rot.energy.round(6)).alpha.median().sort_index()
    spacing = float(np.median(np.diff(median.index))) if len(median) > 1 else np.nan
    out = []
    for level, paper, e_paper in ((BALLISTIC_FROM, "ballistic motion begins to end around E = 0.35", REGIME_LOW),
                                  (1 + DIFFUSIVE_WITHIN, "regular diffusion (alpha = 1) begins around E = 0.7", REGIME_HIGH)):
        onset = _onset(median, level)
        ours = (f"median alpha below {level:g} from E = {onset:.3g} on; grid spacing {spacing:.2g}"
                if np.isfinite(onset) else f"the median never stays below {level:g}")
        if "run" in rot and rot.run.nunique() > 1:  # one series per initial-condition family
            per = {k: _onset(g.groupby(g.energy.round(6)).alpha.median().sort_index(), level) for k, g in rot.groupby("run")}
            ours += "; by family: " + ", ".join(f"{k}: {v:.3g}" for k, v in per.items())
        out.append(Claim("regimes", paper, ours, "onset within 0.1 of the paper's value",
                         verdict(np.isfinite(onset) and abs(onset - e_paper) <= 0.1), source))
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
    interval widened by the range systematic and by 0.005 (the paper's rounding)."""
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
                 f"{len(summary[summary.energy >= 0.7]) - len(ok[ok.energy >= 0.7])} with E >= 0.7 not diffusive",
                 crit, verdict(clo - 0.005 <= D_SLOPE <= chi + 0.005), source)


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
    ZETA_DEPARTS of 1/2 (the walk's scaling for the typical displacement)."""
    paper = "alpha = 1 yet zeta(q) departs from q/2 at high q (SI fractional moments)"
    crit = (f"at E = {ZETA_ENERGIES[0]} and {ZETA_ENERGIES[1]}: >= 2 diffusive groups, each with high-q slope > "
            f"{0.5 + ZETA_DEPARTS:g}, median low-q slope within {ZETA_DEPARTS:g} of 0.5")
    need = {"energy", "alpha", "zeta_slope_low", "zeta_slope_high", "zeta_q_c"}
    if summary.empty or not need <= set(summary.columns):
        return Claim("moments at alpha = 1", paper, "no fractional moments", crit, NO_DATA, source)
    key = summary["energy_target"] if "energy_target" in summary else summary["energy"]
    parts, ok = [], True
    for e in ZETA_ENERGIES:
        at = summary[np.isclose(key, e, atol=0.026) & ((summary.alpha - 1).abs() <= DIFFUSIVE_WITHIN)]
        if len(at) < 2:
            parts.append(f"E = {e}: {len(at)} diffusive group(s)")
            ok = False
            continue
        high, low = at.zeta_slope_high.to_numpy(), at.zeta_slope_low.to_numpy()
        ok &= bool(np.all(high > 0.5 + ZETA_DEPARTS) and abs(np.median(low) - 0.5) <= ZETA_DEPARTS)
        parts.append(f"E = {e}: {len(at)} diffusive groups, high-q slopes {', '.join(f'{x:.2f}' for x in np.sort(high))} "
                     f"(zeta(6) = {', '.join(f'{x:.2f}' for x in np.sort(at['zeta_6']))} against 3), median low-q slope "
                     f"{np.median(low):.2f}, median q_c {np.median(at.zeta_q_c):.2f}")
    return Claim("moments at alpha = 1", paper, "; ".join(parts), crit, verdict(ok), source)


def family_label(summary: pd.DataFrame) -> pd.Series:
    """One series per initial-condition type: the phase difference, or 'random' for the energy shell."""
    if "phase_difference" in summary:
        return summary.phase_difference.map(lambda p: f"phase difference {p:.4g}")
    return pd.Series("random (energy shell)", index=summary.index)


def _tables(runs):
    """The runs of both studies and their summaries, one initial-condition family per series."""
    chosen = [r for r in (runs.latest(s) for s in STUDIES) if r is not None]
    tables = [(run, run.table("summary")) for run in chosen]
    parts = [s.assign(run=family_label(s)) for _, s in tables if len(s)]
    summary = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()
    grid = next((s for r, s in tables if r.study.startswith("paper_alpha_energy") and "energy_target" in s),
                pd.DataFrame())  # the normal-mode grid: exact energies
    return chosen, summary, grid


def claims(runs) -> list[Claim]:
    chosen, summary, grid = _tables(runs)
    if not chosen:
        return [Claim("regimes", "alpha(E) regimes and D(E) slope", "no paper_alpha_energy run", "", NO_DATA)]
    source = ", ".join(r.ref for r in chosen)
    return [*regime_claims(summary, source), d_slope_claim(summary, source), diffusive_moments_claim(grid, chosen[0].ref)]


def zeta_groups_figure(summary: pd.DataFrame):
    """zeta(q) of each group in ``summary`` (one line each, named by E), with the uncorrelated walk's
    zeta = q/2 and the ballistic zeta = q (SI fractional moments)."""
    import plotly.graph_objects as go

    cols = sorted((c for c in summary.columns if c.startswith("zeta_") and c[5:6].isdigit()), key=lambda c: float(c[5:]))
    if summary.empty or not cols:
        return plots.empty_figure("no fractional moments")
    q = np.array([float(c[5:]) for c in cols])
    out = go.Figure()
    for _, row in summary.iterrows():
        out.add_trace(go.Scatter(x=q, y=row[cols].to_numpy(float), mode="lines+markers",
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
    if len(grid):
        at = grid[np.isclose(grid.energy_target.to_numpy()[:, None], ZETA_ENERGIES, atol=0.026).any(axis=1)
                  & ((grid.alpha - 1).abs() <= DIFFUSIVE_WITHIN)]
        out.append((f"zeta(q) of the diffusive groups at E = {ZETA_ENERGIES[0]} and {ZETA_ENERGIES[1]} "
                    "(SI fractional moments)", zeta_groups_figure(at)))
    return out


register(__name__, STUDIES, claims, figures)
