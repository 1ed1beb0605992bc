"""The low-energy limit (studies/paper_low_energy): the mean rotation rate of eq. constVel and the
sections' fixed points, on shape-mode initial conditions placed on them."""
from __future__ import annotations

import numpy as np
import pandas as pd

from dashboard import figures as plots
from engine.paper import CONSTVEL, FIXED_POINTS

from .base import NO_DATA, Claim, register, verdict

STUDIES = ("paper_low_energy",)


def constvel_table(summary: pd.DataFrame, trajectories: pd.DataFrame, duration: float) -> pd.DataFrame:
    """Per group: the measured mean rotation rate theta1(T)/T (mean over replicas) beside eq. constVel,
    (1/16) sqrt(3/2) A1 A2 sin(phi1 - phi2) with the shape-mode amplitudes and phases of the group.
    ``error`` is (measured - predicted) / ((1/16) sqrt(3/2) A1 A2), the error relative to the rate scale;
    empty without a summary or trajectories."""
    if summary.empty or trajectories.empty:
        return pd.DataFrame()
    ok = trajectories[trajectories.status == 0]
    rate = (ok.groupby("group").theta_final.mean() / duration).rename("measured")
    df = summary.set_index("group").join(rate)
    scale = CONSTVEL * df.amplitude_1 * df.amplitude_2
    df["predicted"] = scale * np.sin(df.phase_1 - df.phase_2)
    df["error"] = (df.measured - df.predicted) / scale
    return df.reset_index()


def constvel_claim(table: pd.DataFrame, source: str = "") -> Claim:
    """eq. constVel holds at low energy.  Criterion: every group's error within 5% of the rate scale
    (1/16) sqrt(3/2) A1 A2 (the next order in the amplitudes is a few per cent at A ~ 0.1)."""
    paper = "theta1 turns at (1/16) sqrt(3/2) A1 A2 sin(phi1 - phi2) (eq. constVel)"
    if table.empty:
        return Claim("low energy", paper, "no low-energy run", "", NO_DATA, source)
    worst = table.loc[table.error.abs().idxmax()]
    by_ratio = table.error.abs().groupby((table.amplitude_2 / table.amplitude_1).round(3)).max()
    return Claim("low energy", paper,
                 f"{len(table)} initial conditions: rms error {np.sqrt(np.mean(table.error**2)):.2%}, largest "
                 f"{worst.error:+.2%} at A2/A1 = {worst.amplitude_2 / worst.amplitude_1:.3g}, "
                 f"phi1 - phi2 = {np.mod(worst.phase_1 - worst.phase_2, 2 * np.pi):.3g}; largest |error| by A2/A1: "
                 + ", ".join(f"{r:g}: {e:.1%}" for r, e in by_ratio.items()),
                 "every |error| <= 5% of (1/16) sqrt(3/2) A1 A2", verdict(table.error.abs().max() <= 0.05), source)


def fixed_point_claims(summary: pd.DataFrame, poincare: pd.DataFrame, source: str = "") -> list[Claim]:
    """SI: fixed points of the sections at J1/J2 = 0.5, psi1 = pi/2 or 3 pi/2 (steady rotation) and at
    psi1 = pi with J1/J2 = 1 or 0.25 (no mean rotation).

    Ours: initial conditions placed on each predicted point (shape modes with A2/A1 = 1, sqrt 3 or 0.1
    and the matching phase difference, studies/paper_low_energy.toml); the largest distance of their
    crossings from it.  Criterion: J1/J2 within 0.05 and psi1 within 0.2 rad for every crossing.  At
    J1/J2 -> 1 the angle psi1 is undefined (the second degenerate action vanishes), so that point is
    judged on J1/J2 alone."""
    out = []
    crit = "every crossing within 0.05 in J1/J2 and 0.2 rad in psi1"
    for ratio, phase, j_pred, psi_pred in FIXED_POINTS:
        paper = f"fixed point J1/J2 = {j_pred:g}, psi1 = {psi_pred / np.pi:g} pi"
        if summary.empty or poincare.empty or "amplitude_ratio" not in summary:
            out.append(Claim("sections", paper, "no section run with these initial conditions", crit, NO_DATA, source))
            continue
        dphase = np.angle(np.exp(1j * (summary.phase_1 - summary.phase_2 - phase)))
        groups = summary.group[np.isclose(summary.amplitude_ratio, ratio, rtol=1e-3) & (np.abs(dphase) < 1e-6)]
        pts = poincare[poincare.group.isin(groups)]
        if pts.empty:
            out.append(Claim("sections", paper, "no crossings for this initial condition", crit, NO_DATA, source))
            continue
        dj = float((pts.J1_over_J2 - j_pred).abs().max())
        dpsi = float(np.abs(np.angle(np.exp(1j * (pts.psi1 - psi_pred)))).max())
        judged_on_psi = j_pred < 1
        ok = dj <= 0.05 and (dpsi <= 0.2 or not judged_on_psi)
        ours = f"{len(pts)} crossings: max |d(J1/J2)| = {dj:.3g}" + \
               (f", max |d psi1| = {dpsi:.3g} rad" if judged_on_psi else " (psi1 undefined at J1/J2 = 1)")
        out.append(Claim("sections", paper, ours, crit, verdict(ok), source))
    return out


def _table(runs, run) -> pd.DataFrame:
    return runs.memo("constvel", lambda: constvel_table(run.table("summary"), run.table("trajectories"),
                                                       float(run.manifest.duration)))


def claims(runs) -> list[Claim]:
    run = runs.latest("paper_low_energy")
    if run is None:
        return [Claim("low energy", "eq. constVel and the sections' fixed points", "no paper_low_energy run", "",
                      NO_DATA)]
    return [constvel_claim(_table(runs, run), run.ref), *fixed_point_claims(run.table("summary"), run.table("poincare"),
                                                                            run.ref)]


def constvel_figure(table: pd.DataFrame):
    """Measured mean rotation rate against eq. constVel, one point per initial condition, the identity line."""
    import plotly.graph_objects as go

    if table.empty or not {"measured", "predicted"} <= set(table.columns):
        return plots.empty_figure("no low-energy run")
    ratio = table.amplitude_2 / table.amplitude_1
    out = go.Figure(go.Scatter(
        x=table.predicted, y=table.measured, mode="markers", marker=dict(color=ratio, showscale=True, size=9,
                                                                           colorbar=dict(title="A2/A1")),
        text=[f"A2/A1 = {r:.3g}, phi1 - phi2 = {np.mod(a - b, 2 * np.pi):.3g}"
              for r, a, b in zip(ratio, table.phase_1, table.phase_2)], name="initial conditions"))
    lim = float(np.nanmax(np.abs(table[["measured", "predicted"]].to_numpy()))) * 1.1
    out.add_trace(go.Scatter(x=[-lim, lim], y=[-lim, lim], mode="lines", name="eq. constVel",
                             line=dict(dash="dash", color="black")))
    out.update_layout(xaxis_title="predicted rate (1/16) sqrt(3/2) A1 A2 sin(phi1 - phi2)",
                      yaxis_title="measured theta1(T) / T", template=plots.TEMPLATE)
    return out


def figures(runs) -> list:
    run = runs.latest("paper_low_energy")
    if run is None:
        return []
    return [("Low-energy rotation rate against eq. constVel", constvel_figure(_table(runs, run)))]


register(__name__, STUDIES, claims, figures)
