"""Phase map: a heatmap of alpha (or its window systematic, K_alpha, D, nu, Lyapunov) over a run's 2-D grid
of initial conditions.  A box (the toolbar's box select) queues the boxed region at a finer resolution
(engine.explore.refined_map, run by the worker; dashboard.refine); its progress is listed and, once
done, its cells are drawn over the coarse ones."""
import dash
from dash import Input, Output, State, callback, dcc, html
from dash.exceptions import PreventUpdate

from dashboard import components, figures, refine, state
from dashboard.data import StoreError

dash.register_page(__name__, path="/phase-map", name="Phase map", order=3)

STANDARD = {"group", "energy", "n_trajectories", "n_excluded", "amplitude_1", "amplitude_2", "amplitude_3",
            "phase_1", "phase_2", "phase_3", "shell_sample", "amplitude_scale", "branch", "branch_changed", "w3_0",
            "diffusive", "rms_turn"}
VALUES = ["alpha", "alpha_sys", "K_alpha", "D", "nu", "lyapunov", "alpha_geometric", "D_geometric", "drift_rate"]
"""What a map can show: the fits of theta1, and of its geometric part theta_g in a run at L != 0
(engine.observables.rotation; an (E, L) grid maps where the regimes move), and the drift rate L <1/I>."""

layout = html.Div([
    html.H2("Phase map"),
    html.Div([dcc.Dropdown(id="pm-x", placeholder="x axis", style={"width": "14em"}),
              dcc.Dropdown(id="pm-y", placeholder="y axis", style={"width": "14em"}),
              dcc.Dropdown(id="pm-value", options=[{"label": figures.symbol(v), "value": v} for v in VALUES],
                           value="alpha", clearable=False, style={"width": "16em"}),
              components.csv_button("pm")], className="controls"),
    *refine.controls("pm"),
    html.Div(id="pm-message"),
    components.graph("pm-graph", "phase_map"),
    dcc.Location(id="pm-location", refresh=True),
])


def _summary(refs, columns=None):
    """The first selected run's summary (only ``columns``, those it has), and its reference."""
    refs = state.selected(refs)
    if not refs:
        return None, None
    if columns is not None:
        have = state.data().columns(refs[0], "summary")
        columns = [c for c in columns if c in have]
    return state.data().table(refs[0], "summary", columns), refs[0]


def _candidates(names) -> list[str]:
    """Summary columns that can be a map axis: grid parameters, not statistics."""
    return [c for c in names if (c == "energy_target" or c not in STANDARD)
            and not c.startswith(("alpha", "D", "K_alpha", "nu", "n_bouts", "zeta", "lyapunov", "rotation_rate", "drift_rate",
                                   "eb_", "ta_ea_ratio"))]


@callback(Output("pm-x", "options"), Output("pm-y", "options"), Output("pm-x", "value"), Output("pm-y", "value"),
          Input("selected-runs", "data"))
def axes(refs):
    try:
        refs = state.selected(refs)
        names = state.data().columns(refs[0], "summary") if refs else []
        summary, _ = _summary(refs, _candidates(names))
    except StoreError:
        return [], [], None, None
    if summary is None:
        return [], [], None, None
    cols = [c for c in summary.columns if summary[c].dtype.kind == "f" and summary[c].nunique() > 1]
    x = cols[0] if cols else None
    y = cols[1] if len(cols) > 1 else None
    return cols, cols, x, y


@callback(Output("pm-graph", "figure"), Output("pm-message", "children"), Input("pm-x", "value"),
          Input("pm-y", "value"), Input("pm-value", "value"), Input("selected-runs", "data"), Input("brushed-groups", "data"),
          Input("pm-refinements", "data"), Input("poll", "n_intervals"), components.watch_drawn("pm-graph"))
def update(x, y, value, refs, brush, refinements, _, drawn=None):
    if state.unchanged_on_poll(refs, drawn):
        raise PreventUpdate
    try:
        summary, ref = _summary(refs, ["group", x, y, value] if x and y else None)
    except StoreError as e:
        return figures.empty_figure(str(e)), str(e)
    if summary is None:
        return figures.empty_figure("no summary table in the selected run"), ""
    if not x or not y:
        return figures.phase_map_figure(summary, "", "", value), \
            f"{ref}: the run has no 2-D grid of initial conditions (see docs/study-format.md, [[initial.grid]])."
    if x == y:
        msg = f"choose two different axes (both are {x})"
        return figures.empty_figure(msg), msg
    ringed = state.brushed_mask(summary, brush, ref)
    finer = refine.finer(refinements, x, y, value)
    return state.hold(figures.phase_map_figure(summary, x, y, value, ringed, finer), [ref], x, y, value), \
        f"{ref}: click a cell to open its group's MSD and bouts" + \
        (f"; {len(finer)} finer region(s) drawn over it" if finer else "") + \
        ("; D, K_α and λ are drawn on a log₁₀ colour scale" if value in figures.LOG_COLOURS else "") + \
        (f"; {int(ringed.sum())} groups brushed on α(E) are ringed" if ringed.any() else "")


components.name_exports({"pm-graph": "phase_map"}, lambda refs: state.selected(refs)[:1], Input("selected-runs", "data"))
components.csv_download("pm", lambda refs, x, y, value: (
    _summary(refs, ["group", "energy", x, y, value] if x and y else None)[0],
    components.export_name(f"phase_map_{value}", state.selected(refs)[:1])),
    State("selected-runs", "data"), State("pm-x", "value"), State("pm-y", "value"), State("pm-value", "value"))


@callback(Output("pm-location", "href"), Input("pm-graph", "clickData"), State("selected-runs", "data"),
          prevent_initial_call=True)
def open_group(click, refs):
    """A click on a cell opens the MSD and bouts of its (first) group; that page links to its trajectory."""
    if not click or "customdata" not in click["points"][0] or int(click["points"][0]["customdata"]) < 0:
        raise PreventUpdate
    refs = state.selected(refs)
    return f"/group?run={refs[0]}&group={int(click['points'][0]['customdata'])}"


refine.register("pm", Input("selected-runs", "data"), lambda refs: (state.selected(refs) or [None])[0])


@callback(Output("pm-refine-message", "children"), Input("pm-graph", "selectedData"), State("pm-x", "value"),
          State("pm-y", "value"), State("pm-resolution", "value"), State("selected-runs", "data"),
          prevent_initial_call=True)
def refine_box(selection, x, y, num, refs):
    """A box on the map queues its region at ``num`` x ``num`` points (the run's own study otherwise)."""
    box = (selection or {}).get("range")
    refs = state.selected(refs)
    if not box or not x or not y or not refs:
        raise PreventUpdate
    return refine.queue("pm", refs[0], x, y, box, num)
