"""Reflections (main text; studies/paper_reflections): the triangle passes through a collinear shape only
above E = 2/3, rarely just above it and ever more often as E grows."""
from __future__ import annotations

import numpy as np
import pandas as pd

from dashboard import figures as plots
from engine.paper import COLLINEAR_ENERGY

from .base import NO_DATA, Claim, register, verdict

STUDIES = ("paper_reflections",)

RARE_RATE = 1e-5
"""Reflections per unit time that are "rare" just above 2/3: 100 in a run of 1e7 (the paper: "a few")."""


def reflection_rates(points: pd.DataFrame, summary: pd.DataFrame, duration: float) -> pd.DataFrame:
    """Per energy: reflections per unit time per trajectory (twice the upward crossings of w3 = 0, the
    collinear shapes; a reflection there and back is two), and the share of trajectories with any."""
    n = summary.groupby(summary.energy.round(6)).n_trajectories.sum()
    ups = points.groupby(points.energy.round(6)).size() if len(points) else pd.Series(dtype=float)
    anyone = points.groupby(points.energy.round(6)).trajectory.nunique() if len(points) else pd.Series(dtype=float)
    out = pd.DataFrame({"energy": n.index, "trajectories": n.to_numpy()})
    out["rate"] = 2 * out.energy.map(ups).fillna(0).to_numpy() / (out.trajectories * duration)
    out["share_reflecting"] = out.energy.map(anyone).fillna(0).to_numpy() / out.trajectories
    return out


def threshold_law(rates: pd.DataFrame, top: float = 1.0) -> tuple[float, float]:
    """The rate's power law just above the threshold, rate ~ (E - 2/3)^p, fitted by least squares in
    log-log over the energies in (2/3, ``top``] with any reflection; and the distance E - 2/3 at which the
    law reaches RARE_RATE (how far above 2/3 "a few times in 1e7" holds).  (nan, nan) with < 2 energies."""
    near = rates[(rates.energy > COLLINEAR_ENERGY) & (rates.energy <= top) & (rates.rate > 0)]
    if len(near) < 2:
        return np.nan, np.nan
    x, y = np.log(near.energy.to_numpy() - COLLINEAR_ENERGY), np.log(near.rate.to_numpy())
    p, c = np.polyfit(x, y, 1)
    return float(p), float(np.exp((np.log(RARE_RATE) - c) / p)) if p > 0 else np.nan


def reflection_claims(points: pd.DataFrame, summary: pd.DataFrame, duration: float, source: str = "") -> list[Claim]:
    """Main text: the triangle reflects (passes through a collinear shape) only above E_t = 2/3; "just
    above" it does so rarely, "a few times during a run of 1e7", and ever more often as E grows.

    Ours: reflection_rates on the w3 = 0 crossings of paper_reflections.  Criteria, written before the
    run: (a) no reflection at the energies below 2/3, and the rate increases with E above it (Spearman
    correlation of rate and E above 0.9); (b) at the lowest energy above 2/3 the rate is below RARE_RATE.
    Beside (b), threshold_law: how the rate vanishes at 2/3 and how close to 2/3 it is rare (the paper
    gives no energy for "just above")."""
    from scipy.stats import spearmanr

    grows = "no reflection below E = 2/3; reflections more frequent as E grows (main text)"
    rare = "just above 2/3 reflections are rare: a few times in a run of 1e7 (main text)"
    if summary.empty:
        return [Claim("reflections", grows, "no paper_reflections run", "", NO_DATA, source),
                Claim("reflections", rare, "no paper_reflections run", "", NO_DATA, source)]
    rates = reflection_rates(points, summary, duration)
    below, above = rates[rates.energy < COLLINEAR_ENERGY], rates[rates.energy > COLLINEAR_ENERGY]
    rho = spearmanr(above.energy, above.rate).statistic if len(above) > 2 else np.nan
    text = "; ".join(f"E = {e:g}: {r:.3g} per unit time ({s:.0%} of trajectories)"
                     for e, r, s in zip(rates.energy, rates.rate, rates.share_reflecting))
    ok = bool((below.rate == 0).all()) and np.isfinite(rho) and rho > 0.9
    lowest = above.iloc[0] if len(above) else None
    p, width = threshold_law(rates)
    law = (f"; near 2/3 the rate goes as (E - 2/3)^{p:.2f} (E <= 1), below {RARE_RATE:g} up to E - 2/3 = {width:.2g}"
           if np.isfinite(width) else "")
    return [Claim("reflections", grows, f"{text}; Spearman(E, rate) above 2/3 = {rho:.2f}",
                  "none below 2/3; Spearman(E, rate) > 0.9 above", verdict(ok), source),
            Claim("reflections", rare, (f"E = {lowest.energy:g}: {lowest.rate:.3g} per unit time, {lowest.rate * 1e7:.3g} in "
                                        f"1e7; {lowest.share_reflecting:.0%} of the trajectories reflect{law}") if lowest is not None
                  else "no energy above 2/3", f"rate below {RARE_RATE:g} (100 in 1e7) at the lowest energy above 2/3",
                  verdict(lowest is not None and lowest.rate < RARE_RATE), source)]


def claims(runs) -> list[Claim]:
    run = runs.latest("paper_reflections")
    if run is None:
        return reflection_claims(pd.DataFrame(), pd.DataFrame(), np.nan)
    return reflection_claims(run.table("poincare"), run.table("summary"), float(run.manifest.duration), run.ref)


def reflection_rate_figure(rates: pd.DataFrame, threshold: float | None = None):
    """Reflections per unit time against E (log scale; energies with none are left out), the collinear
    threshold as a vertical line."""
    import plotly.graph_objects as go

    df = rates[rates.rate > 0] if len(rates) else rates
    if df.empty:
        return plots.empty_figure("no reflections")
    out = go.Figure(go.Scatter(x=df.energy, y=df.rate, mode="markers+lines", name="reflections per unit time",
                               customdata=df.share_reflecting,
                               hovertemplate="E = %{x:.4g}<br>%{y:.3g} per unit time<br>%{customdata:.0%} of the "
                                             "trajectories reflect<extra></extra>"))
    if threshold is not None:
        out.add_vline(x=threshold, line_dash="dash", line_color="black", annotation_text="collinear from E = 2/3")
    out.update_layout(xaxis_title=plots.label("energy"), yaxis_title=f"reflections per {plots.TIME}", yaxis_type="log",
                      template=plots.TEMPLATE)
    return out


def figures(runs) -> list:
    run = runs.latest("paper_reflections")
    if run is None:
        return []
    rates = reflection_rates(run.table("poincare"), run.table("summary"), float(run.manifest.duration))
    return [("Reflections per unit time against E (none below 2/3)", reflection_rate_figure(rates, COLLINEAR_ENERGY))]


register(__name__, STUDIES, claims, figures)
