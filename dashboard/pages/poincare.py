"""Poincare sections (J1/J2, psi1): the density image of one energy with a few trajectories highlighted,
and the SI's figure: one small panel per energy, side by side.  With "a click launches an orbit", a
click on the section queues the orbit through that point (engine.explore.section_orbit, run by the
worker, engine.service) and its crossings are drawn over the section once it is done, coloured by its
alpha on one scale (0 to 2), or by its Lyapunov exponent (log10 lambda, -3 to 0), and named by both; "clear the orbits" removes them from the view (their runs
stay in the store)."""
import dash
import numpy as np
import plotly.graph_objects as go
from dash import Input, Output, State, callback, dcc, html
from dash.exceptions import PreventUpdate

from dashboard import components, figures, state
from dashboard.data import StoreError
from engine import explore, requests
from engine.study import StudyError

dash.register_page(__name__, path="/poincare", name="Poincare sections", order=4)

COLUMNS = ("trajectory", "energy", "J1_over_J2", "psi1")
"""The columns the page needs: large section tables are read only in part."""

layout = html.Div([
    html.H2("Poincare sections"),
    html.Div([dcc.Dropdown(id="pc-energy", placeholder="energy", style={"width": "14em"}),
              components.csv_button("pc", "Download this energy's crossings (CSV)")], className="controls"),
    html.Div(id="pc-message"),
    html.Div([dcc.Checklist(id="pc-launch", options=[{"label": " a click on the section launches an orbit", "value": "on"}],
                            value=[], inline=True),
              html.Span("integrated for T =", style={"marginLeft": "1.5em"}),
              html.Div(dcc.Slider(id="pc-duration", min=0, max=len(explore.DURATIONS) - 1, step=1, value=2,
                                  marks={i: f"{d:g}" for i, d in enumerate(explore.DURATIONS)}, allow_direct_input=False),
                       style={"width": "22em", "display": "inline-block", "verticalAlign": "middle"}),
              html.Button("clear the orbits", id="pc-clear", n_clicks=0),
              html.Span("colour them by", style={"marginLeft": "1.5em"}),
              dcc.RadioItems(id="pc-orbit-colour", options=[{"label": " α", "value": "alpha"},
                                                            {"label": " λ", "value": "lyapunov"}],
                             value="alpha", inline=True)], className="controls"),
    html.Div(id="pc-launched"),
    dcc.Store(id="pc-orbits", data=[]),
    dcc.Store(id="pc-cleared", data="", storage_type="session"),
    components.graph("pc-graph", "poincare"),
    html.Ul(id="pc-seeds"),
    html.H3("All energies (the SI's Poincare figure)"),
    components.graph("pc-panels", "poincare_panels"),
])


def _refs(refs):
    return state.selected(refs, "poincare")


def _points(refs):
    return state.data().tables(_refs(refs), "poincare", COLUMNS)


@callback(Output("pc-energy", "options"), Output("pc-energy", "value"), Output("pc-message", "children"),
          Output("pc-panels", "figure"), Input("selected-runs", "data"))
def energies(refs):
    try:
        points = _points(refs)
    except StoreError as e:
        return [], None, str(e), figures.empty_figure(str(e))
    if points.empty:
        msg = "No Poincare table in the selected runs (a sections study writes poincare.parquet)."
        return [], None, msg, figures.empty_figure(msg)
    values = sorted(points.energy.round(6).unique())
    return ([{"label": f"E = {e:g}", "value": e} for e in values], values[0], "",
            state.hold(figures.poincare_panels_figure(points), _refs(refs)))


def _at(points, energy):
    return points[np.isclose(points.energy, energy)]


def _explored(energy, cleared: str) -> list[dict]:
    """The orbits launched from this page at ``energy`` since the last clear: request id, state, run."""
    if energy is None:
        return []
    out = []
    for r in requests.all_requests(state.data().store.root):
        if r.origin == explore.SECTION_ORIGIN and r.id > (cleared or "") and np.isclose(r.extra.get("energy", np.nan), energy):
            out.append({"id": r.id, "state": r.state, "run": r.run, "label": r.label, "message": r.message})
    return out


@callback(Output("pc-orbits", "data"), Input("poll", "n_intervals"), Input("pc-energy", "value"),
          Input("pc-launched", "children"), Input("pc-cleared", "data"), State("pc-orbits", "data"))
def orbits(_, energy, __, cleared, known):
    """The explored orbits, changed only when one is added or changes state (so polls do not redraw)."""
    now = _explored(energy, cleared)
    if now == known:
        raise PreventUpdate
    return now


@callback(Output("pc-launched", "children"), Input("pc-graph", "clickData"), State("pc-launch", "value"),
          State("pc-energy", "value"), State("pc-duration", "value"), prevent_initial_call=True)
def launch(click, mode, energy, duration_index):
    if not click or "on" not in (mode or []) or energy is None:
        raise PreventUpdate
    point = click["points"][0]
    text, label = explore.section_orbit(energy, point["x"], point["y"], explore.DURATIONS[int(duration_index)])
    try:
        r = requests.submit(state.data().store.root, text, label=label, origin=explore.SECTION_ORIGIN,
                            extra={"energy": float(energy)})
    except (StudyError, StoreError) as e:
        return html.Span(f"not launched: {e}", id="pc-refused", style={"color": "#b2182b"})
    return html.Span(f"{label}: queued as request {r.id} (the Jobs page lists it)", id="pc-queued")


@callback(Output("pc-cleared", "data"), Input("pc-clear", "n_clicks"), prevent_initial_call=True)
def clear(_):
    return max((r.id for r in requests.all_requests(state.data().store.root)), default="")


@callback(Output("pc-seeds", "children"), Input("pc-orbits", "data"))
def seeds(orbits):
    return [html.Li([dcc.Link(o["label"], href=f"/group?run={o['run']}&group=0") if o["run"] and o["state"] == "done"
                     else o["label"], f" ({o['state']}{': ' + o['message'] if o['message'] else ''})"])
            for o in orbits]


def _orbit_points(orbits) -> list[tuple[str, dict, object]]:
    """(name, {"alpha": .., "lyapunov": ..}, crossings) of every explored orbit that is done, named by its
    alpha and lambda."""
    data, out = state.data(), []
    for o in orbits:
        if o["state"] != "done" or not o["run"]:
            continue
        pts = data.table(o["run"], "poincare", COLUMNS)
        summary = data.table(o["run"], "summary")
        if pts is None or pts.empty:
            continue
        row = summary.iloc[0] if summary is not None and len(summary) else {}
        alpha, lam = row.get("alpha", np.nan), row.get("lyapunov", np.nan)
        out.append((f"{o['label'].split(', E =')[0]}: α = {alpha:.2f}, λ = {lam:.2g}", {"alpha": alpha, "lyapunov": lam},
                    pts))
    return out


ORBIT_COLOURS = "Plasma"
"""Explored orbits are coloured on one scale for all: alpha from 0 (no rotation) to 2 (ballistic), or
log10 lambda over ORBIT_LOG_LAMBDA."""
ORBIT_LOG_LAMBDA = (-3.0, 0.0)
"""log10 lambda from a regular orbit's ln(T)/T floor at the slider's T (1e-3 at T = 1e4) to 1."""


def _orbit_trace(name: str, values: dict, crossings, first: bool, by: str = "alpha") -> go.Scattergl:
    """One explored orbit's crossings, coloured by its alpha or its lambda (``by``; grey where it has
    none); the first carries the colour bar."""
    value = values.get(by, np.nan)
    marker = dict(size=4, color="#888888")
    if np.isfinite(value) and (by == "alpha" or value > 0):
        shown, (low, high), title = ((value, (0.0, 2.0), "α of the orbits") if by == "alpha" else
                                     (np.log10(value), ORBIT_LOG_LAMBDA, "log₁₀ λ of the orbits"))
        marker = dict(size=4, color=np.full(len(crossings), shown), cmin=low, cmax=high, colorscale=ORBIT_COLOURS,
                      showscale=first, colorbar=dict(title=dict(text=title, side="right"), x=1.16))
    return go.Scattergl(x=crossings.J1_over_J2, y=crossings.psi1, mode="markers", marker=marker, name=name)


@callback(Output("pc-graph", "figure"), Input("pc-energy", "value"), Input("pc-graph", "relayoutData"),
          Input("selected-runs", "data"), Input("pc-orbits", "data"), Input("pc-orbit-colour", "value"))
def update(energy, relayout, refs, orbits, colour_by):
    try:
        points = _points(refs)
    except StoreError as e:
        return figures.empty_figure(str(e))
    if points.empty or energy is None:
        return figures.empty_figure("no Poincare section in the selected runs")
    pts = _at(points, energy)
    xr, yr = (0.0, 1.0), (0.0, 2 * np.pi)
    if relayout and "xaxis.range[0]" in relayout:  # recompute the density on zoom
        xr = (relayout["xaxis.range[0]"], relayout["xaxis.range[1]"])
        yr = (relayout.get("yaxis.range[0]", 0.0), relayout.get("yaxis.range[1]", 2 * np.pi))
    few = pts[pts.trajectory.isin(pts.trajectory.unique()[:3])]
    fig = figures.poincare_figure(pts, few, x_range=xr, y_range=yr)
    for k, (name, values, crossings) in enumerate(_orbit_points(orbits or [])):
        fig.add_trace(_orbit_trace(name, values, crossings, first=k == 0, by=colour_by or "alpha"))
    return state.hold(fig, _refs(refs), energy)


components.name_exports({"pc-graph": "poincare", "pc-panels": "poincare_panels"}, _refs, Input("selected-runs", "data"))
components.csv_download("pc", lambda refs, energy: (
    None if energy is None else _at(_points(refs), energy), components.export_name(f"poincare_E{energy:g}" if energy
                                                                                    is not None else "poincare", _refs(refs))),
    State("selected-runs", "data"), State("pc-energy", "value"))
