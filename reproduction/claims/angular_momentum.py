"""Beyond the paper: the rotational random walk at angular momentum L != 0 (studies/angular_momentum).

The paper sits at L = 0.  With L != 0, theta1' = (geometric term) + L / I, so theta1 gets a drift whose
rate fluctuates with the shape; the rotation observable separates the geometric part theta_g = theta1 -
L int dt / I (docs/physics.md, "Angular momentum").  The questions (criteria written before the CPU-size
run): is the drift the ensemble average of L / I; does the geometric part carry no net rotation; does a
small L keep the L = 0 walk; is the raw theta1 ballistic because of the drift; and does L move the
regimes as the rotational energy lowers the shape energy.

Two of the criteria are exact consequences of the invariant measure, whatever the dynamics: the mean of a
time average over states drawn from an invariant measure is the measure's average (for any T).  At fixed
(E, L) the horizontal momenta are uniform on a sphere centred on the rigid rotation
(engine.microcanonical), so the geometric term, odd in them, averages to zero, and the drift L / I to
L <1 / I>, which an independent draw of the sampler gives.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from dashboard import figures as plots
from engine import microcanonical, model
from engine.regimes import BALLISTIC_FROM

from .base import NO_DATA, Claim, combined, fmt, median_ci, register, verdict

STUDIES = ("angular_momentum",)
TOPIC = "beyond the paper: L != 0"
MC_STATES = 200_000
"""States of the independent draw at each (E, L) that gives the ensemble average <L / I>."""
SE_TOLERANCE = 4.0
"""Standard errors a mean may lie from its exact value (two-sided p ~ 6e-5 for one cell)."""
DRIFT_FLOOR = 0.005
"""Relative tolerance added to the drift criterion: symplectic Euler at dt = 0.01 samples the invariant
measure of its modified Hamiltonian, O(dt) away (its energy error is ~1%), and the trapezoid's O(h^2)."""
SMALL_L = (0.25, 0.5)
"""The values of L whose geometric walk is compared with L = 0 (mean rotational energy <L^2 / (2 I)> at most
10% of E at E = 0.3, 2% at E = 1.5)."""
DRIFT_DOMINATED_FROM = 0.5
"""L from which the raw theta1 is predicted ballistic (the drift's L <1 / I> t outgrows the walk)."""
SHAPE_ENERGY_TOLERANCE = 0.15
"""|alpha_geometric(E, L) - alpha_0(E - <L^2 / (2 I)>)| allowed beyond the intervals (hypothesis 5)."""


def cells(summary: pd.DataFrame) -> pd.DataFrame:
    """Per (E, L) cell: the groups' number, the medians of alpha and alpha_geometric with 95% bootstrap
    intervals over the groups and their median window systematics, the means of the groups' rotation,
    drift and geometric rates with standard errors over the groups (each group: a state and its
    replicas, so the groups are the independent samples)."""
    rows = []
    for (e, L), g in summary.groupby([summary.energy.round(6), summary.angular_momentum.round(6)]):
        row = {"energy": e, "angular_momentum": L, "n": len(g)}
        for col in ("alpha", "alpha_geometric"):
            med, lo, hi = median_ci(g[col].to_numpy())
            row |= {col: med, col + "_lo": lo, col + "_hi": hi, col + "_sys": g[col + "_sys"].median()}
        for col in ("rotation_rate", "drift_rate", "rotation_rate_geometric"):
            x = g[col].dropna().to_numpy()
            row |= {col: x.mean() if x.size else np.nan,
                    col + "_se": x.std(ddof=1) / np.sqrt(x.size) if x.size > 1 else np.nan}
        rows.append(row)
    return pd.DataFrame(rows)


def ensemble_averages(params, energy: float, L: float, n: int = MC_STATES, seed: int = 1) -> dict:
    """<1 / I> and <L^2 / (2 I)> over the microcanonical measure at (E, L), with the standard error of
    <1 / I>, from an independent draw of ``n`` states."""
    q, v = microcanonical.sample(params, energy, n, seed=seed, angular_momentum=L)
    inverse = 1.0 / model.moment_of_inertia(params, q)
    return {"inverse_inertia": inverse.mean(), "inverse_inertia_se": inverse.std(ddof=1) / np.sqrt(n),
            "rotational_energy": L**2 / 2 * inverse.mean()}


def with_ensemble(table: pd.DataFrame, params, n: int = MC_STATES) -> pd.DataFrame:
    """``cells`` with the ensemble averages of every cell (``n`` states each)."""
    extra = [ensemble_averages(params, r.energy, r.angular_momentum, n) for r in table.itertuples()]
    return pd.concat([table.reset_index(drop=True), pd.DataFrame(extra)], axis=1)


def drift_claim(table: pd.DataFrame, source: str = "") -> Claim:
    paper = ("(beyond the paper) the drift rate of theta1 at L != 0 is the average of L / I over the ergodic "
             "shell")
    crit = (f"every (E, L != 0): mean drift rate within {SE_TOLERANCE:g} SE (groups; the draw's SE added) + "
            f"{DRIFT_FLOOR:.1%} of L <1/I> over {MC_STATES:.0e} independent microcanonical states per cell")
    turning = table[table.angular_momentum != 0] if not table.empty else table
    if turning.empty:
        return Claim(TOPIC, paper, "no angular_momentum run", crit, NO_DATA, source)
    expected = turning.angular_momentum * turning.inverse_inertia
    se = np.hypot(turning.drift_rate_se, np.abs(turning.angular_momentum) * turning.inverse_inertia_se)
    off = (turning.drift_rate - expected).abs()
    ok = off <= SE_TOLERANCE * se + DRIFT_FLOOR * expected.abs()
    worst = (off / expected.abs()).idxmax()
    parts = [f"{len(turning)} cells; largest relative difference {off[worst] / abs(expected[worst]):.2%} "
             f"({off[worst] / se[worst]:.1f} SE) at E = {turning.energy[worst]:g}, L = {turning.angular_momentum[worst]:g}"]
    parts += [f"E = {r.energy:g}, L = {r.angular_momentum:g}: {r.drift_rate:.5f} vs {r.angular_momentum * r.inverse_inertia:.5f}"
              for r in turning.itertuples()]
    return Claim(TOPIC, paper, "; ".join(parts), crit, verdict(ok.all()), source)


def geometric_mean_claim(table: pd.DataFrame, source: str = "") -> Claim:
    paper = ("(beyond the paper) shape changes alone carry no net rotation at any L: the geometric rate "
             "averages to 0 over the shell")
    crit = f"every (E, L): mean geometric rate within {SE_TOLERANCE:g} SE (over the groups) of 0"
    if table.empty:
        return Claim(TOPIC, paper, "no angular_momentum run", crit, NO_DATA, source)
    z = (table.rotation_rate_geometric / table.rotation_rate_geometric_se).abs()
    worst = z.idxmax()
    ours = (f"{len(table)} cells; largest |mean| / SE {z[worst]:.1f} at E = {table.energy[worst]:g}, "
            f"L = {table.angular_momentum[worst]:g} (mean {table.rotation_rate_geometric[worst]:.2e}, drift there "
            f"{table.drift_rate[worst]:.3g}); median |mean| / SE {z.median():.2f}")
    return Claim(TOPIC, paper, ours, crit, verdict(bool((z <= SE_TOLERANCE).all())), source)


def _interval(r, col: str) -> tuple[float, float]:
    return combined(getattr(r, col + "_lo"), getattr(r, col + "_hi"), getattr(r, col + "_sys"))


def small_l_claim(table: pd.DataFrame, source: str = "") -> Claim:
    paper = "(beyond the paper) a small angular momentum keeps the L = 0 random walk (the same exponent)"
    crit = (f"at L = {', '.join(f'{x:g}' for x in SMALL_L)} and every E: the median alpha_geometric's 95% interval "
            "(+- alpha_sys) meets that of the median alpha at L = 0")
    if table.empty:
        return Claim(TOPIC, paper, "no angular_momentum run", crit, NO_DATA, source)
    base = table[table.angular_momentum == 0].set_index("energy")
    parts, ok = [], True
    for r in table[table.angular_momentum.isin(SMALL_L)].itertuples():
        if r.energy not in base.index:
            continue
        b = base.loc[r.energy]
        lo, hi = _interval(r, "alpha_geometric")
        b_lo, b_hi = combined(b.alpha_lo, b.alpha_hi, b.alpha_sys)
        meets = lo <= b_hi and b_lo <= hi
        ok &= bool(meets)
        parts.append(f"E = {r.energy:g}, L = {r.angular_momentum:g}: {fmt(r.alpha_geometric, lo, hi)} vs L = 0 "
                     f"{fmt(b.alpha, b_lo, b_hi)}{'' if meets else ' (apart)'}")
    if not parts:
        return Claim(TOPIC, paper, "no cells at the small L and at L = 0", crit, NO_DATA, source)
    return Claim(TOPIC, paper, "; ".join(parts), crit, verdict(ok), source)


def raw_ballistic_claim(table: pd.DataFrame, source: str = "") -> Claim:
    paper = ("(beyond the paper) at L != 0 the raw theta1 MSD is dominated by the drift: ballistic (alpha ~ 2) "
             "whatever the regime of the shape dynamics")
    crit = f"every E and L >= {DRIFT_DOMINATED_FROM:g}: median raw alpha's interval (+- alpha_sys) reaches {BALLISTIC_FROM:g}"
    big = table[table.angular_momentum >= DRIFT_DOMINATED_FROM] if not table.empty else table
    if big.empty:
        return Claim(TOPIC, paper, "no angular_momentum run", crit, NO_DATA, source)
    parts, ok = [], True
    for r in big.itertuples():
        lo, hi = _interval(r, "alpha")
        ok &= bool(hi >= BALLISTIC_FROM)
        parts.append(f"E = {r.energy:g}, L = {r.angular_momentum:g}: {fmt(r.alpha, lo, hi)} (geometric "
                     f"{r.alpha_geometric:.3g})")
    return Claim(TOPIC, paper, "; ".join(parts), crit, verdict(ok), source)


def shape_energy_claim(table: pd.DataFrame, source: str = "") -> Claim:
    """Hypothesis: L acts on the walk only through the rotational energy it takes from the shape, so the
    geometric exponent at (E, L) is the L = 0 exponent at the shape energy E' = E - <L^2 / (2 I)>
    (linear interpolation of the L = 0 medians in E; only cells with E' inside the L = 0 range)."""
    paper = ("(beyond the paper) L moves the regimes as a centrifugal potential: the walk at (E, L) is the L = 0 walk "
             "at the shape energy E - <L^2/(2I)>")
    crit = (f"every cell with L != 0 and E' in the L = 0 range: |alpha_geometric - alpha_0(E')| <= "
            f"{SHAPE_ENERGY_TOLERANCE:g} + the half-widths of both intervals (+- alpha_sys)")
    if table.empty:
        return Claim(TOPIC, paper, "no angular_momentum run", crit, NO_DATA, source)
    base = table[table.angular_momentum == 0].sort_values("energy")
    parts, ok, judged = [], True, 0
    for r in table[table.angular_momentum != 0].itertuples():
        shape_e = r.energy - r.rotational_energy
        if base.empty or not base.energy.min() <= shape_e <= base.energy.max():
            parts.append(f"E = {r.energy:g}, L = {r.angular_momentum:g}: E' = {shape_e:.3g} outside the L = 0 range")
            continue
        a0 = np.interp(shape_e, base.energy, base.alpha)
        half0 = np.interp(shape_e, base.energy, (base.alpha_hi - base.alpha_lo) / 2 + base.alpha_sys)
        lo, hi = _interval(r, "alpha_geometric")
        good = abs(r.alpha_geometric - a0) <= SHAPE_ENERGY_TOLERANCE + half0 + (hi - lo) / 2
        ok &= bool(good)
        judged += 1
        parts.append(f"E = {r.energy:g}, L = {r.angular_momentum:g}: E' = {shape_e:.3g}, alpha_g {r.alpha_geometric:.3g} "
                     f"vs alpha_0(E') {a0:.3g}{'' if good else ' (apart)'}")
    return Claim(TOPIC, paper, "; ".join(parts), crit, verdict(ok) if judged else NO_DATA, source)


def _table(runs) -> tuple[pd.DataFrame, str]:
    run = runs.latest("angular_momentum")
    if run is None:
        return pd.DataFrame(), ""

    def compute():
        summary = run.table("summary")
        if summary.empty or "alpha_geometric" not in summary:
            return pd.DataFrame()
        return with_ensemble(cells(summary), run.manifest.parameters(), MC_STATES)

    return runs.memo(("angular_momentum", run.ref), compute), run.ref


def claims(runs) -> list[Claim]:
    table, ref = _table(runs)
    return [drift_claim(table, ref), geometric_mean_claim(table, ref), small_l_claim(table, ref),
            raw_ballistic_claim(table, ref), shape_energy_claim(table, ref)]


def figures(runs) -> list:
    run = runs.latest("angular_momentum")
    if run is None:
        return []
    summary = run.table("summary")
    if summary.empty or "alpha_geometric" not in summary:
        return []
    return [("alpha(E) of the geometric part theta_g at each L (L = 0: theta1 itself)",
             plots.alpha_energy_figure(plots.geometric_view(summary), by="angular_momentum")),
            ("D(E) of the geometric part theta_g at each L (its diffusive groups)",
             plots.d_energy_figure(plots.geometric_view(summary), by="angular_momentum")),
            ("alpha(E) of the raw theta1 at each L (the drift L/I makes it ballistic)",
             plots.alpha_energy_figure(summary, by="angular_momentum"))]


register(__name__, STUDIES, claims, figures)
