"""Strobing in the unreflected orientation (main text; studies/paper_reflection_strobe): theta1 strobed
only where the triangle is unreflected gives the same MSD exponent."""
from __future__ import annotations

import numpy as np
import pandas as pd

from dashboard import figures as plots
from engine.analysis import held_where, series_alpha

from .base import NO_DATA, Claim, register, verdict
from .features import series_with

STUDIES = ("paper_reflection_strobe",)

STROBE_AGREE = 0.1
"""Two alphas of one trajectory agree within the diffusive band's half-width."""


def strobed_alphas(series: pd.DataFrame, params=None, window=(250.0, 2500.0)) -> pd.DataFrame:
    """Per kept trajectory: alpha of the whole theta1 series, alpha of theta1 held at its last value in the
    unreflected orientation (w3 > 0, from the stored positions), and the share of strobes unreflected
    (engine.analysis.series_alpha over ``window``, the default fit window of d = 5000)."""
    from engine import model

    rows = []
    params = params or model.Parameters()
    for traj, one in series.groupby("trajectory"):
        one = one.sort_values("time")
        q = one[["x1", "y1", "x2", "y2", "x3", "y3"]].to_numpy().reshape(-1, 3, 2)
        w3 = model.shape_coordinates(params, q)[:, 2]
        dt = float(np.median(np.diff(one.time.to_numpy())))
        theta = one.theta.to_numpy()
        held = held_where(theta, w3 > 0)
        held = held[np.isfinite(held)]
        rows.append({"trajectory": traj, "group": int(one.group.iloc[0]), "energy": float(one.energy.iloc[0])
                     if "energy" in one else np.nan, "alpha": series_alpha(theta, dt, window),
                     "alpha_strobed": series_alpha(held, dt, window), "unreflected": float((w3 > 0).mean())})
    return pd.DataFrame(rows)


def strobe_claim(table: pd.DataFrame, source: str = "") -> Claim:
    """Main text: strobing theta1 only when the triangle is near its unreflected orientation gives the same
    MSD exponent (so reflections do not make the random walk).  Ours: strobed_alphas on the kept series of
    paper_reflection_strobe (E = 1.0 and 1.5, where reflections are frequent).  Criterion, written before
    the run: for every trajectory the two alphas differ by at most STROBE_AGREE, and the trajectories do
    reflect (the unreflected share is below 0.9)."""
    paper = "strobing theta1 only near the unreflected orientation gives the same MSD exponent (main text)"
    crit = f"every trajectory: |alpha(strobed) - alpha(all)| <= {STROBE_AGREE:g}, and unreflected share < 0.9"
    if table.empty:
        return Claim("reflections", paper, "no paper_reflection_strobe series", crit, NO_DATA, source)
    d = (table.alpha_strobed - table.alpha).abs()
    ok = bool((d <= STROBE_AGREE).all() and (table.unreflected < 0.9).all())
    return Claim("reflections", paper, "; ".join(
        f"E = {e:g}: alpha {r.alpha:.3f} -> {r.alpha_strobed:.3f} strobed ({r.unreflected:.0%} of the time unreflected)"
        for e, r in zip(table.energy, table.itertuples())), crit, verdict(ok), source)


def _table(runs, run):
    return runs.memo("strobe", lambda: strobed_alphas(series_with(run, "energy"), run.manifest.parameters()))


def claims(runs) -> list[Claim]:
    run = runs.latest("paper_reflection_strobe")
    if run is None:
        return [strobe_claim(pd.DataFrame())]
    return [strobe_claim(_table(runs, run), run.ref)]


def strobe_figure(table: pd.DataFrame):
    """alpha of theta1 strobed in the unreflected orientation against alpha of the whole series, one point
    per trajectory coloured by E, with the identity line."""
    import plotly.graph_objects as go

    if table.empty:
        return plots.empty_figure("no series")
    out = go.Figure(go.Scatter(x=table.alpha, y=table.alpha_strobed, mode="markers", name="trajectories",
                               marker=dict(size=9, color=table.energy, colorscale="Viridis", colorbar=dict(title="E"))))
    lo, hi = float(min(table.alpha.min(), table.alpha_strobed.min())) - 0.05, float(max(table.alpha.max(),
                                                                                         table.alpha_strobed.max())) + 0.05
    out.add_trace(go.Scatter(x=[lo, hi], y=[lo, hi], mode="lines", name="equal", line=dict(dash="dash", color="gray")))
    out.update_layout(xaxis_title="α, whole series", yaxis_title="α, strobed where w₃ > 0", template=plots.TEMPLATE)
    return out


def figures(runs) -> list:
    run = runs.latest("paper_reflection_strobe")
    table = _table(runs, run) if run is not None else pd.DataFrame()
    if table.empty:
        return []
    return [("alpha from theta1 strobed only in the unreflected orientation, against the whole series",
             strobe_figure(table))]


register(__name__, STUDIES, claims, figures)
