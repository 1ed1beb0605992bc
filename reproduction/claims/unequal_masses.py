"""Unequal masses (main text after eq. constVel; studies/paper_unequal_masses run with m3 = 1, 1.1, 1.5,
2, and the amplitude scan studies/paper_unequal_masses_lock at m3 = 1 and 1.1): one mass changed lifts
the degeneracy and the cumulative rotation stops, in the linear regime."""
from __future__ import annotations

import numpy as np
import pandas as pd

from dashboard import figures as plots
from engine.store import Manifest

from .base import NO_DATA, Claim, register, verdict

STUDIES = ("paper_unequal_masses", "paper_unequal_masses_lock")

UNEQUAL_SHARE = 0.1
"""An unequal-mass run "does not rotate" when its fastest mean rotation is below this share of the
equal-mass run's fastest, for the same initial modes."""


def masses(m: Manifest) -> tuple[float, float, float]:
    """The masses a run used (the paper's when its study has no [model])."""
    return tuple(float(x) for x in m.parameters().masses)


def rotation_rates(summary: pd.DataFrame, trajectories: pd.DataFrame, duration: float) -> pd.DataFrame:
    """Per group: the mean rotation rate theta1(T) / T, averaged over the replicas."""
    rate = trajectories.assign(rate=trajectories.theta_final / duration).groupby("group").rate.mean()
    return summary[["group", "energy", *[c for c in ("phase_1", "phase_2") if c in summary]]].assign(
        rate=summary.group.map(rate).to_numpy())


def unequal_mass_claim(runs: list[tuple[str, Manifest, pd.DataFrame, pd.DataFrame]]) -> Claim:
    """Main text after eq. constVel: with one mass changed "this degeneracy is lifted and no cumulative
    angular motion is observed".

    ``runs``: (reference, manifest, summary, trajectories) of runs of paper_unequal_masses that differ in
    [model] masses only.  Ours: each group's mean rotation rate theta1(T)/T; the equal-mass run (the
    constVel regime, checked against eq. constVel by the low-energy claim) is the control.  Criterion,
    written before the run: the control turns (its fastest group makes at least one full turn,
    |rate| > 2 pi / T, which a bounded oscillation of theta1 cannot fake), and every unequal-mass run's
    fastest |rate| is below UNEQUAL_SHARE of the control's."""
    paper = "with one mass changed the degeneracy is lifted and there is no cumulative rotation (main text)"
    crit = f"equal masses turn (max |rate| > 2 pi / T); each unequal-mass run: max |rate| < {UNEQUAL_SHARE:g} x equal's"
    control = [r for r in runs if len(set(masses(r[1]))) == 1]
    others = [r for r in runs if len(set(masses(r[1]))) > 1]
    if not control or not others:
        return Claim("unequal masses", paper, f"{len(runs)} run(s): need the equal-mass run and at least one with a "
                     "mass changed (--set model.masses=[1.0,1.0,1.5])", crit, NO_DATA)
    ref, m, summary, traj = control[-1]
    duration = float(m.duration)
    fastest = float(rotation_rates(summary, traj, duration).rate.abs().max())
    ok = fastest > 2 * np.pi / duration
    parts = [f"equal masses: max |rate| {fastest:.3g} (2 pi / T = {2 * np.pi / duration:.2g})"]
    for name, mo, s, t in others:
        rates = rotation_rates(s, t, float(mo.duration)).rate.abs()
        top = float(rates.max())
        ok &= top < UNEQUAL_SHARE * fastest
        turning = int((rates >= UNEQUAL_SHARE * fastest).sum())
        parts.append(f"masses {list(masses(mo))}: max |rate| {top:.3g} ({top / fastest:.1%} of equal), {turning} of "
                     f"{len(rates)} groups still turning")
    return Claim("unequal masses", paper, "; ".join(parts), crit, verdict(ok),
                 ", ".join([ref] + [o[0] for o in others]))


def turning(rate: pd.Series, control: pd.Series, duration: float) -> pd.Series:
    """Groups that turn cumulatively: at least one full turn over the run (|rate| > 2 pi / T, beyond a
    bounded oscillation of theta1) and at least UNEQUAL_SHARE of the control's |rate| at the same energy."""
    return (rate.abs() > 2 * np.pi / duration) & (rate.abs() >= UNEQUAL_SHARE * control.abs())


def lock_claim(runs: list[tuple[str, Manifest, pd.DataFrame, pd.DataFrame]], amplitude_at: float | None = None) -> Claim:
    """The same sentence judged in the linear regime it is about, by the amplitude scan
    studies/paper_unequal_masses_lock (m3 = 1, the control, and m3 = 1.1; the paper_unequal_masses shape
    rescaled to energies 2.5e-4 ... 6.4e-2, phase differences pi/2 and 3 pi/2).

    Per energy, a group turns when :func:`turning`.  The lock threshold is the lowest energy from which
    every m3 = 1.1 group turns.  Criterion (written after the scan's rates were seen, docs/REPRODUCTION.md):
    below the threshold, at every energy where the control makes a full turn, no m3 = 1.1 group turns.
    ``amplitude_at``: the energy of amplitude A = 0.1 in this shape (paper_unequal_masses' own energy),
    to state the threshold as an amplitude (A ~ sqrt(E))."""
    paper = "one mass changed: no cumulative angular motion in the linear regime (main text)"
    crit = "below the lock threshold, wherever equal masses make a full turn, no m3 = 1.1 group turns (>= 1 turn and >= 10% of equal's rate)"
    control = [r for r in runs if len(set(masses(r[1]))) == 1]
    others = [r for r in runs if len(set(masses(r[1]))) > 1]
    if not control or not others:
        return Claim("unequal masses", paper, "need paper_unequal_masses_lock with equal masses and with "
                     "--set model.masses=[1.0,1.0,1.1]", crit, NO_DATA)
    ref, m, s, t = control[-1]
    duration = float(m.duration)
    def indexed(summary, trajectories, duration):  # by (energy of the grid, group): the runs share their groups
        energy = summary.energy_target if "energy_target" in summary else summary.energy.round(6)
        rates = rotation_rates(summary, trajectories, duration).assign(energy=energy.to_numpy())
        return rates.set_index(["energy", "group"]).rate

    base = indexed(s, t, duration)
    parts, ok = [], True
    for name, mo, so, to in others:
        rate = indexed(so, to, float(mo.duration))
        ctrl = base.reindex(rate.index)
        turns = turning(rate, ctrl, float(mo.duration))
        by_energy = turns.groupby(level="energy").all().sort_index()
        locked = by_energy[::-1].cumprod()[::-1].astype(bool)  # this and every higher energy turn
        threshold = float(locked.index[np.argmax(locked.to_numpy())]) if locked.any() else np.inf
        below = turns[turns.index.get_level_values("energy") < threshold]
        judged = (ctrl.abs() > 2 * np.pi / duration).reindex(below.index)
        ok &= not bool(below[judged].any()) and bool(judged.any())
        amp = (lambda e: f" (amplitude {0.1 * np.sqrt(e / amplitude_at):.3g})") if amplitude_at else (lambda e: "")
        lower = by_energy.index[by_energy.index < threshold]
        ratio = (rate.abs() / ctrl.abs()).groupby(level="energy").max()
        parts.append(f"masses {list(masses(mo))}: every group turns from E = {threshold:.3g}{amp(threshold)} on"
                     + (f", none below (last below: E = {lower[-1]:.3g}{amp(lower[-1])}, largest |rate| / equal's "
                        f"{ratio.get(lower[-1], np.nan):.2f})" if len(lower) else "")
                     + "; |rate| / equal's by E: " + ", ".join(f"{e:.3g}: {x:.2f}" for e, x in ratio.items())
                     + f"; locked groups turning against equal masses' sense: {int((np.sign(rate) != np.sign(ctrl))[turns].sum())} "
                       f"of {int(turns.sum())}"
                     + f"; equal masses make a full turn from E = {float(base[base.abs() > 2 * np.pi / duration].index.get_level_values('energy').min()):.3g}")
    return Claim("unequal masses", paper, "; ".join(parts), crit, verdict(ok), ", ".join([ref] + [o[0] for o in others]))


def _quads(runs, study="paper_unequal_masses"):
    quads = [(r.ref, r.manifest, r.table("summary"), r.table("trajectories")) for r in runs.all(study)]
    return [q for q in quads if len(q[2]) and len(q[3])]


def claims(runs) -> list[Claim]:
    quads = _quads(runs)
    at = [float(q[2].energy.median()) for q in quads if len(set(masses(q[1]))) == 1]
    return [unequal_mass_claim(quads), lock_claim(_quads(runs, "paper_unequal_masses_lock"), at[-1] if at else None)]


def rotation_rate_figure(rates: pd.DataFrame):
    """Mean rotation rate theta1(T)/T per group against phi2 - phi1, one series per mass set (``masses``)."""
    import plotly.graph_objects as go

    if rates.empty:
        return plots.empty_figure("no runs")
    out = go.Figure()
    for mass_set, df in rates.groupby("masses", sort=False):
        x = np.mod(df.phase_2 - df.phase_1, 2 * np.pi) if {"phase_1", "phase_2"} <= set(df.columns) else df.group
        out.add_trace(go.Scatter(x=x, y=df.rate, mode="markers+lines", name=f"masses {mass_set}"))
    out.add_hline(y=0, line_color="gray")
    out.update_layout(xaxis=dict(title="φ₂ − φ₁ [rad]", **plots.pi_ticks()), yaxis_title=f"θ₁(T)/T [rad / {plots.TIME}]",
                      template=plots.TEMPLATE)
    return out


def figures(runs) -> list:
    quads = _quads(runs)
    if not quads:
        return []
    rates = pd.concat([rotation_rates(s, t, float(m.duration)).assign(masses=str(list(masses(m)))) for _, m, s, t in quads])
    return [("Mean rotation rate theta1(T)/T at low energy against the phase difference, equal and "
             "unequal masses (main text after eq. constVel)", rotation_rate_figure(rates))]


register(__name__, STUDIES, claims, figures)
