"""Runs: the catalogue with live status and progress; selecting rows sets what the other pages show."""
import dash
from dash import Input, Output, State, callback, dash_table, html

from dashboard import state

dash.register_page(__name__, path="/", name="Runs", order=0)

COLUMNS = ["study", "run_id", "label", "status", "progress", "n_groups", "n_trajectories", "arch", "precision",
           "integrator", "wall_s", "size_mb", "tables", "error"]

layout = html.Div([
    html.H2("Runs"),
    html.P("Select one or more runs; the other pages plot the selection (default: the latest run with a summary)."),
    html.Div(id="runs-message"),
    dash_table.DataTable(id="runs-table", columns=[{"name": c, "id": c} for c in COLUMNS], data=[],
                         row_selectable="multi", selected_rows=[], sort_action="native", page_size=25,
                         style_cell={"fontFamily": "monospace", "fontSize": 13}),
    html.Div(id="runs-selection", style={"marginTop": "1em"}),
])


@callback(Output("runs-table", "data"), Output("runs-message", "children"), Input("poll", "n_intervals"))
def refresh(_):
    cat = state.data().catalogue()
    if cat.empty:
        return [], html.P(f"The store {state.data().store.root} is empty: run a study first "
                          "(threebody run studies/smoke.toml).", id="empty-store")
    cat = cat.assign(progress=(100 * cat.progress.astype(float)).round(1).astype(str) + "%",
                     size_mb=(cat.size_bytes / 1e6).round(2), wall_s=cat.wall_s.astype(float).round(1))
    damaged = cat[cat.status == "damaged"]
    note = (html.P(f"{len(damaged)} damaged run(s): their manifest cannot be read (the error column says why); "
                   "the rest of the store is unaffected.", id="damaged-runs") if len(damaged) else "")
    return cat[COLUMNS].fillna("").to_dict("records"), note


@callback(Output("selected-runs", "data"), Output("runs-selection", "children"), Input("runs-table", "selected_rows"),
          State("runs-table", "data"), prevent_initial_call=True)
def select(rows, data):
    refs = [f"{data[i]['study']}/{data[i]['run_id']}" for i in rows or [] if i < len(data)]
    return refs, ("selected: " + ", ".join(refs)) if refs else ""
