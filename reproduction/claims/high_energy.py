"""Towards the integrable limit (beyond the paper; studies/high_energy, beside paper_zero_rest_length):
the Lyapunov exponent and alpha from E = 1.5 to 1e4."""
from __future__ import annotations

import numpy as np
import pandas as pd

from dashboard import figures as plots
from engine.observables.bouts import MEAN_PERIOD
from engine.regimes import BALLISTIC_FROM, regular_bound

from .base import NO_DATA, Claim, register, verdict

STUDIES = ("high_energy", "paper_zero_rest_length")

MIN_FITTED = 5
"""Fitted samples an energy needs before its median alpha is judged."""


def reversal_rates(summary: pd.DataFrame, duration: float) -> pd.Series:
    """Per energy: completed bouts (reversals of theta1's direction) per unit time per trajectory, from
    the bouts observer's counts (summary ``n_bouts`` over ``n_trajectories`` x ``duration``)."""
    if "n_bouts" not in summary or not duration:
        return pd.Series(dtype=float)
    by = summary.groupby(summary.energy.round(6))
    return by.n_bouts.sum() / (by.n_trajectories.sum() * duration)


def high_energy_claims(summary: pd.DataFrame, trajectories: pd.DataFrame, source: str = "",
                       duration: float | None = None) -> list[Claim]:
    """Beyond the paper: it expects the system to approach the zero-rest-length (integrable) behaviour at
    "extremely high energy" without exploring it.  Ours, per energy of studies/high_energy.toml (1.5 to 1e4,
    collisions allowed).  Criteria, written before the run: at the highest energy (a) the median Lyapunov
    exponent is at most a third of the scan's largest median, and (b) the median alpha is at least 1.9
    (zero rest length: 2).  Revisions after the first outcome (docs/REPRODUCTION.md): lambda is read from
    every trajectory (the trajectories table), not only the fitted ones, since the exclusions are of theta1
    near collisions and do not touch lambda; alpha is judged only with at least MIN_FITTED fitted samples
    at the highest energy.  With ``duration`` and a bouts observer, the text adds how often theta1 reverses
    (reversal_rates) and its power law above E = 10: what keeps alpha from 2."""
    paper = "at extremely high energy the system approaches the zero-rest-length, integrable behaviour (expected, not explored)"
    crit_l = "highest E: median lambda (every trajectory) <= 1/3 of the scan's largest"
    crit_a = f"highest E: median alpha >= 1.9 over >= {MIN_FITTED} fitted samples"
    if summary.empty or trajectories.empty or "lyapunov" not in trajectories:
        return [Claim("high energy", paper + ": lambda", "no high_energy run", crit_l, NO_DATA, source),
                Claim("high energy", paper + ": alpha", "no high_energy run", crit_a, NO_DATA, source)]
    lam = trajectories.groupby(trajectories.energy.round(6)).lyapunov.median()
    energies = lam.index.to_numpy()
    big = energies >= 10
    power = lambda y: float(np.polyfit(np.log(energies[big]), np.log(y[big]), 1)[0]) if big.sum() >= 2 else np.nan  # noqa: E731
    lam_ok = bool(lam.iloc[-1] <= lam.max() / 3)
    rows = summary.dropna(subset=["alpha"])
    fitted = rows.groupby(rows.energy.round(6).to_numpy()).alpha
    n_fit, med = fitted.size(), fitted.median()
    excluded = (trajectories.status != 0).groupby(trajectories.energy.round(6)).sum()
    top = energies[-1]
    lam_text = (", ".join(f"{e:g}: {v:.3g}" for e, v in lam.items()) +
                f"; lambda ~ E^{power(lam.to_numpy()):.2f} for E >= 10 (the perturbation L / r falls like E^-1/2)")
    alpha_text = "; ".join(f"E = {e:g}: {int(n_fit.get(e, 0))} fitted, {int(excluded.get(e, 0))} excluded, median alpha "
                           f"{med.get(e, np.nan):.3f}" for e in energies)
    rates = reversal_rates(summary, duration).reindex(energies)
    if rates.notna().all() and (rates > 0).all():
        alpha_text += ("; theta1 reverses " + ", ".join(f"{r:.3g}" for r in rates) + " times per unit time, "
                       f"~ E^{power(rates.to_numpy()):.2f} for E >= 10")
    judged = int(n_fit.get(top, 0)) >= MIN_FITTED
    return [Claim("high energy", paper + ": lambda", "median lambda by E: " + lam_text, crit_l, verdict(lam_ok), source),
            Claim("high energy", paper + ": alpha", alpha_text, crit_a,
                  verdict(med.get(top, np.nan) >= BALLISTIC_FROM) if judged else NO_DATA, source)]


BELOW_SCALE = (1 / 30, 1 / 3)
"""The lags "well below" the secular time scale tau: [tau / 30, tau / 3], from at least SHORTEST_LAG."""
SHORTEST_LAG = 5 * MEAN_PERIOD
"""Shorter lags see the shape oscillation of theta1, not its drift."""
MIN_SPAN = 10 ** 0.5
"""A below-scale window must span half a decade to be fitted."""


def orbit_kinds(summary: pd.DataFrame, trajectories: pd.DataFrame, duration: float) -> pd.DataFrame:
    """Per trajectory (one per group here): its energy, lambda, reversals (completed bouts plus censored
    ones that ended), the secular time scale tau = T / (reversals + 1) (the mean time theta1 keeps one
    sense) and its kind: ``regular`` (lambda below engine.regimes.regular_bound, no reversal: one sense
    throughout), ``reversing`` (regular, but theta1 reverses: a periodically reversing orbit) or
    ``chaotic``."""
    per = summary.set_index("group")
    t = trajectories.assign(reversals=trajectories.group.map(per.n_bouts).fillna(0).to_numpy())
    t["tau"] = duration / (t.reversals + 1)
    regular = t.lyapunov < regular_bound(duration)
    t["kind"] = np.where(~regular, "chaotic", np.where(t.reversals > 0, "reversing", "regular"))
    return t


def alpha_below(msd: pd.DataFrame, scale: pd.Series) -> pd.Series:
    """Per group: the log-log slope of S_2 (segment estimator) over [tau / 30, tau / 3] (BELOW_SCALE, from at
    least SHORTEST_LAG), tau the group's energy's time scale (``scale``, by group); NaN where that window
    spans less than MIN_SPAN or holds fewer than 3 lags."""
    if msd.empty:
        return pd.Series(dtype=float)
    seg = msd[msd.estimator == "segments"] if "estimator" in msd else msd
    out = {}
    for g, df in seg.groupby("group"):
        tau = scale.get(g, np.nan)
        lo, hi = max(SHORTEST_LAG, tau * BELOW_SCALE[0]), tau * BELOW_SCALE[1]
        sel = df[(df.lag >= lo) & (df.lag <= hi) & (df.msd > 0)]
        out[g] = (float(np.polyfit(np.log(sel.lag), np.log(sel.msd), 1)[0])
                  if hi / lo >= MIN_SPAN and len(sel) >= 3 else np.nan)
    return pd.Series(out)


def secular_claim(summary: pd.DataFrame, trajectories: pd.DataFrame, msd: pd.DataFrame, duration: float,
                  source: str = "") -> Claim:
    """Towards the integrable limit, measured on its own time scale: near the zero-rest-length limit theta1
    keeps one sense for a secular time tau that grows with E (the perturbation L / r ~ E^-1/2), so a
    fixed MSD window mixes orbits of different kinds and scales.  Ours, per energy of high_energy: the
    median tau (:func:`orbit_kinds`), its power law in E above 10, the share of regular, periodically
    reversing and chaotic orbits, and the median alpha on lags well below tau (:func:`alpha_below`).
    Criterion, written before this reading of the run: at the highest energy the median alpha below the
    time scale is at least 1.9 (ballistic on its own scale), over at least MIN_FITTED fitted windows."""
    paper = ("at extremely high energy the system approaches the zero-rest-length behaviour: alpha on lags well below "
             "the secular time scale (ours, beyond the paper)")
    crit = f"highest E: median alpha on [tau/30, tau/3] >= {BALLISTIC_FROM:g} over >= {MIN_FITTED} trajectories"
    if summary.empty or trajectories.empty or "lyapunov" not in trajectories or "n_bouts" not in summary:
        return Claim("high energy", paper, "no high_energy run with bouts and Lyapunov exponents", crit, NO_DATA, source)
    kinds = orbit_kinds(summary, trajectories, duration)
    energy = kinds.energy.round(6)
    tau = kinds.groupby(energy).tau.median()
    below = alpha_below(msd, kinds.set_index("group").energy.round(6).map(tau))
    kinds["alpha_below"] = kinds.group.map(below)
    big = tau.index.to_numpy() >= 10
    slope = float(np.polyfit(np.log(tau.index[big]), np.log(tau.to_numpy()[big]), 1)[0]) if big.sum() >= 2 else np.nan
    rows = []
    for e, g in kinds.groupby(energy):
        share = g.kind.value_counts(normalize=True)
        fitted = g.alpha_below.dropna()
        rows.append(f"E = {e:g}: tau {tau[e]:.3g}, kinds regular {share.get('regular', 0):.0%} / reversing "
                    f"{share.get('reversing', 0):.0%} / chaotic {share.get('chaotic', 0):.0%}, alpha below tau "
                    + (f"{fitted.median():.3f} ({len(fitted)})" if len(fitted) else "n/a (no window of half a decade above "
                       f"{SHORTEST_LAG:.3g})"))
    top = kinds[energy == energy.max()].alpha_below.dropna()
    judged = len(top) >= MIN_FITTED
    return Claim("high energy", paper, "; ".join(rows) + f"; tau ~ E^{slope:.2f} for E >= 10", crit,
                 verdict(top.median() >= BALLISTIC_FROM) if judged else NO_DATA, source)


def claims(runs) -> list[Claim]:
    run = runs.latest("high_energy")
    if run is None:
        return high_energy_claims(pd.DataFrame(), pd.DataFrame())
    summary, trajectories = run.table("summary"), run.table("trajectories")
    duration = run.manifest.duration
    return [*high_energy_claims(summary, trajectories, run.ref, duration),
            secular_claim(summary, trajectories, run.table("msd"), float(duration), run.ref)]


def lyapunov_energy_figure(summary: pd.DataFrame):
    """The Lyapunov exponent of each row (a group or a trajectory) against E (log-log), one series per
    run; rows with lambda <= 0 (regular, at round-off) are drawn at the axis floor."""
    import plotly.graph_objects as go

    if summary.empty or "lyapunov" not in summary:
        return plots.empty_figure("no Lyapunov exponents")
    out = go.Figure()
    floor = 1e-6
    for key, df in summary.groupby(plots.series_key(summary, "run").to_numpy(), sort=False):
        out.add_trace(go.Scatter(x=df.energy, y=df.lyapunov.clip(lower=floor), mode="markers", name=str(key),
                                 marker=dict(size=6, opacity=0.7)))
    out.update_layout(xaxis_title=plots.label("energy"), yaxis_title=plots.label("lyapunov"), xaxis_type="log",
                      yaxis_type="log", template=plots.TEMPLATE)
    return out


def figures(runs) -> list:
    run, integrable = runs.latest("high_energy"), runs.latest("paper_zero_rest_length")
    if run is None:
        return []
    every = [run.table("trajectories").assign(run="rest length 2")]
    alphas = [run.table("summary").assign(run="rest length 2")]
    if integrable is not None:
        every.append(integrable.table("trajectories").assign(run="rest length 0 (integrable)"))
        alphas.append(integrable.table("summary").assign(run="rest length 0 (integrable)"))
    return [("The Lyapunov exponent of every trajectory against E up to 1e4, beside zero rest length "
             "(beyond the paper)", lyapunov_energy_figure(pd.concat(every, ignore_index=True))),
            ("alpha of every state against E up to 1e4, beside zero rest length (beyond the paper)",
             plots.alpha_energy_figure(pd.concat(alphas, ignore_index=True)))]


register(__name__, STUDIES, claims, figures)
