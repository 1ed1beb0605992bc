"""Pure figure functions: DataFrame in, plotly Figure out (tested without a browser, usable from a
notebook: docs/notebook.md).

Paper references: regimes alpha ~ 2 below E = 0.35, 1 < alpha < 2 up to 0.7, alpha ~ 1 above; D(E)
slope 0.32 in the alpha = 1 regime; Levy-walk relation alpha = 3 - nu.

Conventions: the model's units (masses m, spring constant k, rest length L; time in sqrt(m/k), energy
in k L^2), Greek symbols in axis titles (:data:`LABELS`), powers of ten on log axes, angles in
multiples of pi, legends above the plot so that they never cover a colour bar (:data:`TEMPLATE`).
"""
from __future__ import annotations

import numpy as np
import pandas as pd
import plotly.graph_objects as go
from plotly.subplots import make_subplots
import plotly.io as pio

from engine import autocorrelation, propagator
from engine.analysis import spectra
from engine.observables.bouts import turning_points
from engine.observables.moments import zeta_columns
from engine.observables.rotation import geometric_column
from engine.observables.series import SPHERE_POSITIONS
from engine.paper import (ALPHA_MSD_EXAMPLE, D_SLOPE, MSD_EXAMPLE_ENERGY, OMEGA_DEGENERATE, OMEGA_STRETCH, REGIME_HIGH,
                          REGIME_LOW)
from engine.results import ENERGY_LIMIT, MOMENTUM_LIMIT
from engine.tails import GOF_REJECT


TEMPLATE = "plotly_white+threebody"
"""Every figure's template: plotly_white, powers of ten (10^-4, not "100µ") on every axis, the legend in a
row above the plot."""
pio.templates["threebody"] = go.layout.Template(layout=dict(
    xaxis=dict(exponentformat="power"), yaxis=dict(exponentformat="power"),
    legend=dict(orientation="h", yanchor="bottom", y=1.02, xanchor="left", x=0.0), margin=dict(t=60)))

TIME = "√(m/k)"
LABELS = {
    "energy": "energy E [k L²]", "energy_target": "target energy E [k L²]", "shell_energy": "energy E [k L²]",
    "alpha": "MSD exponent α", "alpha_sys": "window systematic α_sys", "K_alpha": "K_α [rad² / t^α]",
    "D": f"D [rad² / {TIME}]", "nu": "bout exponent ν", "lyapunov": f"Lyapunov exponent λ [1 / {TIME}]",
    "J1_over_J2": "J₁/J₂", "psi1": "ψ₁ [rad]", "psi2": "ψ₂ [rad]", "phase_difference": "phase difference Δφ [rad]",
    "amplitude_ratio": "A₂/A₁", "time": f"t [{TIME}]", "lag": f"lag t [{TIME}]", "theta": "θ₁ [rad]",
    "omega": f"ω [1 / {TIME}]", "bout": f"bout length T [{TIME}]", "t_min": f"cutoff t_min [{TIME}]",
    "angular_momentum": "angular momentum L [L² √(mk)]", "alpha_geometric": "MSD exponent α of θ_g",
    "D_geometric": f"D of θ_g [rad² / {TIME}]", "drift_rate": f"drift rate L⟨1/I⟩ [rad / {TIME}]",
}
"""Axis and colour-bar titles of the columns the figures plot."""
ANGLES = {"psi1", "psi2", "phase_difference", "phase_1", "phase_2", "phase_3"}
"""Columns that are angles in [0, 2 pi): ticked at multiples of pi / 2."""
LINE_COLOURS = ("#2166ac", "#b2182b", "#1b7837", "#762a83", "#e08214", "#4d4d4d", "#35978f", "#c51b7d")
"""The colours of curves told apart by colour alone (lags, trajectories), in order."""
LOG_COLOURS = {"D", "K_alpha", "lyapunov", "D_geometric"}
"""Columns that span decades: drawn on a log10 colour scale."""


def label(column: str) -> str:
    """The axis title of a column (:data:`LABELS`), else its name with spaces."""
    return LABELS.get(column, column.replace("_", " "))


def symbol(column: str) -> str:
    """The label of a column without its unit ("phase difference Δφ", "MSD exponent α"), for legends and hovers."""
    return label(column).split(" [")[0]


def pi_ticks(upper: float = 2 * np.pi) -> dict:
    """Axis settings that tick an angle at multiples of pi / 2 up to ``upper``."""
    n = int(np.floor(upper / (np.pi / 2) + 1e-9))
    names = ["0", "π/2", "π", "3π/2", "2π", "5π/2", "3π", "7π/2", "4π"]
    return dict(tickmode="array", tickvals=[k * np.pi / 2 for k in range(n + 1)], ticktext=names[: n + 1])


def _axis(column: str) -> dict:
    """Title, and pi ticks for an angle."""
    return dict(title=label(column), **(pi_ticks() if column in ANGLES else {}))


def empty_figure(message: str) -> go.Figure:
    fig = go.Figure()
    fig.add_annotation(text=message, showarrow=False, x=0.5, y=0.5, xref="paper", yref="paper", font=dict(size=16))
    fig.update_layout(xaxis=dict(visible=False), yaxis=dict(visible=False), template=TEMPLATE)
    return fig


def marked_vline(fig: go.Figure, x: float, text: str, log_x: bool = False, xanchor: str = "left", **line) -> go.Figure:
    """A vertical line at data value ``x`` with its label at the top.  Shapes take data values on a log
    axis but annotations take log10 of them (plotly's rule), so ``add_vline(annotation_text=...)`` on a
    log axis puts the label at 10^x and stretches the axis to it; here the label is placed in the
    axis's own coordinate."""
    fig.add_vline(x=x, **line)
    return top_label(fig, x, text, log_x, xanchor)


def top_label(fig: go.Figure, x: float, text: str, log_x: bool = False, xanchor: str = "left") -> go.Figure:
    """A label at the top of the plot at data value ``x`` (log10 of it on a log axis: marked_vline)."""
    fig.add_annotation(x=float(np.log10(x)) if log_x else float(x), xref="x", y=1, yref="paper", text=text,
                       showarrow=False, xanchor=xanchor, yanchor="bottom")
    return fig


def marked_hline(fig: go.Figure, y: float, text: str, log_y: bool = False, **line) -> go.Figure:
    """A horizontal line at data value ``y`` labelled at its left end, above the line (in log10 of ``y``
    on a log axis, as for :func:`marked_vline`)."""
    fig.add_hline(y=y, **line)
    fig.add_annotation(x=0, xref="paper", y=float(np.log10(y)) if log_y else float(y), yref="y", text=text,
                       showarrow=False, xanchor="left", yanchor="bottom")
    return fig


def _shade_regimes(fig: go.Figure, labelled: bool = False, log_x: bool = False) -> None:
    """The paper's Levy-walk window between its regime boundaries (engine.paper), ``labelled`` with the
    paper's words for each onset."""
    fig.add_vrect(x0=REGIME_LOW, x1=REGIME_HIGH, fillcolor="lightgray", opacity=0.35, line_width=0, layer="below")
    fig.add_vline(x=REGIME_LOW, line_dash="dot", line_color="gray")
    fig.add_vline(x=REGIME_HIGH, line_dash="dot", line_color="gray")
    if labelled:  # at the foot of the lines, inside the plot (the legend is above it)
        for x, text, anchor in ((REGIME_LOW, f"paper: ballistic begins to end ({REGIME_LOW:g}) ", "right"),
                                (REGIME_HIGH, f" paper: diffusion begins ({REGIME_HIGH:g})", "left")):
            fig.add_annotation(x=float(np.log10(x)) if log_x else x, xref="x", y=0, yref="paper", text=text,
                               showarrow=False, xanchor=anchor, yanchor="bottom", font=dict(size=11, color="gray"))


FAMILY_COLUMNS = ("phase_difference", "amplitude_ratio")
"""Grid parameters that make initial-condition families: alpha(E) and D(E) draw one series per value."""
MAX_FAMILIES = 12
"""A family column with more values than this is a map axis (a phase map), not a set of families."""


COLOUR_BY = ("run and family", "run")
"""The fixed choices of how to split a summary into series (besides any family or grid column)."""


PI_DENOMINATORS = (1, 2, 3, 4, 6, 8, 12, 16)


def pi_text(value: float) -> str:
    """An angle as a multiple of π where it is one (within 1e-9: "π/8", "3π/2", "0"), else its number."""
    if not np.isfinite(value):
        return "not set"
    for d in PI_DENOMINATORS:
        k = value * d / np.pi
        if abs(k - round(k)) < 1e-9:
            k = int(round(k))
            if k == 0:
                return "0"
            top = {1: "π", -1: "−π"}.get(k, f"{k}π".replace("-", "−"))
            return top if d == 1 else f"{top}/{d}"
    return f"{value:.4g}"


def phase_pair(df: pd.DataFrame) -> pd.Series:
    """Which phases a row's ``phase_difference`` sets, by the study's own definition (engine.study): the
    degenerate Cartesian pair phases[1] - phases[2] of the ``normal_modes`` family ("φ₂ − φ₃", the
    paper's numbering from 1), the shape modes' phi1 - phi2 ("φ₁ − φ₂"); "Δφ" where the row does not say."""
    out = pd.Series("Δφ", index=df.index)
    if {"phase_1", "phase_2", "phase_3"} <= set(df.columns):
        def sets(a, b):
            return np.isclose(np.mod(df[a] - df[b] - df.phase_difference + np.pi, 2 * np.pi), np.pi, atol=1e-9)
        out[sets("phase_2", "phase_3")] = "φ₂ − φ₃"
        out[sets("phase_1", "phase_2")] = "φ₁ − φ₂"
    return out


def _family_text(df: pd.DataFrame, col: str) -> pd.Series:
    """A family's legend entry: the parameter by its own definition and its value (multiples of π exact)."""
    if col == "phase_difference":
        return phase_pair(df) + " = " + df[col].map(pi_text)
    if col in ANGLES:
        return df[col].map(lambda v: f"{symbol(col)} = {pi_text(v)}")
    return df[col].map(lambda v: f"{symbol(col)} = {v:.4g}" if np.isfinite(v) else f"{symbol(col)} not set")


def series_order(df: pd.DataFrame, keys: pd.Series) -> list[str]:
    """The series of ``keys`` in legend order: by run, then by the family values (numerically)."""
    cols = [c for c in ("label", "run", *FAMILY_COLUMNS) if c in df]
    if not cols:
        return sorted(keys.unique())
    first = df[cols].assign(_key=keys.to_numpy()).groupby("_key", sort=False).first()
    return list(first.sort_values(cols, na_position="last").index)


def series_key(df: pd.DataFrame, by: str = "run and family") -> pd.Series:
    """The series each row belongs to.  ``by``: "run and family" (one series per run and, where a family
    column takes 2..MAX_FAMILIES values within a run, per family value), "run", or a column (one series
    per value of it, pooling the runs)."""
    if by not in COLOUR_BY:
        if by not in df:
            raise ValueError(f"cannot colour by {by!r}: the summary has no such column")
        return _family_text(df, by)
    name = "label" if "label" in df else "run"  # the run's label where it has one (engine.store.Manifest.label)
    key = df[name].astype(str) if name in df else pd.Series(["run"] * len(df), index=df.index)
    if by == "run":
        return key
    one_run = key.nunique() == 1
    for col in FAMILY_COLUMNS:
        if col in df and 1 < df[col].nunique() <= MAX_FAMILIES and df.groupby(key.to_numpy())[col].nunique().max() > 1:
            key = _family_text(df, col) if one_run else key + ", " + _family_text(df, col)  # one run: no id to repeat
            one_run = False
    return key


GEOMETRIC_FITS = ("alpha", "alpha_lo", "alpha_hi", "alpha_sys", "D", "D_lo", "D_hi")
"""The fit columns that the geometric part theta_g of a run at L != 0 has too, as ``<name>_geometric...``
(engine.observables.rotation)."""


def geometric_view(summary: pd.DataFrame) -> pd.DataFrame:
    """The summary with the raw theta1 fits replaced by those of the geometric part theta_g (alpha_geometric
    as alpha, ...) on the rows of runs that have one (their ``rotation_rate`` is set), for the figures
    that draw alpha and D; other rows keep theta1's (at L = 0 the two are the same walk)."""
    if "rotation_rate" not in summary:
        return summary
    out, rows = summary.copy(), summary["rotation_rate"].notna()
    for c in GEOMETRIC_FITS:
        if geometric_column(c) in out:
            out.loc[rows, c] = out.loc[rows, geometric_column(c)]
    return out


def colour_choices(summary: pd.DataFrame) -> list[str]:
    """What alpha(E) can be coloured by: :data:`COLOUR_BY`, then every grid column with 2..MAX_FAMILIES values."""
    skip = {"group", "energy", "energy_target", "n_trajectories", "n_excluded", "shell_sample", "branch"}
    cols = [c for c in summary.columns if c not in skip and not c.startswith(("alpha", "D", "K_alpha", "nu", "n_bouts",
                                                                             "zeta", "lyapunov", "rms", "w3"))
            and summary[c].dtype.kind in "fi" and 1 < summary[c].nunique() <= MAX_FAMILIES]
    return list(COLOUR_BY) + cols


def zeta_error(points: pd.DataFrame):
    """Error bars of zeta(q) from a frame with columns zeta, zeta_lo, zeta_hi (None without intervals,
    or where every interval is NaN: a group of one trajectory)."""
    bars = _error(points, "zeta")
    return bars if bars is not None and np.isfinite(points.zeta_lo).any() else None


def _error(df, col):
    """Error bars of ``col``: its 95% interval, widened by ``<col>_sys`` (the window systematic of alpha)
    where the table has it, the combined uncertainty the report judges claims with."""
    lo, hi = f"{col}_lo", f"{col}_hi"
    if lo in df and hi in df:
        sys = df[f"{col}_sys"].fillna(0.0) if f"{col}_sys" in df else 0.0
        return dict(type="data", symmetric=False, array=(df[hi] - df[col]).clip(lower=0) + sys,
                    arrayminus=(df[col] - df[lo]).clip(lower=0) + sys)
    return None


MAX_POINTS = 20_000
"""Points of one trace at most; a run with more groups is drawn as its median per energy."""


def decimate(df: pd.DataFrame, max_points: int = MAX_POINTS) -> pd.DataFrame:
    """Every k-th row so that at most max_points remain."""
    if len(df) <= max_points:
        return df
    return df.iloc[:: int(np.ceil(len(df) / max_points))]


def _per_energy(df: pd.DataFrame, col: str) -> pd.DataFrame:
    """Median of ``col`` and its 16-84% quantiles over the groups of each energy (the energy_target of a
    grid, or 500 bins of energy), for runs with more groups than MAX_POINTS."""
    key = df["energy_target"] if "energy_target" in df and df["energy_target"].notna().all() else \
        pd.cut(df["energy"], 500)
    g = df.groupby(key, observed=True)
    out = pd.DataFrame({"energy": g["energy"].median(), col: g[col].median(),
                        f"{col}_lo": g[col].quantile(0.16), f"{col}_hi": g[col].quantile(0.84), "n": g[col].count()})
    return out.reset_index(drop=True)


HOVER = ("group %{customdata[0]} of %{customdata[1]}<br>%{fullData.name}<br>E = %{x:.5g}<br>%{meta} = %{y:.4g}"
         "<br>n = %{customdata[2]} trajectories<extra></extra>")
"""Hover of a group's point: its group, run, series (family), energy, value and number of trajectories."""


PHYSICAL_ALPHA = (0.0, 2.0)
"""The range of an MSD exponent of a bounded-velocity walk (0: no spreading, 2: ballistic)."""
OUTSIDE_TOLERANCE = 0.01
"""alpha beyond PHYSICAL_ALPHA by more than this (alpha is quoted to two decimals) is flagged on the
plots: the fit window caught a transient, not the walk's exponent."""


def outside_physical(values: pd.Series) -> np.ndarray:
    """Where alpha lies outside [0, 2] by more than OUTSIDE_TOLERANCE."""
    lo, hi = PHYSICAL_ALPHA
    v = values.to_numpy(float)
    return (v < lo - OUTSIDE_TOLERANCE) | (v > hi + OUTSIDE_TOLERANCE)


def _energy_key(df: pd.DataFrame) -> pd.Series:
    """The energy a group was asked for (energy_target of a grid), else its energy to 1e-6."""
    if "energy_target" in df and df["energy_target"].notna().all():
        return df["energy_target"]
    return df["energy"].round(6)


def _band_traces(fig: go.Figure, df: pd.DataFrame, col: str, key: str) -> None:
    """An ensemble of states per energy (random initial conditions): the median over the states at
    each energy as a line, the 16-84% quantiles as a band (:func:`_per_energy`)."""
    per = _per_energy(df, col)
    e, lo, hi = per.energy.to_numpy(), per[f"{col}_lo"].to_numpy(), per[f"{col}_hi"].to_numpy()
    fig.add_trace(go.Scatter(x=np.concatenate([e, e[::-1]]), y=np.concatenate([hi, lo[::-1]]), fill="toself",
                             mode="lines", line=dict(width=0), opacity=0.25, hoverinfo="skip", showlegend=False,
                             legendgroup=key, name=f"{key}: 16-84%"))
    fig.add_trace(go.Scatter(x=e, y=per[col], mode="lines", legendgroup=key, line=dict(width=2),
                             name=f"{key}: median of the {int(per.n.median())} states per energy, 16-84% band"))


def _energy_traces(fig: go.Figure, summary: pd.DataFrame, col: str, by: str = "run and family") -> None:
    """One trace per series (:func:`series_key`) of ``col`` against energy with its interval; large runs
    as medians per energy.  A series with several groups per energy (an ensemble of random states) is
    drawn as markers, with its median per energy and a 16-84% band, never as a line through the samples;
    alpha outside [0, 2] (:func:`outside_physical`) as open diamonds, said in the hover."""
    ordered = summary.sort_values("energy")
    keys = series_key(ordered, by)
    for key in series_order(ordered, keys):
        df = ordered[keys.to_numpy() == key].dropna(subset=[col])
        if len(df) > MAX_POINTS:
            df = _per_energy(df, col)
            fig.add_trace(go.Scattergl(x=df.energy, y=df[col], error_y=_error(df, col), mode="markers+lines",
                                       name=f"{key} (median and 16-84% of the groups at each energy)",
                                       text=[f"{n} groups" for n in df.n]))
            continue
        ensemble = len(df) > 1 and _energy_key(df).duplicated().any()
        custom, hover = None, None
        if {"group", "run"} <= set(df.columns):
            n = df["n_trajectories"] if "n_trajectories" in df else pd.Series("?", index=df.index)
            custom, hover = np.column_stack([df.group, df.run, n]), HOVER
        outside = outside_physical(df[col]) if col == "alpha" else np.zeros(len(df), bool)
        if hover and outside.any():
            hover = hover.replace("<extra>", "%{text}<extra>")
        fig.add_trace(go.Scattergl(
            x=df.energy, y=df[col], error_y=_error(df, col), mode="markers" if ensemble else "markers+lines",
            name=str(key) + (" (each state)" if ensemble else ""), customdata=custom, hovertemplate=hover,
            meta=symbol(col), legendgroup=str(key),
            text=np.where(outside, "<br>outside [0, 2]: not the walk's exponent (a transient in the fit window)", ""),
            marker=dict(symbol=np.where(outside, "diamond-open", "circle"), size=np.where(outside, 10, 6),
                        opacity=0.6 if ensemble else 1.0)))
        if ensemble:
            _band_traces(fig, df, col, str(key))


def alpha_energy_figure(summary: pd.DataFrame, log_x: bool = False, by: str = "run and family") -> go.Figure:
    """alpha(E) with bootstrap intervals widened by alpha_sys, one series per run and family (or per
    value of ``by``: :func:`series_key`), the paper's regimes shaded."""
    if summary.empty or "alpha" not in summary:
        return empty_figure("no alpha in the selected runs")
    fig = go.Figure()
    _energy_traces(fig, summary, "alpha", by)
    _shade_regimes(fig, labelled=True, log_x=log_x)
    fig.add_hline(y=2, line_dash="dash", line_color="lightgray")
    fig.add_hline(y=1, line_dash="dash", line_color="lightgray")
    if summary.energy.min() <= MSD_EXAMPLE_ENERGY <= summary.energy.max():  # never stretches the axis to it
        fig.add_trace(go.Scatter(x=[MSD_EXAMPLE_ENERGY], y=[ALPHA_MSD_EXAMPLE], mode="markers",
                                 name=f"paper: SI MSD example, α = {ALPHA_MSD_EXAMPLE:g} (A = 1.3, φ₂ = π/8)",
                                 marker=dict(symbol="star", size=14, color="black", line=dict(color="white", width=1)),
                                 hovertemplate=f"paper (SI): α = {ALPHA_MSD_EXAMPLE:g} at E = {MSD_EXAMPLE_ENERGY:.4g}"
                                               "<extra></extra>"))
    fig.update_layout(xaxis_title=label("energy"), yaxis_title=label("alpha"), template=TEMPLATE,
                      xaxis_type="log" if log_x else "linear")
    return fig


def d_energy_figure(summary: pd.DataFrame, log_axes: bool = False, reference: bool = True,
                    by: str = "run and family") -> go.Figure:
    """D(E) with intervals, for the diffusive groups (D = MSD / 2t is stored only where |alpha - 1| <= 0.1);
    the paper's slope 0.32 as a line through the points with E > 0.7, drawn only where it stays above
    half the smallest D shown (the line is affine: on log axes it would dive to zero)."""
    if summary.empty or "D" not in summary:
        return empty_figure("no D in the selected runs")
    if summary.D.isna().all():
        return empty_figure("no diffusive groups: D is reported where |alpha - 1| <= 0.1 (K_alpha elsewhere)")
    fig = go.Figure()
    _energy_traces(fig, summary, "D", by)
    high = summary[(summary.energy > REGIME_HIGH) & summary.D.notna()]
    if reference and len(high):
        offset = float(np.mean(high.D - D_SLOPE * high.energy))
        start = max(REGIME_HIGH, (0.5 * float(summary.D.min()) - offset) / D_SLOPE)
        e = np.linspace(start, max(summary.energy.max(), start + 0.1), 20)
        fig.add_trace(go.Scatter(x=e, y=D_SLOPE * e + offset, mode="lines", name="paper: slope 0.32",
                                 line=dict(dash="dash", color="black")))
    _shade_regimes(fig)
    fig.update_layout(xaxis_title=label("energy"), yaxis_title=label("D"), template=TEMPLATE,
                      xaxis_type="log" if log_axes else "linear", yaxis_type="log" if log_axes else "linear")
    return fig


def nu_alpha_figure(summary: pd.DataFrame, brushed: pd.Series | None = None) -> go.Figure:
    """nu against alpha, one trace per run and family (:func:`series_key`), coloured by energy on one
    scale; tails whose power law the goodness of fit rules out (p < engine.tails.GOF_REJECT) drawn
    hollow, the tail's bout count and p in the hover; and the whole Levy-walk prediction: alpha = 2 for
    nu < 1, 3 - nu for 1 < nu < 2, 1 for nu > 2.  ``brushed`` (a boolean mask of the rows) rings the
    groups boxed on alpha(E)."""
    df = summary.dropna(subset=["nu", "alpha"]) if {"nu", "alpha"} <= set(summary.columns) else pd.DataFrame()
    if df.empty:
        return empty_figure("no fitted nu in the selected runs: fewer than 50 bouts above every cutoff in every group"
                            if "nu" in summary else "no bouts (nu) in the selected runs: add [observe.bouts] to the study")
    fig = go.Figure()
    keys = series_key(df)
    linked = {"group", "run"} <= set(df.columns)
    for i, key in enumerate(series_order(df, keys)):
        part = df[keys.to_numpy() == key]
        p = part.nu_gof_p if "nu_gof_p" in part else pd.Series(np.nan, index=part.index)
        n_tail = part.n_bouts_tail if "n_bouts_tail" in part else pd.Series(np.nan, index=part.index)
        fig.add_trace(go.Scatter(
            x=part.alpha, y=part.nu, mode="markers", name=str(key), error_x=_error(part, "alpha"),
            error_y=_error(part, "nu"),
            marker=dict(color=part.energy, colorscale="Viridis", cmin=df.energy.min(), cmax=df.energy.max(), size=9,
                        showscale=i == 0, colorbar=dict(title="E"), line=dict(width=2),
                        symbol=np.where(p < GOF_REJECT, "circle-open", "circle")),
            customdata=np.column_stack([part.group, part.run, n_tail, p]) if linked else np.column_stack([n_tail, p]),
            hovertemplate=("group %{customdata[0]} of %{customdata[1]}<br>" if linked else "")
            + "E = %{marker.color:.4g}<br>α = %{x:.3f}<br>ν = %{y:.3f}<br>"
            + ("%{customdata[2]} tail bouts, fit p = %{customdata[3]:.2g}" if linked
               else "%{customdata[0]} tail bouts, fit p = %{customdata[1]:.2g}") + "<extra>%{fullData.name}</extra>"))
    fig.add_trace(go.Scatter(x=[2, 2, 1, 1], y=[0.5, 1, 2, max(4.0, float(df.nu.max()))], mode="lines",
                             name="Levy walk: α = 2 (ν < 1), 3 − ν (1 < ν < 2), 1 (ν > 2)",
                             line=dict(dash="dash", color="red")))
    if brushed is not None and brushed.any():
        fig.add_trace(brushed_trace(summary[brushed].dropna(subset=["nu", "alpha"]), "alpha", "nu"))
    fig.update_layout(xaxis_title=label("alpha"), yaxis_title=label("nu"), template=TEMPLATE,
                      title=dict(text=f"hollow: the power law ruled out by its goodness of fit (p < {GOF_REJECT:g})",
                                                                 font=dict(size=12)))
    return fig


BRUSH = dict(symbol="circle-open", size=16, color="black", line=dict(width=2.5))
"""How groups brushed on alpha(E) are ringed on the other views."""


def brushed_trace(df: pd.DataFrame, x: str, y: str) -> go.Scatter:
    """Rings around the rows of ``df`` (the brushed groups) at (x, y), named with their count."""
    return go.Scatter(x=df[x], y=df[y], mode="markers", marker=BRUSH, name=f"brushed on α(E) ({len(df)})",
                      hoverinfo="skip")


MAX_CELLS = 250_000
"""Heatmap cells sent to the browser at most; finer grids are averaged over blocks of cells."""


def _grid(summary: pd.DataFrame, x: str, y: str, value: str):
    """The (y, x) grid of ``value`` (mean over groups sharing a cell) and of a representative group id,
    with the axis values; coarsened by block means when it has more than MAX_CELLS cells."""
    xs, ix = np.unique(summary[x].to_numpy(), return_inverse=True)
    ys, iy = np.unique(summary[y].to_numpy(), return_inverse=True)
    fx = fy = 1
    while (xs.size // fx) * (ys.size // fy) > MAX_CELLS:
        fx, fy = (fx * 2, fy) if xs.size / fx >= ys.size / fy else (fx, fy * 2)
    nx, ny = -(-xs.size // fx), -(-ys.size // fy)
    cell = (iy // fy) * nx + ix // fx
    v = summary[value].to_numpy(float)
    good = np.isfinite(v)
    total = np.bincount(cell[good], weights=v[good], minlength=nx * ny)
    count = np.bincount(cell[good], minlength=nx * ny)
    with np.errstate(invalid="ignore", divide="ignore"):
        z = np.where(count > 0, total / count, np.nan).reshape(ny, nx)
    group = np.full(nx * ny, -1)
    group[cell[::-1]] = summary["group"].to_numpy()[::-1]  # the first group of each cell
    centre = lambda a, f, n: np.array([a[i * f: (i + 1) * f].mean() for i in range(n)])  # noqa: E731
    return z, group.reshape(ny, nx), centre(xs, fx, nx), centre(ys, fy, ny), fx * fy


def phase_map_figure(summary: pd.DataFrame, x: str, y: str, value: str = "alpha",
                     brushed: pd.Series | None = None, finer: tuple = ()) -> go.Figure:
    """Heatmap of value over two grid columns; hover shows the cell's initial condition and values.  A
    grid of more than MAX_CELLS cells is drawn as means over blocks of cells (said in the title).
    ``brushed`` (a boolean mask of the rows) rings the cells of the groups boxed on alpha(E).  ``finer``
    holds (name, summary) pairs of finer maps over boxed regions (engine.explore.refined_map), drawn
    over the coarse cells on the same colour scale (their cells open nothing: customdata -1).  The cell
    centres are an invisible scatter, so that the toolbar offers box select on the map (a heatmap alone
    has no selectable points): a box on them is a region to refine (dashboard/pages/phase_map.py)."""
    if summary.empty or not {x, y} <= set(summary.columns):
        return empty_figure("no phase map: the run needs a 2-D grid ([[initial.grid]] twice, or energy and one axis)")
    if value not in summary:
        return empty_figure(f"no {symbol(value)} in this run" + (": add [observe.bouts] to the study"
                                                              if value.startswith(("nu", "n_bouts")) else ""))
    name = label(value)
    def shown(df):  # decades: log10 of the positive values
        return df.assign(**{value: np.log10(df[value].where(df[value] > 0))}) if value in LOG_COLOURS else df

    if value in LOG_COLOURS:
        name = f"log₁₀ {symbol(value)}"
    summary = shown(summary)
    finer = [(n, shown(df)) for n, df in finer if not df.empty and {x, y, value} <= set(df.columns)]
    z, group, xs, ys, block = _grid(summary, x, y, value)
    exponent = value in ("alpha", "alpha_geometric")  # on the regimes' fixed scale
    zmin, zmax = (0.0, 2.2) if exponent else (None, None)
    if finer and not exponent:  # one scale for the coarse and the finer cells
        every = np.concatenate([z.ravel()] + [df[value].to_numpy(float) for _, df in finer])
        zmin, zmax = float(np.nanmin(every)), float(np.nanmax(every))
    fig = go.Figure(go.Heatmap(z=z, x=xs, y=ys, customdata=group, colorscale="RdBu_r" if exponent else "Viridis",
                               zmin=zmin, zmax=zmax,
                               colorbar=dict(title=name),
                               hovertemplate=f"{symbol(x)} = %{{x:.4g}}<br>{symbol(y)} = %{{y:.4g}}<br>"
                                             f"{name.split(' [')[0]} = %{{z:.4g}}"
                                             "<br>group %{customdata}<extra></extra>"))
    gx, gy = np.meshgrid(xs, ys)  # the cell centres, invisible: what the toolbar's box select selects
    fig.add_trace(go.Scatter(x=gx.ravel(), y=gy.ravel(), mode="markers", name="cells (box select)", showlegend=False,
                             hoverinfo="skip", marker=dict(opacity=0), selected=dict(marker=dict(opacity=0)),
                             unselected=dict(marker=dict(opacity=0))))
    for finer_name, df in finer:
        fz, _, fxs, fys, _ = _grid(df, x, y, value)
        fig.add_trace(go.Heatmap(z=fz, x=fxs, y=fys, customdata=np.full(fz.shape, -1), name=finer_name,
                                 colorscale="RdBu_r" if exponent else "Viridis", zmin=zmin, zmax=zmax, showscale=False,
                                 hovertemplate=f"{finer_name}<br>{symbol(x)} = %{{x:.4g}}<br>{symbol(y)} = %{{y:.4g}}<br>"
                                               f"{name.split(' [')[0]} = %{{z:.4g}}<extra></extra>"))
    if brushed is not None and brushed.any():
        fig.add_trace(brushed_trace(summary[brushed], x, y))
    title = f"means over blocks of {block} cells ({len(summary)} groups)" if block > 1 else None
    fig.update_layout(xaxis=_axis(x), yaxis=_axis(y), template=TEMPLATE, title=title)
    return fig


def poincare_figure(points: pd.DataFrame, highlight: pd.DataFrame | None = None, bins: int = 300,
                    x_range=(0.0, 1.0), y_range=(0.0, 2 * np.pi)) -> go.Figure:
    """Section points (J1/J2, psi1) as a density image computed on the server (2-D histogram over the
    visible range, ln(1 + crossings per bin) on its colour bar), a few trajectories overlaid as WebGL
    scatter."""
    if points.empty or not {"J1_over_J2", "psi1"} <= set(points.columns):
        return empty_figure("no Poincare section in the selected runs")
    h, xe, ye = np.histogram2d(points.J1_over_J2, points.psi1, bins=bins, range=[x_range, y_range])
    fig = go.Figure(go.Heatmap(z=np.log1p(h.T), x=0.5 * (xe[1:] + xe[:-1]), y=0.5 * (ye[1:] + ye[:-1]),
                               colorscale="Greys", colorbar=dict(title="ln(1 + crossings)", x=1.02),
                               hovertemplate="J₁/J₂ = %{x:.3f}<br>ψ₁ = %{y:.3f}<br>ln(1 + n) = %{z:.2f}<extra></extra>"))
    if highlight is not None and len(highlight):
        for key, df in highlight.groupby("trajectory"):
            fig.add_trace(go.Scattergl(x=df.J1_over_J2, y=df.psi1, mode="markers", marker=dict(size=3),
                                       name=f"trajectory {key}"))
    fig.update_layout(xaxis=dict(title=label("J1_over_J2"), range=list(x_range)),
                      yaxis=dict(range=list(y_range), **_axis("psi1")), template=TEMPLATE)
    return fig


MAX_PANELS = 6
"""Energies in the small-multiples view of the sections (the SI's Poincare figure has six)."""


def poincare_panels_figure(points: pd.DataFrame, bins: int = 150) -> go.Figure:
    """The SI's Poincare figure: one density panel (J1/J2, psi1) per energy, side by side in two rows of
    three, at most MAX_PANELS energies (evenly chosen from the run's when it has more)."""
    from plotly.subplots import make_subplots

    if points.empty or not {"J1_over_J2", "psi1", "energy"} <= set(points.columns):
        return empty_figure("no Poincare section in the selected runs")
    energies = np.sort(points.energy.round(6).unique())
    if energies.size > MAX_PANELS:
        energies = energies[np.round(np.linspace(0, energies.size - 1, MAX_PANELS)).astype(int)]
    cols = min(3, energies.size)
    rows = -(-energies.size // cols)
    fig = make_subplots(rows=rows, cols=cols, shared_xaxes=True, shared_yaxes=True, horizontal_spacing=0.03,
                        vertical_spacing=0.1, subplot_titles=[f"E = {e:g}" for e in energies])
    for i, e in enumerate(energies):
        pts = points[np.isclose(points.energy, e, rtol=0, atol=5e-7)]
        h, xe, ye = np.histogram2d(pts.J1_over_J2, pts.psi1, bins=bins, range=[[0, 1], [0, 2 * np.pi]])
        fig.add_trace(go.Heatmap(z=np.log1p(h.T), x=0.5 * (xe[1:] + xe[:-1]), y=0.5 * (ye[1:] + ye[:-1]),
                                 colorscale="Greys", coloraxis="coloraxis", name=f"E = {e:g}",
                                 hovertemplate="J₁/J₂ = %{x:.3f}<br>ψ₁ = %{y:.3f}<br>ln(1 + n) = %{z:.2f}<extra></extra>"),
                      row=i // cols + 1, col=i % cols + 1)
    fig.update_xaxes(title=label("J1_over_J2"), row=rows, range=[0, 1])
    fig.update_yaxes(range=[0, 2 * np.pi], **pi_ticks())
    fig.update_yaxes(title=label("psi1"), col=1)
    fig.update_layout(template=TEMPLATE, height=330 * rows, title="log density of crossings, one panel per energy",
                      coloraxis=dict(colorscale="Greys", colorbar=dict(title="ln(1 + crossings)")))
    return fig


def theta_figure(series: pd.DataFrame) -> go.Figure:
    if series.empty:
        return empty_figure("no theta series stored: add [observe.series] to the study")
    fig = go.Figure()
    for key, df in series.groupby("trajectory"):
        fig.add_trace(go.Scattergl(x=df.time, y=df.theta, mode="lines", name=f"trajectory {key}"))
    fig.update_layout(xaxis_title=label("time"), yaxis_title=label("theta"), template=TEMPLATE)
    return fig


def turning_points_figure(series: pd.DataFrame, window: float | None) -> go.Figure:
    """theta1(t) of one trajectory with the bouts' turning points marked (paper Fig. 3a): the extrema of
    theta smoothed over ``window`` (time) where the smoothed angular velocity changes sign
    (engine.observables.bouts.turning_points, the kernel's definition).  The series' strobe replaces the
    kernel's sample interval, so where the two differ the marks are the kernel's up to one strobe."""
    if series.empty:
        return empty_figure("this group kept no theta series (add [observe.series] to the study)")
    if window is None:
        return empty_figure("this run has no bouts observer: nothing marks the turning points")
    one = series[series.trajectory == series.trajectory.iloc[0]].sort_values("time")
    t, theta = one.time.to_numpy(), one.theta.to_numpy()
    step = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    turns = turning_points(theta, max(1, round(window / step)))
    small = decimate(one)
    fig = go.Figure(go.Scattergl(x=small.time, y=small.theta, mode="lines", name=f"θ₁, trajectory {one.trajectory.iloc[0]}",
                                 line=dict(color="#444")))
    fig.add_trace(go.Scattergl(x=t[turns], y=theta[turns], mode="markers", name=f"turning points ({turns.size})",
                               marker=dict(color="#d62728", size=7, symbol="diamond")))
    fig.update_layout(xaxis_title=label("time"), yaxis_title=label("theta"), template=TEMPLATE,
                      title=f"bouts: the smoothed velocity (window {window:.3g}) changes sign at the marks")
    return fig


def spectrum_figure(series: pd.DataFrame) -> go.Figure:
    """Welch spectra of theta and of the angular velocity (log-log; scipy's one-sided power spectral
    density per unit frequency f = omega / 2 pi, so that its integral over f is the variance: rad^2 t
    for theta, rad^2 / t for its velocity), the linear modes sqrt(3/2) (degenerate pair) and sqrt(3)
    (stretch) marked (paper Fig. 2)."""
    if series.empty or len(series) < 64:
        return empty_figure("series too short for a spectrum")
    fig = go.Figure()
    nyquist = np.inf
    for key, df in series.groupby("trajectory"):
        dt = float(np.median(np.diff(df.time.to_numpy())))
        nyquist = min(nyquist, np.pi / dt)
        omega, p_theta, p_vel = spectra(df.theta.to_numpy(), dt)
        fig.add_trace(go.Scatter(x=omega[1:], y=p_theta[1:], mode="lines", name=f"θ₁, trajectory {key}"))
        fig.add_trace(go.Scatter(x=omega[1:], y=p_vel[1:], mode="lines", name=f"dθ₁/dt, trajectory {key}",
                                 line=dict(dash="dot")))
    marked_vline(fig, OMEGA_DEGENERATE, "√(3/2)", log_x=True, xanchor="right", line_dash="dash", line_color="red")
    marked_vline(fig, OMEGA_STRETCH, "√3", log_x=True, line_dash="dot", line_color="red")
    title = None
    if nyquist < OMEGA_STRETCH:
        title = (f"warning: the strobe's Nyquist frequency π/Δt = {nyquist:.3g} is below the linear modes √(3/2) and √3; "
                 "they alias (store the series with a finer observe.series.stride)")
    fig.update_layout(xaxis_type="log", yaxis_type="log", xaxis_title=label("omega"),
                      yaxis_title="one-sided PSD per unit f = ω/2π: θ₁ [rad² t], θ₁' [rad² / t]",
                      template=TEMPLATE, title=dict(text=title, font=dict(color="#b2182b", size=13)) if title else None)
    return fig


def nyquist_warning(series: pd.DataFrame) -> str | None:
    """A sentence when the series is strobed too coarsely to show the linear modes (π/Δt < √3), else None."""
    if series.empty or len(series) < 2:
        return None
    dt = float(series.groupby("trajectory").time.apply(lambda t: np.median(np.diff(t.to_numpy()))).max())
    return (f"The series is strobed every {dt:.3g}: its Nyquist frequency π/Δt = {np.pi / dt:.3g} is below the linear "
            "modes √(3/2) and √3, which alias in the spectrum." if np.pi / dt < OMEGA_STRETCH else None)


def _shape_unit_vectors(one: pd.DataFrame, params=None) -> np.ndarray:
    from engine import model

    q = one[["x1", "y1", "x2", "y2", "x3", "y3"]].to_numpy().reshape(-1, 3, 2)
    w = model.shape_coordinates(params or model.Parameters(), q)  # Jacobi vectors: no centre-of-mass shift needed
    return w / np.linalg.norm(w, axis=1)[:, None]


def shape_sphere_figure(series: pd.DataFrame, params=None) -> go.Figure:
    """The path of w/|w| on the shape sphere (3-D); the equilateral shapes are the poles, collinear
    shapes the equator, and a closed loop turns the triangle by half its solid angle."""
    if series.empty or "x1" not in series:
        return empty_figure("no positions stored with this series")
    u = _shape_unit_vectors(series, params)
    phi, chi = np.meshgrid(np.linspace(0, 2 * np.pi, 37), np.linspace(0, np.pi, 19))
    fig = go.Figure([
        go.Surface(x=np.sin(chi) * np.cos(phi), y=np.sin(chi) * np.sin(phi), z=np.cos(chi), opacity=0.15,
                   showscale=False, colorscale=[[0, "lightgray"], [1, "lightgray"]], hoverinfo="skip"),
        go.Scatter3d(x=u[:, 0], y=u[:, 1], z=u[:, 2], mode="lines", line=dict(width=2, color=series.time,
                     colorscale="Viridis"), name="w/|w|"),
    ])
    fig.update_layout(scene=dict(xaxis_title="w1", yaxis_title="w2", zaxis_title="w3", aspectmode="cube"),
                      template=TEMPLATE, height=520)
    return fig


MASS_COLOURS = ("#1f77b4", "#d62728", "#2ca02c")
"""One colour per mass, in every picture of the masses."""


def long_exposure_figure(series: pd.DataFrame) -> go.Figure:
    """All positions of the three masses over the stored times on one picture (paper Fig. 2 a-d)."""
    if series.empty or "x1" not in series:
        return empty_figure("no positions stored with this series")
    fig = go.Figure()
    for m, colour in zip((1, 2, 3), MASS_COLOURS):
        fig.add_trace(go.Scattergl(x=series[f"x{m}"], y=series[f"y{m}"], mode="markers", name=f"mass {m}",
                                   marker=dict(size=2, color=colour, opacity=0.25)))
    fig.update_layout(xaxis_title="x", yaxis_title="y", yaxis_scaleanchor="x", template=TEMPLATE, height=520)
    return fig


ANIMATION_FRAMES = 200
"""Frames of a triangle animation at most (every k-th stored point of the window shown)."""
def triangle_animation(series: pd.DataFrame, start: float = 0.0, span: float | None = None) -> go.Figure:
    """The triangle moving in the lab frame over [start, start + span] of a kept series (x1..y3): the three
    masses, the springs between them and the orientation line along r1 - r2 (the direction theta1 measures)
    through the centre of mass, as plotly frames with play / pause and a time slider.  At zero angular
    momentum the triangle turns only through its shape changes (the "falling cat")."""
    if series is None or series.empty or "x1" not in series:
        return empty_figure("no positions stored with this series")
    one = series.sort_values("time")
    t = one.time.to_numpy()
    end = start + span if span else t[-1]
    window = one[(t >= start) & (t <= end)]
    if window.empty:
        return empty_figure(f"no stored point between t = {start:g} and {end:g}")
    window = window.iloc[:: max(1, -(-len(window) // ANIMATION_FRAMES))]
    xy = window[[f"{c}{m}" for m in (1, 2, 3) for c in "xy"]].to_numpy().reshape(-1, 3, 2)
    reach = 1.15 * float(np.abs(xy).max())

    def traces(p):
        ring = np.vstack([p, p[:1]])
        direction = (p[0] - p[1]) / max(float(np.hypot(*(p[0] - p[1]))), 1e-300)
        centre = p.mean(axis=0)
        line = np.vstack([centre - reach * direction, centre + reach * direction])
        return [go.Scatter(x=ring[:, 0], y=ring[:, 1], mode="lines", line=dict(color="#888", width=2), name="springs"),
                go.Scatter(x=line[:, 0], y=line[:, 1], mode="lines", line=dict(color="black", dash="dot", width=1),
                           name="orientation (r₁ − r₂)"),
                go.Scatter(x=p[:, 0], y=p[:, 1], mode="markers", marker=dict(size=16, color=list(MASS_COLOURS)),
                           name="masses 1, 2, 3")]

    times = window.time.to_numpy()
    frames = [go.Frame(data=traces(p), name=f"{tk:.6g}") for p, tk in zip(xy, times)]
    step = dict(mode="immediate", frame=dict(duration=0, redraw=False), transition=dict(duration=0))
    fig = go.Figure(data=traces(xy[0]), frames=frames)
    fig.update_layout(
        xaxis=dict(range=[-reach, reach], title="x", zeroline=False), template=TEMPLATE, height=560,
        yaxis=dict(range=[-reach, reach], title="y", scaleanchor="x", zeroline=False),
        title=dict(text=f"the triangle in the lab frame, t = {times[0]:.6g} to {times[-1]:.6g} ({len(frames)} frames)",
                   x=0.5, xanchor="center"), legend=dict(x=1.02, xanchor="left", y=1.0),
        updatemenus=[dict(type="buttons", direction="left", x=0.0, y=1.12, showactive=False, buttons=[
            dict(label="▶ play", method="animate", args=[None, dict(step, frame=dict(duration=40, redraw=False),
                                                                     fromcurrent=True)]),
            dict(label="❚❚ pause", method="animate", args=[[None], step])])],
        sliders=[dict(active=0, currentvalue=dict(prefix="t = "), pad=dict(t=40), steps=[
            dict(label=f.name, method="animate", args=[[f.name], step]) for f in frames])])
    return fig


# ----------------------------------------------------------------------------- one group: MSD, moments, bouts

def msd_fit_figure(msd: pd.DataFrame, row: pd.Series | None, window: tuple[float, float] | None) -> go.Figure:
    """<dtheta^2>(t) of one group on log-log axes, one trace per estimator, with the fitted 2 K_alpha t^alpha
    over the fit window (shaded) and t and t^2 guides through the first point of the window."""
    if msd is None or msd.empty or "msd" not in msd:
        return empty_figure("no MSD rows stored for this group (a run with [observe.msd] rows = \"none\" keeps the fits only)")
    fig = go.Figure()
    for est, df in msd.groupby("estimator", observed=True):
        df = df.sort_values("lag")
        if "msd_se" in df and np.isfinite(df.msd_se).any():
            _msd_band(fig, df, est)
        fig.add_trace(go.Scatter(x=df.lag, y=df.msd, mode="markers+lines", name=f"MSD ({est})",
                                 hovertemplate="t = %{x:.4g}<br>⟨Δθ²⟩ = %{y:.4g}<extra>%{fullData.name}</extra>"))
    if window is not None:
        fig.add_vrect(x0=window[0], x1=window[1], fillcolor="lightblue", opacity=0.25, line_width=0)
        top_label(fig, window[0], "fit window", log_x=True)
        if row is not None and np.isfinite(row.get("alpha", np.nan)) and "K_alpha" in row:
            t = np.geomspace(window[0], window[1], 20)
            fig.add_trace(go.Scatter(x=t, y=2 * row.K_alpha * t ** row.alpha, mode="lines",
                                     name=f"fit: α = {row.alpha:.3g}", line=dict(color="black", width=3)))
            t0 = window[0]
            y0 = 2 * row.K_alpha * t0 ** row.alpha
            lags = np.geomspace(msd.lag.min(), msd.lag.max(), 20)
            for power, dash_ in ((1, "dot"), (2, "dash")):
                fig.add_trace(go.Scatter(x=lags, y=y0 * (lags / t0) ** power, mode="lines", name={1: "∝ t", 2: "∝ t²"}[power],
                                         line=dict(color="gray", dash=dash_, width=1)))
    lo, hi = np.log10(msd.lag.min()), np.log10(msd.lag.max())
    fig.update_layout(xaxis_type="log", yaxis_type="log", xaxis_title=label("lag"), yaxis_title="⟨Δθ₁²⟩(t) [rad²]",
                      template=TEMPLATE, xaxis_range=[lo - 0.1, hi + 0.1])
    return fig


MSD_BAND_Z = 1.96
"""The MSD band is the group mean +- this many standard errors over its replicas (95% for a normal mean)."""


BAND_FILLS = {"segments": "rgba(31,119,180,0.2)", "multitau": "rgba(255,127,14,0.2)"}
"""Fill of each estimator's band over replicas (translucent blue and orange)."""


def _msd_band(fig: go.Figure, df: pd.DataFrame, estimator: str) -> None:
    """The 95% band of one estimator's MSD over the group's replicas (msd +- MSD_BAND_Z standard errors,
    the lower edge kept above zero on the log axis: at 1% of the MSD where the band would cross it)."""
    se = df.msd_se.fillna(0.0)
    upper, lower = df.msd + MSD_BAND_Z * se, (df.msd - MSD_BAND_Z * se).clip(lower=0.01 * df.msd)
    fig.add_trace(go.Scatter(x=np.concatenate([df.lag, df.lag[::-1]]), y=np.concatenate([upper, lower[::-1]]),
                             fill="toself", mode="lines", line=dict(width=0), fillcolor=BAND_FILLS.get(estimator, BAND_FILLS["segments"]),
                             name=f"95% band over replicas ({estimator})", hoverinfo="skip"))


def zeta_figure(row: pd.Series | None) -> go.Figure:
    """zeta(q) of one group with its bilinear fit (slope_low below q_c, slope_high above) and the guides
    zeta = q (ballistic), q/2 (diffusive) and q alpha/2 (a self-similar walk with the group's alpha: a
    Levy walk bends away from it, the paper's bilinear zeta).  Each zeta(q) carries its 95% bootstrap
    interval over the group's trajectories where the summary has one (``zeta_<q>_lo``, ``_hi``)."""
    orders = zeta_columns(row.index) if row is not None else []
    if not orders:
        return empty_figure("no fractional moments for this group")
    q = np.array([o for o, _ in orders])
    points = pd.DataFrame({"zeta": row[[c for _, c in orders]].to_numpy(float)})
    for end in ("_lo", "_hi"):
        if all(c + end in row.index for _, c in orders):
            points["zeta" + end] = row[[c + end for _, c in orders]].to_numpy(float)
    fig = go.Figure(go.Scatter(x=q, y=points.zeta, mode="markers", name="ζ(q)", marker=dict(size=9),
                               error_y=zeta_error(points)))
    fig.add_trace(go.Scatter(x=[0, q.max()], y=[0, q.max()], mode="lines", name="ζ = q (ballistic)",
                             line=dict(color="gray", dash="dash")))
    fig.add_trace(go.Scatter(x=[0, q.max()], y=[0, q.max() / 2], mode="lines", name="ζ = q/2 (diffusive)",
                             line=dict(color="gray", dash="dot")))
    alpha = row.get("alpha", np.nan)
    if np.isfinite(alpha):
        fig.add_trace(go.Scatter(x=[0, q.max()], y=[0, q.max() * alpha / 2], mode="lines",
                                 name=f"ζ = q α/2 (self-similar, α = {alpha:.3g})", line=dict(color="#2166ac", dash="dashdot")))
    if np.isfinite(row.get("zeta_q_c", np.nan)):
        s1, s2, qc = row.zeta_slope_low, row.zeta_slope_high, row.zeta_q_c
        x = np.array([0, qc, q.max()])
        fig.add_trace(go.Scatter(x=x, y=np.array([0, s1 * qc, s1 * qc + s2 * (q.max() - qc)]), mode="lines",
                                 name=f"bilinear: {s1:.3g} below q = {qc:.3g}, {s2:.3g} above", line=dict(color="black")))
    fig.update_layout(xaxis_title="moment order q", yaxis_title="ζ(q)", template=TEMPLATE)
    return fig


def bouts_figure(bouts: pd.DataFrame, row: pd.Series | None) -> go.Figure:
    """The bout-length density Psi(T) of one group (completed bouts, count / (bin width x total)) on
    log-log axes, each bin with its Poisson error (one sigma: density / sqrt(count)), with the fitted
    tail T^-(nu+1) above the chosen cutoff t_min."""
    if bouts is None or bouts.empty:
        return empty_figure("no bouts for this group (add [observe.bouts] to the study)")
    if bouts["count"].sum() == 0:
        return empty_figure("no completed bout in this group: theta1 never reversed (a ballistic or librating orbit)")
    df = bouts[bouts["count"] > 0]
    total = bouts["count"].sum()
    width = np.where(np.isfinite(df.t_hi), df.t_hi - df.t_lo, df.t_lo)
    mid = np.sqrt(df.t_lo * np.where(np.isfinite(df.t_hi), df.t_hi, 2 * df.t_lo))
    density = df["count"] / (width * total)
    fig = go.Figure(go.Scatter(x=mid, y=density, mode="markers", name="completed bouts (±1σ Poisson: density / √count)",
                               error_y=dict(type="data", array=density / np.sqrt(df["count"]), visible=True)))
    if row is not None and np.isfinite(row.get("nu", np.nan)):
        t0, nu = row.nu_t_min, row.nu
        tail = bouts[bouts.t_lo >= t0 * (1 - 1e-9)]["count"].sum() / total
        t = np.geomspace(t0, float(mid.max()) * 1.5, 20)
        fig.add_trace(go.Scatter(x=t, y=tail * nu / t0 * (t / t0) ** (-nu - 1), mode="lines",
                                 name=f"fit: ν = {nu:.3g} above t_min = {t0:.3g}", line=dict(color="black")))
        fig.add_vline(x=t0, line_dash="dot", line_color="gray")
    fig.update_layout(xaxis_type="log", yaxis_type="log", xaxis_title=label("bout"), yaxis_title="Ψ(T)",
                      template=TEMPLATE)
    return fig


def nu_scan_figure(bouts: pd.DataFrame, row: pd.Series | None) -> go.Figure:
    """nu(t_min): the tail exponent with the cutoff at each bin edge (bouts table), with its error, the
    KS-chosen cutoff marked: how much the exponent depends on the cutoff."""
    if bouts is None or "nu_above" not in bouts or bouts.nu_above.isna().all():
        return empty_figure("no tail scan for this group (fewer than 50 bouts above every cutoff)")
    df = bouts.dropna(subset=["nu_above"])
    fig = go.Figure(go.Scatter(x=df.t_lo, y=df.nu_above, mode="markers+lines", name="ν(t_min)",
                               error_y=dict(type="data", array=1.96 * df.nu_above_err, visible=True),
                               text=[f"{int(n)} bouts above, KS {k:.3g}" for n, k in zip(df.n_above, df.ks_above)]))
    if row is not None and np.isfinite(row.get("nu_t_min", np.nan)):
        marked_vline(fig, row.nu_t_min, f"KS choice (p = {row.get('nu_gof_p', np.nan):.2g})", log_x=True,
                     line_dash="dot", line_color="black")
    fig.update_layout(xaxis_type="log", xaxis_title=label("t_min"), yaxis_title=label("nu"), template=TEMPLATE)
    return fig


def lyapunov_time_figure(rows: pd.DataFrame | None, final: pd.Series | None = None) -> go.Figure:
    """The running Benettin estimate lambda(t) = sum(t) / t of one group (table lyapunov_time): the median
    over its trajectories with the 16-84% band of the finite-time exponents, and the mean; each
    trajectory's lambda at the end (``final``) as points; the regular-orbit guide ln(t) / t (a deviation
    growing linearly) through the median at the earliest t >= 10.  A chaotic group settles on a plateau
    with a narrowing band; a regular one follows the guide down."""
    if rows is None or rows.empty or "lyapunov_median" not in rows:
        return empty_figure("no running λ(t) for this group: set running = true in [observe.lyapunov]")
    df = rows.sort_values("time")
    t = df.time.to_numpy(float)
    fig = go.Figure([
        go.Scatter(x=np.concatenate([t, t[::-1]]), y=np.concatenate([df.lyapunov_hi, df.lyapunov_lo[::-1]]),
                   fill="toself", mode="lines", line=dict(width=0), fillcolor="rgba(33,102,172,0.2)", hoverinfo="skip",
                   name="16-84% of the trajectories"),
        go.Scatter(x=t, y=df.lyapunov_median, mode="lines+markers", name="median λ(t)", line=dict(color="#2166ac"),
                   customdata=df.n, hovertemplate="t = %{x:.4g}<br>median λ = %{y:.4g}<br>%{customdata} trajectories"
                                                  "<extra></extra>"),
        go.Scatter(x=t, y=df.lyapunov_mean, mode="lines", name="mean λ(t)", line=dict(color="#2166ac", dash="dot"))])
    anchor = df[df.time >= 10]
    if len(anchor) > 1:
        t0, y0 = float(anchor.time.iloc[0]), float(anchor.lyapunov_median.iloc[0])
        guide = t[t >= t0]
        fig.add_trace(go.Scatter(x=guide, y=y0 * np.log(guide) / guide * t0 / np.log(t0), mode="lines",
                                 name="∝ ln t / t (regular orbit)", line=dict(color="gray", dash="dash")))
    if final is not None and len(final.dropna()):
        fig.add_trace(go.Scatter(x=np.full(final.notna().sum(), t[-1]), y=final.dropna(), mode="markers",
                                 name=f"each trajectory at t = {t[-1]:.4g}", marker=dict(color="black", size=6,
                                                                                        symbol="line-ew-open")))
    fig.add_hline(y=0, line_color="lightgray")
    fig.update_layout(xaxis_type="log", xaxis_title=label("time"), yaxis_title="finite-time λ(t) [1 / √(m/k)]",
                      template=TEMPLATE)
    return fig


NO_ERGODICITY = "no time-averaged MSD for this group: add [observe.ergodicity] to the study"


def _band(x, lo, hi, colour: str, name: str) -> go.Scatter:
    """A filled band between ``lo`` and ``hi`` over ``x`` (NaN ends dropped)."""
    keep = np.isfinite(lo) & np.isfinite(hi)
    x, lo, hi = np.asarray(x)[keep], np.asarray(lo)[keep], np.asarray(hi)[keep]
    return go.Scatter(x=np.concatenate([x, x[::-1]]), y=np.concatenate([hi, lo[::-1]]), fill="toself", mode="lines",
                      line=dict(width=0), fillcolor=colour, hoverinfo="skip", name=name)


def ergodicity_figure(rows: pd.DataFrame | None, ageing: pd.DataFrame | None = None) -> go.Figure:
    """One group's ensemble MSD from the start (EAMSD) and mean time-averaged MSD (TAMSD) against the lag,
    log-log, and their ratio TAMSD / EAMSD with its 95% bootstrap band on a second axis (1: time and
    ensemble averages agree) (table ``ergodicity``, engine.observables.ergodicity); with the ``ageing``
    table, the EAMSD from each later start t_a too (dashed) and its ratio to the TAMSD."""
    if rows is None or rows.empty or "tamsd" not in rows:
        return empty_figure(NO_ERGODICITY)
    df = rows.sort_values("lag")
    aged = []
    for k, (age, one) in enumerate(ageing.sort_values("lag").groupby("age") if ageing is not None and len(ageing) else ()):
        colour = LINE_COLOURS[(k + 2) % len(LINE_COLOURS)]
        aged += [go.Scatter(x=one.lag, y=one.eamsd, mode="lines", name=f"EAMSD from t_a = {age:g}", legendgroup=str(age),
                            line=dict(color=colour, dash="dash")),
                 go.Scatter(x=one.lag, y=one.tamsd / one.eamsd, mode="lines", name=f"TAMSD / EAMSD(t_a = {age:g})",
                            yaxis="y2", legendgroup=str(age), line=dict(color=colour, dash="dash"))]
    fig = go.Figure([
        go.Scatter(x=df.lag, y=df.eamsd, mode="lines+markers", name="EAMSD ⟨(θ(t) − θ(0))²⟩", line=dict(color="#b2182b")),
        go.Scatter(x=df.lag, y=df.tamsd, mode="lines+markers", name="mean TAMSD ⟨δ²(t)⟩", line=dict(color="#2166ac")),
        _band(df.lag, df.ratio_lo, df.ratio_hi, "rgba(90,90,90,0.2)", "ratio: 95% bootstrap").update(yaxis="y2"),
        go.Scatter(x=df.lag, y=df.ratio, mode="lines", name="TAMSD / EAMSD", yaxis="y2", line=dict(color="black", dash="dot")),
        *aged])
    fig.update_layout(xaxis=dict(type="log", title=label("lag"), anchor="y2"),  # the lag axis under both panels
                      yaxis=dict(type="log", title="MSD [rad²]", domain=[0.35, 1.0]),
                      yaxis2=dict(domain=[0.0, 0.28], title="TAMSD / EAMSD", type="log"), template=TEMPLATE)
    fig.add_hline(y=1, line_color="lightgray", yref="y2")
    return fig


def eb_figure(rows: pd.DataFrame | None) -> go.Figure:
    """One group's ergodicity-breaking parameter EB(t) = <(delta^2)^2> / <delta^2>^2 - 1 over its
    trajectories, with its 95% bootstrap band and the Brownian value 4 t / (3 T); and the kurtosis of the
    displacement from the start (3: Gaussian) on a second axis."""
    if rows is None or rows.empty or "eb" not in rows:
        return empty_figure(NO_ERGODICITY)
    df = rows.sort_values("lag")
    fig = go.Figure([
        _band(df.lag, df.eb_lo, df.eb_hi, "rgba(33,102,172,0.2)", "EB: 95% bootstrap"),
        go.Scatter(x=df.lag, y=df.eb, mode="lines+markers", name="EB(t)", line=dict(color="#2166ac")),
        go.Scatter(x=df.lag, y=df.eb_brownian, mode="lines", name="Brownian motion: 4t / (3T)",
                   line=dict(color="gray", dash="dash")),
        go.Scatter(x=df.lag, y=df["kurtosis"], mode="lines", name="kurtosis of θ(t) − θ(0) (Gaussian: 3)", yaxis="y2",
                   line=dict(color="#b2182b", dash="dot"))])
    fig.update_layout(xaxis=dict(type="log", title=label("lag")), yaxis=dict(type="log", title="EB"),
                      yaxis2=dict(overlaying="y", side="right", title="kurtosis", showgrid=False), template=TEMPLATE)
    return fig


def velocity_autocorrelation_figure(series: pd.DataFrame, window, summary: pd.DataFrame | None = None):
    """Each kept trajectory's velocity autocorrelation C(t) / C(0) (left) and the running Green-Kubo
    integral I(t) (right, log-log), with its group's D from the MSD where it is stored, and the fit window."""
    if series.empty:
        return empty_figure("no series kept")
    summary = summary.set_index("group") if summary is not None and "group" in summary else summary
    fig = make_subplots(rows=1, cols=2, subplot_titles=("C(t) / C(0) of dθ₁/dt", "I(t) = ∫₀ᵗ C: Green-Kubo"))
    for k, ((g, trajectory), one) in enumerate(series.groupby(["group", "trajectory"])):
        one = one.sort_values("time")
        if one.time.iloc[-1] - one.time.iloc[0] <= window[1]:
            return empty_figure(f"the kept series (T = {one.time.iloc[-1] - one.time.iloc[0]:g}) is not longer than the "
                                f"fit window's end ({window[1]:g}): no autocorrelation over the window")
        gk = autocorrelation.green_kubo(one.theta.to_numpy(), float(np.median(np.diff(one.time.to_numpy()))), window, blocks=0)
        colour = LINE_COLOURS[k % len(LINE_COLOURS)]
        name = f"E = {one.energy.iloc[0]:.3g}" if "energy" in one else f"trajectory {trajectory}"
        fig.add_trace(go.Scatter(x=gk["lag"], y=gk["C"] / gk["C"][0], mode="lines", name=name, legendgroup=name,
                                 line=dict(color=colour)), row=1, col=1)
        fig.add_trace(go.Scatter(x=gk["lag"][1:], y=gk["I"][1:], mode="lines", showlegend=False, legendgroup=name,
                                 line=dict(color=colour)), row=1, col=2)
        d = summary.D.get(g, np.nan) if summary is not None and "D" in summary else np.nan
        if np.isfinite(d):
            fig.add_trace(go.Scatter(x=list(window), y=[d, d], mode="lines", name=f"{name}: D from the MSD",
                                     legendgroup=name, line=dict(color=colour, dash="dash")), row=1, col=2)
    fig.add_vrect(x0=window[0], x1=window[1], fillcolor="gray", opacity=0.12, line_width=0, row=1, col=2)
    fig.update_xaxes(type="log", title_text="t", row=1, col=2)
    fig.update_yaxes(type="log", title_text="I(t) [rad² / t]", exponentformat="power", row=1, col=2)
    fig.update_xaxes(title_text="t", range=[0, min(60.0, window[1])], row=1, col=1)
    fig.update_layout(template=TEMPLATE)
    return fig


def propagator_figure(rows: pd.DataFrame | None, alpha: float = np.nan, window=None) -> go.Figure:
    """One group's time-averaged propagator P(dtheta, t) at its lags (table ``propagator``), log density
    against the increment, and beside it the collapse t^(1/mu) P(dtheta / t^(1/mu)) with mu = 3 - alpha
    (clipped to [1, 2]: 2 is diffusive scaling, 1 ballistic; a Levy walk's centre scales with the tail
    exponent mu = nu = 3 - alpha): curves that fall on one another collapse.  The title gives the
    measured width exponent gamma (engine.propagator.width_exponent, over the lags in ``window`` if given)
    beside 1/mu; side peaks (fronts, engine.propagator.side_peak) are marked with their speed."""
    if rows is None or rows.empty or "density" not in rows:
        return empty_figure("no increment histograms for this group: add [observe.ergodicity] (propagator_lags) "
                            "to the study")
    mu = float(np.clip(3 - alpha, 1, 2)) if np.isfinite(alpha) else 2.0
    inside = propagator.lags_in_window(rows, window)
    gamma, _ = propagator.width_exponent(rows, inside if inside.size >= 2 else None)
    fig = make_subplots(rows=1, cols=2, subplot_titles=(
        "P(Δθ, t)", f"collapsed: t^(1/μ) P, Δθ / t^(1/μ), μ = {mu:.3g}: 1/μ = {1 / mu:.3g}, median |Δθ| ~ t^{gamma:.3g}"))
    for k, (lag, df) in enumerate(rows[rows.density > 0].groupby("lag")):
        centre = 0.5 * (df.dtheta_lo + df.dtheta_hi).to_numpy()
        scale = lag ** (1 / mu)
        colour = LINE_COLOURS[k % len(LINE_COLOURS)]
        fig.add_trace(go.Scatter(x=centre, y=df.density, mode="lines", name=f"t = {lag:.4g}", line=dict(color=colour),
                                 legendgroup=str(lag)), row=1, col=1)
        fig.add_trace(go.Scatter(x=centre / scale, y=df.density * scale, mode="lines", showlegend=False,
                                 line=dict(color=colour), legendgroup=str(lag)), row=1, col=2)
        speed, _ = propagator.side_peak(rows[rows.lag == lag])
        if np.isfinite(speed):
            x = np.array([-speed, speed]) * lag
            y = np.interp(x, centre, df.density.to_numpy())
            fig.add_trace(go.Scatter(x=x, y=y, mode="markers", marker=dict(color=colour, symbol="triangle-down", size=10),
                                     name=f"front at |u| = {speed:.3g} (t = {lag:.4g})", legendgroup=str(lag)), row=1, col=1)
    fig.update_yaxes(type="log", title_text="density [1 / rad]", exponentformat="power", row=1, col=1)
    fig.update_yaxes(type="log", exponentformat="power", row=1, col=2)
    fig.update_xaxes(title_text="Δθ [rad]", row=1, col=1)
    fig.update_xaxes(title_text="Δθ / t^(1/μ)", row=1, col=2)
    fig.update_layout(template=TEMPLATE)
    return fig


def alpha_ta_figure(trajectories: pd.DataFrame | None) -> go.Figure:
    """The distribution of single-trajectory exponents alpha_ta (each trajectory's own TAMSD slope), over
    the group's good trajectories, with their median."""
    if trajectories is None or trajectories.empty or "alpha_ta" not in trajectories:
        return empty_figure(NO_ERGODICITY)
    a = trajectories[trajectories.status == 0].alpha_ta.dropna()
    if a.empty:
        return empty_figure("no single-trajectory exponent: the fit window holds fewer than two lags of the run")
    fig = go.Figure(go.Histogram(x=a, nbinsx=max(5, min(40, a.size // 2)), name="trajectories",
                                 marker_color="#67a9cf"))
    fig.add_vline(x=float(a.median()), line_dash="dash", annotation_text=f"median {a.median():.3f}")
    fig.update_layout(xaxis_title="single-trajectory exponent α_ta", yaxis_title="trajectories", template=TEMPLATE,
                      bargap=0.05)
    return fig


REGIME_COLOURS = {"ballistic": "#b2182b", "Levy-like": "#ef8a62", "diffusive": "#67a9cf", "subdiffusive": "#2166ac",
                  "non-rotating": "#999999", "unfitted": "#dddddd"}
"""One colour per motion class of engine.regimes (warm: fast transport, cool: slow)."""


def regime_fractions_figure(fractions: pd.DataFrame) -> go.Figure:
    """The fraction of the energy shell in each motion class against E, stacked, each segment with its
    95% Clopper-Pearson interval (engine.atlas.regime_fractions); the hover says how many samples of
    the class are resolved (their interval stays inside the class's band)."""
    if fractions.empty:
        return empty_figure("no atlas: run a study with the microcanonical family (studies/atlas_cpu.toml)")
    fig = go.Figure()
    for regime, df in fractions.groupby("regime", observed=True, sort=False):
        if df["count"].sum() == 0:
            continue
        fig.add_trace(go.Bar(x=df.energy, y=df.fraction, name=str(regime), marker_color=REGIME_COLOURS.get(str(regime)),
                             error_y=dict(type="data", symmetric=False, array=df.hi - df.fraction,
                                          arrayminus=df.fraction - df.lo, thickness=1, width=2),
                             customdata=np.column_stack([df["count"], df.n, df.get("resolved", df["count"])]),
                             hovertemplate="E = %{x:.4g}<br>" + str(regime) + ": %{y:.3f} (%{customdata[0]} of "
                                           "%{customdata[1]}; %{customdata[2]} resolved)<extra></extra>"))
    _shade_regimes(fig)
    fig.update_layout(barmode="stack", xaxis_title=label("energy"), yaxis_title="fraction of the energy shell",
                      yaxis_range=[0, 1.02], template=TEMPLATE)
    return fig


def alpha_distribution_figure(table: pd.DataFrame, column: str = "alpha", per_energy: int = 2000) -> go.Figure:
    """Violins of ``column`` per shell energy (at most ``per_energy`` samples each, a seeded subsample)."""
    if table.empty or column not in table or table[column].notna().sum() == 0:
        return empty_figure(f"no {column} in this run")
    fig = go.Figure()
    for e, df in table.dropna(subset=[column]).groupby("shell_energy"):
        if len(df) > per_energy:
            df = df.sample(per_energy, random_state=0)
        fig.add_trace(go.Violin(x=np.full(len(df), f"{e:.3g}"), y=df[column], name=f"{e:.3g}", showlegend=False,
                                line_color="#444", points=False, spanmode="hard", scalemode="width", width=0.9))
    if column == "alpha":
        for y in (1, 2):
            fig.add_hline(y=y, line_dash="dash", line_color="lightgray")
    fig.update_layout(xaxis_title=label("energy"), yaxis_title=label(column), template=TEMPLATE)
    return fig


def alpha_lyapunov_figure(table: pd.DataFrame, bound: float | None = None) -> go.Figure:
    """alpha against the Lyapunov exponent, coloured by energy, with the regular-orbit bound
    (engine.regimes.regular_bound) as a vertical line: regular outliers sit left of it."""
    df = table.dropna(subset=["alpha", "lyapunov"]) if {"alpha", "lyapunov"} <= set(table.columns) else pd.DataFrame()
    df = df[df.lyapunov > 0] if len(df) else df
    if df.empty:
        return empty_figure("no Lyapunov exponents in this run: add [observe.lyapunov] to the study")
    if len(df) > MAX_POINTS:
        df = df.sample(MAX_POINTS, random_state=0)
    fig = go.Figure(go.Scattergl(x=df.lyapunov, y=df.alpha, mode="markers",
                                 marker=dict(size=4, color=df.shell_energy, colorscale="Viridis",
                                             colorbar=dict(title="E")),
                                 customdata=np.column_stack([df.group, df.run]) if "run" in df else df.group,
                                 hovertemplate="group %{customdata[0]}<br>λ = %{x:.3g}<br>α = %{y:.3f}<br>"
                                               "E = %{marker.color:.4g}<extra></extra>"))
    if bound is not None:
        marked_vline(fig, bound, "regular below", log_x=True, xanchor="right", line_dash="dash", line_color="black")
    fig.update_layout(xaxis_title=label("lyapunov"), yaxis_title=label("alpha"), xaxis_type="log", template=TEMPLATE)
    return fig


def coloured_section_figure(crossings: pd.DataFrame, column: str = "alpha", bins: int = 150) -> go.Figure:
    """The Poincare section (J1/J2, psi1) with each bin coloured by the mean ``column`` of the trajectories
    whose crossings fall in it (engine.atlas.coloured_crossings; log10 for the Lyapunov exponent); a
    bin's hover and click name one of its trajectories' groups."""
    if crossings.empty:
        return empty_figure("no section crossings at this energy: add [observe.poincare] to the study")
    value = crossings.value.to_numpy(float)
    name = "α" if column == "alpha" else column
    if column == "lyapunov":
        value, name = np.log10(np.clip(value, 1e-12, None)), "log₁₀ λ"
    good = np.isfinite(value)
    x, y, g = crossings.J1_over_J2.to_numpy()[good], crossings.psi1.to_numpy()[good], crossings.group.to_numpy()[good]
    value = value[good]
    rng = [[0.0, 1.0], [0.0, 2 * np.pi]]
    count, xe, ye = np.histogram2d(x, y, bins=bins, range=rng)
    total, _, _ = np.histogram2d(x, y, bins=bins, range=rng, weights=value)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(count > 0, total / count, np.nan)
    ix = np.clip(np.digitize(x, xe) - 1, 0, bins - 1)
    iy = np.clip(np.digitize(y, ye) - 1, 0, bins - 1)
    group = np.full((bins, bins), -1)
    group[ix, iy] = g
    alpha = column == "alpha"
    fig = go.Figure(go.Heatmap(z=mean.T, x=0.5 * (xe[1:] + xe[:-1]), y=0.5 * (ye[1:] + ye[:-1]), customdata=group.T,
                               colorscale="RdBu_r" if alpha else "Viridis", zmin=0.0 if alpha else None,
                               zmax=2.2 if alpha else None, colorbar=dict(title=name),
                               hovertemplate="J₁/J₂ = %{x:.3f}<br>ψ₁ = %{y:.3f}<br>" + name +
                                             " = %{z:.3g}<br>group %{customdata}<extra></extra>"))
    fig.update_layout(xaxis_title=label("J1_over_J2"), yaxis=_axis("psi1"), template=TEMPLATE,
                      title=f"E = {crossings.shell_energy.iloc[0]:.4g}: {crossings.group.nunique()} samples with crossings, "
                            f"{len(crossings)} crossings, coloured by {name}")
    return fig


def comparison_figure(pairs: pd.DataFrame, names: tuple[str, str] = ("a", "b"), column: str = "alpha",
                      run: str | None = None, agree: str | None = None) -> go.Figure:
    """``column`` of run b minus run a per group against E with its 95% half-width
    (engine.comparison.paired); groups that agree (its ``consistent`` column: widened intervals overlap,
    or |d| within the tie of an exponent, engine.comparison.tie_for) in blue, the others in red; ``agree``
    names the rule in the legend where the caller judged agreement otherwise.  With ``run`` (b's
    reference) each point carries (group, run) for a click to open the group."""
    if pairs.empty:
        return empty_figure("no groups in common")
    from engine.comparison import tie_for

    name = symbol(column).split()[-1] if column in LABELS else column
    fig = go.Figure()
    tie = tie_for(column)
    for ok, df in pairs.groupby("consistent"):
        fig.add_trace(go.Scattergl(
            x=df.energy, y=df.d_alpha, mode="markers", error_y=dict(type="data", array=df.d_err),
            marker=dict(color="#2166ac" if ok else "#b2182b", size=8),
            name=(f"agree ({agree})" if agree else "agree" + (f" (intervals overlap or |Δ{name}| ≤ {tie:g})" if tie
                                                               else " (intervals overlap)")) if ok else "differ",
            customdata=np.column_stack([df.group, np.full(len(df), run or ""), df.alpha_a, df.alpha_b]),
            hovertemplate=f"group %{{customdata[0]}}<br>E = %{{x:.5g}}<br>{name}: %{{customdata[2]:.4g}} → "
                          f"%{{customdata[3]:.4g}}<br>Δ{name} = %{{y:.3g}} ± %{{error_y.array:.3g}}<extra></extra>"))
    fig.add_hline(y=0, line_color="gray")
    unit = label(column)[len(symbol(column)):] if column in LABELS else ""
    fig.update_layout(xaxis_title=label("energy"), yaxis_title=f"Δ{name} = {name}({names[1]}) − {name}({names[0]}){unit}",
                      template=TEMPLATE)
    return fig


# ----------------------------------------------------------------------------- integration quality

def _worst_per_energy(df: pd.DataFrame, col: str, bins: int = 500) -> pd.DataFrame:
    """The group with the largest ``col`` in each of ``bins`` energy bins (a large run's worst case per energy)."""
    key = pd.cut(df.energy, bins)
    return df.loc[df.groupby(key, observed=True)[col].idxmax().dropna().astype(int)]


def _quality_traces(fig: go.Figure, quality: pd.DataFrame, col: str, what: str, symbol: str = "circle") -> None:
    """One marker trace of ``col`` per run (``scheme`` names its integrator, dt and precision); zeros,
    which a log axis cannot draw, counted in the legend; a large run as its worst group per energy."""
    for key, df in quality.groupby("scheme", sort=False):
        df = df.dropna(subset=[col]).sort_values("energy")
        zeros = int((df[col] <= 0).sum())
        df = df[df[col] > 0]
        name = f"{what}, {key}" + (f" ({zeros} groups at exactly 0 not drawn)" if zeros else "")
        if len(df) > MAX_POINTS:
            df, name = _worst_per_energy(df, col), name + " (the worst group per energy bin)"
        fig.add_trace(go.Scattergl(
            x=df.energy, y=df[col], mode="markers", name=name, marker=dict(size=6, symbol=symbol),
            customdata=np.column_stack([df.group, df.run, df.n, df.n_excluded, df.status_flags.replace("", "none")]),
            hovertemplate="group %{customdata[0]} of %{customdata[1]}<br>E = %{x:.5g}<br>" + what + " = %{y:.3g}<br>"
                          "%{customdata[2]} trajectories, %{customdata[3]} excluded (%{customdata[4]})<extra></extra>"))


def energy_error_figure(quality: pd.DataFrame) -> go.Figure:
    """The largest relative energy error max |E - E0| / E0 over each group's trajectories against E,
    one trace per run (engine.quality.per_group plus ``run`` and ``scheme``), on a log axis, with the
    threshold above which a trajectory is excluded (engine.results.ENERGY_LIMIT).  A symplectic
    integrator's error is bounded and set by dt (about omega dt / 2 for symplectic Euler), so the
    points compare time steps and integrators."""
    if quality.empty or "energy_error_rel_max" not in quality:
        return empty_figure("no trajectories table in the selected runs")
    fig = go.Figure()
    _quality_traces(fig, quality, "energy_error_rel_max", "max |E − E₀| / E₀")
    marked_hline(fig, ENERGY_LIMIT, f"excluded above {ENERGY_LIMIT:.0%}", log_y=True, line_dash="dash",
                 line_color="#b2182b")
    fig.update_layout(xaxis_title=label("energy"), yaxis_title="largest relative energy error in the group",
                      yaxis_type="log", template=TEMPLATE)
    return fig


def drift_figure(quality: pd.DataFrame) -> go.Figure:
    """The largest drift of the angular momentum |L - L0| (circles) and of the linear momentum |P - P0|
    (crosses) over each group's trajectories against E, log axis, with the exclusion threshold
    engine.results.MOMENTUM_LIMIT: both are conserved by the scheme, so what is left is round-off."""
    if quality.empty or "angular_momentum_max" not in quality:
        return empty_figure("no trajectories table in the selected runs")
    fig = go.Figure()
    _quality_traces(fig, quality, "angular_momentum_max", "max |L − L₀|")
    _quality_traces(fig, quality, "linear_momentum_max", "max |P − P₀|", symbol="x")
    marked_hline(fig, MOMENTUM_LIMIT, f"excluded above {MOMENTUM_LIMIT:g}", log_y=True, line_dash="dash",
                 line_color="#b2182b")
    fig.update_layout(xaxis_title=label("energy"), yaxis_title="largest drift in the group [model units]",
                      yaxis_type="log", template=TEMPLATE)
    return fig


def _radius_name(radius: float) -> str:
    return "plane" if not np.isfinite(radius) else f"R = {radius:g}"


def swim_alpha_figure(swim: pd.DataFrame, orientation: pd.DataFrame | None = None) -> go.Figure:
    """The swim's exponent against energy on spheres of several radii (engine.pooling rows with a
    ``radius`` column: alpha, its 95% interval widened by alpha_sys), solid; the orientation's alpha at the
    same radii (and the plane's, radius inf) dotted, on the same axis; 2 (ballistic), 1 (diffusive) and 0
    (no net swim) marked."""
    if swim.empty:
        return empty_figure("no swim on a sphere in the selected runs")
    fig = go.Figure()
    parts = [(swim, "swim", "solid", "circle")] + ([(orientation, "orientation", "dot", "x")]
                                                    if orientation is not None and not orientation.empty else [])
    for table, what, dash, marker in parts:
        for k, (radius, g) in enumerate(sorted(table.groupby("radius"), key=lambda kv: kv[0])):
            g = g.sort_values("energy")
            sys = g.alpha_sys.fillna(0).to_numpy()
            colour = LINE_COLOURS[k % len(LINE_COLOURS)] if np.isfinite(radius) else "black"
            fig.add_trace(go.Scatter(
                x=g.energy, y=g.alpha, mode="lines+markers", name=f"{what}, {_radius_name(radius)}",
                line=dict(dash=dash, color=colour), marker=dict(symbol=marker, color=colour),
                error_y=dict(type="data", symmetric=False, array=g.alpha_hi - g.alpha + sys,
                             arrayminus=g.alpha - g.alpha_lo + sys, color=colour, thickness=1),
                hovertemplate=f"{what}, {_radius_name(radius)}: E = %{{x:.3g}}, α = %{{y:.3g}}<extra></extra>"))
    for y in (2, 1, 0):
        fig.add_hline(y=y, line_dash="dash", line_color="lightgray")
    fig.update_layout(xaxis_title=label("energy"), yaxis_title="α (swim: solid; orientation: dotted)",
                      template=TEMPLATE)
    return fig


def swim_scaling_figure(swim: pd.DataFrame, stroke_energy: float, chaotic_from: float) -> go.Figure:
    """Log-log against L / R (rest length 2 over the radius): D_window of the swim at every energy from
    ``chaotic_from`` (left panel, with the slope-4 line of random strokes) and the rms displacement at the
    fit window's first lag at ``stroke_energy`` (right, with the slope-2 line of the first-order theory);
    95% bootstrap intervals over the states."""
    if swim.empty:
        return empty_figure("no swim on a sphere in the selected runs")
    fig = make_subplots(rows=1, cols=2, subplot_titles=(f"D_window, E ≥ {chaotic_from:g}",
                                                        f"rms stroke displacement, E = {stroke_energy:g}"))
    x_all = 2.0 / swim.radius.to_numpy(float)
    for k, (e, g) in enumerate(swim[swim.energy >= chaotic_from - 1e-9].groupby("energy")):
        g = g.sort_values("radius")
        colour = LINE_COLOURS[k % len(LINE_COLOURS)]
        fig.add_trace(go.Scatter(x=2.0 / g.radius, y=g.D_window, mode="markers+lines", name=f"E = {e:g}",
                                 marker=dict(color=colour), line=dict(color=colour),
                                 error_y=dict(type="data", symmetric=False, array=g.D_window_hi - g.D_window,
                                              arrayminus=g.D_window - g.D_window_lo)), row=1, col=1)
    stroke = swim[np.isclose(swim.energy, stroke_energy)].sort_values("radius")
    if not stroke.empty:
        rms, lo, hi = (np.sqrt(stroke[c].clip(lower=0)) for c in ("msd_first", "msd_first_lo", "msd_first_hi"))
        fig.add_trace(go.Scatter(x=2.0 / stroke.radius, y=rms, mode="markers+lines", name=f"strokes, E = {stroke_energy:g}",
                                 marker=dict(color="black"), line=dict(color="black"),
                                 error_y=dict(type="data", symmetric=False, array=hi - rms, arrayminus=rms - lo)),
                      row=1, col=2)
    x = np.geomspace(x_all.min(), x_all.max(), 10)
    chaotic = swim[swim.energy >= chaotic_from - 1e-9]
    for col, slope, table, value in ((1, 4, chaotic, "D_window"), (2, 2, stroke, "msd_first")):
        if table.empty:
            continue
        y0 = table[value].to_numpy(float) if value == "D_window" else np.sqrt(table[value].to_numpy(float))
        anchor = np.exp(np.mean(np.log(y0) - slope * np.log(2.0 / table.radius.to_numpy(float))))
        fig.add_trace(go.Scatter(x=x, y=anchor * x**slope, mode="lines", line=dict(dash="dash", color="gray"),
                                 name=f"slope {slope}"), row=1, col=col)
    fig.update_xaxes(type="log", title_text="L / R")
    fig.update_yaxes(type="log")
    fig.update_layout(template=TEMPLATE)
    return fig


def on_sphere(series: pd.DataFrame) -> bool:
    """Whether a kept series is of the spherical model (three components per mass)."""
    return series is not None and "z1" in series


def swimmer_path(series: pd.DataFrame, masses=(1.0, 1.0, 1.0)) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Times, the masses' positions (K, 3, 3) and the swimmer's position R n (K, 3) of one trajectory's
    series on the sphere (n the normalised centre of mass with weights ``masses``), and the radius, |x1|
    at the first point."""
    one = series.sort_values("time")
    x = one[list(SPHERE_POSITIONS)].to_numpy().reshape(-1, 3, 3)
    radius = float(np.linalg.norm(x[0, 0]))
    c = np.einsum("i,kij->kj", np.asarray(masses, float), x)
    return one.time.to_numpy(), x, radius * c / np.linalg.norm(c, axis=1, keepdims=True), radius


def swim_path_figure(series: pd.DataFrame, frames: int = 60, masses=(1.0, 1.0, 1.0)) -> go.Figure:
    """The swimmer's path on its sphere (3-D): R n(t) coloured by time on a translucent sphere, the start
    and the end marked and the triangle (masses and chords) drawn where it is; play animates the path
    growing with the triangle carried along it, in ``frames`` steps."""
    if not on_sphere(series) or series.empty:
        return empty_figure("no positions on a sphere stored with this series")
    t, x, path, radius = swimmer_path(series, masses)
    phi, chi = np.meshgrid(np.linspace(0, 2 * np.pi, 37), np.linspace(0, np.pi, 19))
    sphere = go.Surface(x=radius * np.sin(chi) * np.cos(phi), y=radius * np.sin(chi) * np.sin(phi),
                        z=radius * np.cos(chi), opacity=0.15, showscale=False,
                        colorscale=[[0, "lightgray"], [1, "lightgray"]], hoverinfo="skip", name="sphere")

    def traces(k):
        ring = np.vstack([x[k], x[k][:1]])
        return [go.Scatter3d(x=path[: k + 1, 0], y=path[: k + 1, 1], z=path[: k + 1, 2], mode="lines",
                             line=dict(width=4, color=t[: k + 1], colorscale="Viridis"), name="swimmer R n(t)"),
                go.Scatter3d(x=ring[:, 0], y=ring[:, 1], z=ring[:, 2], mode="lines+markers",
                             line=dict(color="#888", width=3), marker=dict(size=4, color=list(MASS_COLOURS) + [MASS_COLOURS[0]]),
                             name=f"triangle at t = {t[k]:.6g}")]

    marks = go.Scatter3d(x=path[[0, -1], 0], y=path[[0, -1], 1], z=path[[0, -1], 2], mode="markers+text",
                         text=["start", "end"], marker=dict(size=5, color=["black", "red"]), name="start, end")
    ks = np.unique(np.linspace(0, len(t) - 1, max(2, frames)).astype(int))
    fig = go.Figure(data=[sphere, marks, *traces(len(t) - 1)],
                    frames=[go.Frame(data=traces(k), traces=[2, 3], name=f"{t[k]:.6g}") for k in ks])
    step = dict(mode="immediate", frame=dict(duration=0, redraw=True), transition=dict(duration=0))
    fig.update_layout(
        scene=dict(xaxis_title="x", yaxis_title="y", zaxis_title="z", aspectmode="cube"), template=TEMPLATE,
        height=560, title=dict(text=f"the swimmer on the sphere of radius {radius:g}, t = 0 to {t[-1]:.6g}", x=0.5),
        updatemenus=[dict(type="buttons", direction="left", x=0.0, y=1.08, showactive=False, buttons=[
            dict(label="▶ play", method="animate", args=[None, dict(step, frame=dict(duration=80, redraw=True),
                                                                     fromcurrent=True)]),
            dict(label="❚❚ pause", method="animate", args=[[None], step])])],
        sliders=[dict(active=len(ks) - 1, currentvalue=dict(prefix="t = "), steps=[
            dict(label=f"{t[k]:.6g}", method="animate", args=[[f"{t[k]:.6g}"], step]) for k in ks])])
    return fig


def swim_displacement_figure(series: pd.DataFrame, masses=(1.0, 1.0, 1.0)) -> go.Figure:
    """The swimmer's arc-length distance from its start, R psi(n(0), n(t)), against time (log-log: a
    quiver stays flat, a random walk rises as t^(1/2), a steady swim as t)."""
    if not on_sphere(series) or series.empty:
        return empty_figure("no positions on a sphere stored with this series")
    t, _, path, radius = swimmer_path(series, masses)
    n = path / radius
    arc = radius * np.arctan2(np.linalg.norm(np.cross(n[0], n), axis=1), n @ n[0])
    fig = go.Figure(go.Scatter(x=t, y=arc, mode="lines", name="arc from the start"))
    fig.add_hline(y=np.pi * radius, line_dash="dash", line_color="lightgray",
                  annotation_text="π R: the antipode", annotation_position="bottom right")
    fig.update_layout(xaxis_type="log", yaxis_type="log", xaxis_title="t", yaxis_title="arc from the start, R ψ",
                      template=TEMPLATE, height=520)
    return fig


def swim_msd_figure(curves: pd.DataFrame, radius: float | None = None) -> go.Figure:
    """<s^2>(t) of the swim, one curve per energy (``curves``: energy, lag, msd, the mean over the
    states), log-log, with the saturation R^2 (pi^2 - 4) / 2 of a swimmer spread over the sphere."""
    if curves is None or curves.empty:
        return empty_figure("no swim table in the selected runs")
    fig = go.Figure()
    for k, (e, g) in enumerate(curves.groupby("energy")):
        fig.add_trace(go.Scatter(x=g.lag, y=g.msd, mode="lines+markers", name=f"E = {e:g}",
                                 line=dict(color=LINE_COLOURS[k % len(LINE_COLOURS)])))
    if radius:
        fig.add_hline(y=radius**2 * (np.pi**2 - 4) / 2, line_dash="dash", line_color="gray",
                      annotation_text="saturation R²(π² − 4)/2")
    fig.update_layout(xaxis_type="log", yaxis_type="log", xaxis_title="lag t", yaxis_title="<s²>(t), swim",
                      template=TEMPLATE)
    return fig
