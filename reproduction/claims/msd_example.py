"""The SI's MSD example (studies/paper_msd_example): alpha = 1.85 at A1 = A2 = A3 = 1.3, phi2 = pi/8, and
the shape of its fractional moments."""
from __future__ import annotations

import numpy as np
import pandas as pd

from dashboard import figures as plots
from engine.paper import ALPHA_MSD_EXAMPLE

from .base import NO_DATA, Claim, combined, fmt, register, verdict
from .features import ageing_claim, ergodicity_claims, propagator_claims

STUDIES = ("paper_msd_example",)


def levy_zeta_shape(row, nu: float) -> tuple[bool, str]:
    """zeta(q) of a Levy walk with 1 < nu < 2 (Rebenshtok et al. 2014): slope 1/nu below q = nu, 1 above.
    Judged: high-q slope within 0.15 of 1, a kink (low-q slope at least 0.1 below it) and, with nu
    known, low-q slope within 0.15 of 1/nu and the break within 0.5 of nu."""
    high, low, qc = row.zeta_slope_high, row.zeta_slope_low, row.zeta_q_c
    ok = abs(high - 1) <= 0.15 and high - low >= 0.1
    text = f"zeta slopes {low:.3g} below q = {qc:.3g}, {high:.3g} above"
    if np.isfinite(nu) and 1 < nu < 2:
        ok = ok and abs(low - 1 / nu) <= 0.15 and abs(qc - nu) <= 0.5
        text += f"; a Levy walk with nu = {nu:.3g} has {1 / nu:.3g} below q = {nu:.3g}, 1 above"
    elif np.isfinite(nu):
        text += f"; nu = {nu:.3g} is outside (1, 2)"
    return bool(ok), text


def msd_example_claims(summary: pd.DataFrame, source: str = "") -> list[Claim]:
    """SI "Calculating the MSD": alpha = 1.85 at A = 1.3, phi2 = pi/8, and a bilinear zeta(q).

    Criteria: 1.85 inside our 95% bootstrap interval widened by alpha_sys (the window systematic) and by
    0.005 (rounding); zeta(q) of the Levy-walk shape (:func:`levy_zeta_shape`) for the nu = 3 - alpha the
    run's own alpha implies (revised, docs/REPRODUCTION.md: the paper claims the shape only; the first
    criterion used the bout tail's nu, whose mismatch with alpha is the alpha = 3 - nu claim's, not this
    one's)."""
    out = []
    crit = "1.85 inside our 95% interval +- alpha_sys (+- 0.005 rounding)"
    if summary.empty or "alpha" not in summary:
        return [Claim("MSD example", "alpha = 1.85", "no summary", crit, NO_DATA, source)]
    row = summary.iloc[0]
    sys = float(row.get("alpha_sys", 0.0))
    lo, hi = combined(row.alpha_lo, row.alpha_hi, sys)
    windows = (f"; shorter window {row.alpha_shorter:.3g}, longer {row.alpha_longer:.3g}"
               if "alpha_shorter" in row else "")
    collapsed = "; the bootstrap interval has collapsed (replicas never separated)" if row.get("alpha_ci_collapsed", False) else ""
    out.append(Claim("MSD example", "alpha = 1.85 (10 replicas, d = 5000, T = 1e7)",
                     f"alpha = {fmt(row.alpha, row.alpha_lo, row.alpha_hi)} +- {sys:.2g} (window){windows}{collapsed}",
                     crit, verdict(lo - 0.005 <= ALPHA_MSD_EXAMPLE <= hi + 0.005), source))
    if "zeta_slope_low" in summary:
        implied = 3 - float(row.alpha)
        ok, text = levy_zeta_shape(row, implied)
        tail = float(row.get("nu", np.nan))
        if np.isfinite(tail):
            text += (f" (the nu alpha implies, 3 - alpha); the bout tail's own nu = {tail:.3g} would put the break at "
                     f"{tail:.3g} with slope {1 / tail:.3g} below: that mismatch is the alpha = 3 - nu row's")
        out.append(Claim("MSD example", "the fractional moments' exponents zeta(q) are bilinear (Levy walk)", text,
                         "high-q slope within 0.15 of 1, low-q slope >= 0.1 below it; low-q slope within 0.15 of "
                         "1/nu and break within 0.5 of nu for the nu = 3 - alpha the run's alpha implies",
                         verdict(ok), source))
    return out


def claims(runs) -> list[Claim]:
    run = runs.latest("paper_msd_example")
    if run is None:
        return [Claim("MSD example", "alpha = 1.85", "no paper_msd_example run", "", NO_DATA)]
    summary = run.table("summary")
    return (msd_example_claims(summary, run.ref) + ergodicity_claims(summary, "MSD example", run.ref)
            + propagator_claims(summary, run.table("propagator"), run.manifest.fit_window, "MSD example", run.ref,
                                run.table("series"), run.manifest.bout_window)
            + [ageing_claim(run.table("ergodicity"), run.table("ageing"), run.manifest.fit_window, "MSD example", run.ref,
                             summary)])


def moments_figure(msd: pd.DataFrame, estimator: str = "segments"):
    """The fractional moments S_q(t) = <|theta(t0 + t) - theta(t0)|^q> against the lag (log-log), each
    divided by its value at the first lag so that the slopes zeta(q) compare on one plot (SI Fig. MSD)."""
    import plotly.graph_objects as go

    cols = [c for c in msd.columns if c.startswith("S_")] if not msd.empty else []
    if not cols:
        return plots.empty_figure("no moments stored")
    df = msd[msd.estimator == estimator] if "estimator" in msd else msd
    df = df[df.group == df.group.iloc[0]].sort_values("lag")
    out = go.Figure()
    for c in sorted(cols, key=lambda c: float(c[2:])):
        y = df[c].to_numpy()
        out.add_trace(go.Scatter(x=df.lag, y=y / y[0], mode="lines+markers", name=f"q = {c[2:]}"))
    out.update_layout(xaxis_type="log", yaxis_type="log", xaxis_title=plots.label("lag"),
                      yaxis_title="S_q(t) / S_q(t₁)", template=plots.TEMPLATE)
    return out


def figures(runs) -> list:
    run = runs.latest("paper_msd_example")
    if run is None:
        return []
    summary, window = run.table("summary"), run.manifest.fit_window
    alpha = float(summary.alpha.iloc[0]) if len(summary) and "alpha" in summary else np.nan
    return [("MSD example: fractional moments S_q(t) (SI Fig. MSD d)", moments_figure(run.table("msd"))),
            ("MSD example, beyond the paper: EAMSD from t = 0 and from later starts against the mean TAMSD (ageing)",
             plots.ergodicity_figure(run.table("ergodicity"), run.table("ageing"))),
            ("MSD example, beyond the paper: the propagator and its collapse under mu = 3 - alpha, fronts marked",
             plots.propagator_figure(run.table("propagator"), alpha, window))]


register(__name__, STUDIES, claims, figures)
