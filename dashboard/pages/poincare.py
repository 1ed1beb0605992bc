"""Poincare sections (J1/J2, psi1): the density image of one energy with a few trajectories highlighted,
and the SI's figure: one small panel per energy, side by side."""
import dash
import numpy as np
from dash import Input, Output, State, callback, dcc, html

from dashboard import components, figures, state
from dashboard.data import StoreError

dash.register_page(__name__, path="/poincare", name="Poincare sections", order=4)

COLUMNS = ("trajectory", "energy", "J1_over_J2", "psi1")
"""The columns the page needs: large section tables are read only in part."""

layout = html.Div([
    html.H2("Poincare sections"),
    html.Div([dcc.Dropdown(id="pc-energy", placeholder="energy", style={"width": "14em"}),
              components.csv_button("pc", "Download this energy's crossings (CSV)")], className="controls"),
    html.Div(id="pc-message"),
    components.graph("pc-graph", "poincare"),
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


@callback(Output("pc-graph", "figure"), Input("pc-energy", "value"), Input("pc-graph", "relayoutData"),
          Input("selected-runs", "data"))
def update(energy, relayout, refs):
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
    return state.hold(figures.poincare_figure(pts, few, x_range=xr, y_range=yr), _refs(refs), energy)


components.name_exports({"pc-graph": "poincare", "pc-panels": "poincare_panels"}, _refs, Input("selected-runs", "data"))
components.csv_download("pc", lambda refs, energy: (
    None if energy is None else _at(_points(refs), energy), components.export_name(f"poincare_E{energy:g}" if energy
                                                                                    is not None else "poincare", _refs(refs))),
    State("selected-runs", "data"), State("pc-energy", "value"))
