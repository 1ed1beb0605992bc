"""Poincare sections (J1/J2, psi1): density image of all points, a few trajectories highlighted."""
import dash
import numpy as np
from dash import Input, Output, callback, dcc, html

from dashboard import figures, state
from dashboard.data import StoreError

dash.register_page(__name__, path="/poincare", name="Poincare sections", order=4)

COLUMNS = ("trajectory", "energy", "J1_over_J2", "psi1")
"""The columns the page needs: large section tables are read only in part."""

layout = html.Div([
    html.H2("Poincare sections"),
    dcc.Dropdown(id="pc-energy", placeholder="energy", style={"width": "14em"}),
    html.Div(id="pc-message"),
    dcc.Graph(id="pc-graph"),
])


@callback(Output("pc-energy", "options"), Output("pc-energy", "value"), Output("pc-message", "children"),
          Input("selected-runs", "data"))
def energies(refs):
    try:
        points = state.data().tables(state.selected(refs, "poincare"), "poincare", COLUMNS)
    except StoreError as e:
        return [], None, str(e)
    if points.empty:
        return [], None, "No Poincare table in the selected runs (a sections study writes poincare.parquet)."
    values = sorted(points.energy.round(6).unique())
    return [{"label": f"{e:g}", "value": e} for e in values], values[0], ""


@callback(Output("pc-graph", "figure"), Input("pc-energy", "value"), Input("pc-graph", "relayoutData"),
          Input("selected-runs", "data"))
def update(energy, relayout, refs):
    try:
        points = state.data().tables(state.selected(refs, "poincare"), "poincare", COLUMNS)
    except StoreError as e:
        return figures.empty_figure(str(e))
    if points.empty or energy is None:
        return figures.empty_figure("no Poincare section in the selected runs")
    pts = points[np.isclose(points.energy, energy)]
    xr, yr = (0.0, 1.0), (0.0, 2 * np.pi)
    if relayout and "xaxis.range[0]" in relayout:  # recompute the density on zoom
        xr = (relayout["xaxis.range[0]"], relayout["xaxis.range[1]"])
        yr = (relayout.get("yaxis.range[0]", 0.0), relayout.get("yaxis.range[1]", 2 * np.pi))
    few = pts[pts.trajectory.isin(pts.trajectory.unique()[:3])]
    return state.hold(figures.poincare_figure(pts, few, x_range=xr, y_range=yr), state.selected(refs, "poincare"), energy)
