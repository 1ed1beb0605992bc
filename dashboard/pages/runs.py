"""Runs: the catalogue with live status and progress; selecting rows sets what the other pages show."""
import dash
from dash import Input, Output, State, callback, dash_table, html, no_update

from dashboard import state

dash.register_page(__name__, path="/", name="Runs", order=0)

COLUMNS = ["study", "run_id", "label", "description", "status", "progress", "started", "wall_s", "n_groups", "replicas",
           "n_trajectories", "dt", "duration", "integrator", "precision", "arch", "overrides", "size_mb", "tables", "error"]
NAMES = {"wall_s": "wall [s]", "size_mb": "size [MB]", "n_groups": "groups", "n_trajectories": "trajectories",
         "run_id": "run id", "duration": "T"}

layout = html.Div([
    html.H2("Runs"),
    html.P("Select one or more runs; the other pages plot the selection (default: the latest run with the table the "
           "page needs).  The selection is in the address (?runs=STUDY/RUN_ID,...), so a view can be bookmarked."),
    html.Div(id="runs-message"),
    dash_table.DataTable(id="runs-table", columns=[{"name": NAMES.get(c, c), "id": c} for c in COLUMNS], data=[],
                         row_selectable="multi", selected_rows=[], sort_action="native", page_size=25,
                         style_table={"overflowX": "auto"}, tooltip_duration=None,
                         style_cell={"fontFamily": "monospace", "fontSize": 13, "maxWidth": "22em",
                                     "overflow": "hidden", "textOverflow": "ellipsis"}),
    html.Div(id="runs-selection", style={"marginTop": "1em"}),
])


def described(description, overrides) -> str | None:
    """A run's description as it was run: the study file's text, then the ``--set`` overrides that changed
    it (a study that says "60 x 60 cells" run with a 30 x 30 grid says so)."""
    description = description if isinstance(description, str) else ""
    if not isinstance(overrides, str) or not overrides:
        return description or None
    return f"{description} [run with --set {overrides.replace('; ', ' --set ')}]".strip()


@callback(Output("runs-table", "data"), Output("runs-message", "children"), Output("runs-table", "selected_rows"),
          Output("runs-table", "tooltip_data"), Input("poll", "n_intervals"), Input("selected-runs", "data"),
          State("runs-table", "selected_rows"))
def refresh(_, refs, ticked):
    cat = state.data().catalogue()
    if cat.empty:
        return [], html.P(f"The store {state.data().store.root} is empty: run a study first "
                          "(threebody run studies/smoke.toml).", id="empty-store"), [], []
    cat = cat.sort_values("run_id", ascending=False, kind="stable").reset_index(drop=True)  # the newest first
    cat = cat.assign(description=[described(d, o) for d, o in zip(cat.description, cat.overrides)],
                     progress=(100 * cat.progress.astype(float)).round(1).astype(str) + "%",
                     size_mb=(cat.size_bytes / 1e6).round(2), wall_s=cat.wall_s.astype(float).round(1))
    damaged = cat[cat.status == "damaged"]
    note = (html.P(f"{len(damaged)} damaged run(s): their manifest cannot be read (the error column says why); "
                   "the rest of the store is unaffected.", id="damaged-runs") if len(damaged) else "")
    refs = set(refs or [])
    rows = [i for i, (s, r) in enumerate(zip(cat.study, cat.run_id)) if f"{s}/{r}" in refs]
    tips = [{c: str(row[c]) for c in ("description", "overrides", "tables", "error") if isinstance(row[c], str)}
            for _, row in cat.iterrows()]
    return cat[COLUMNS].fillna("").to_dict("records"), note, rows if rows != sorted(ticked or []) else no_update, tips


@callback(Output("selected-runs", "data"), Output("runs-selection", "children"), Input("runs-table", "selected_rows"),
          State("runs-table", "data"), State("selected-runs", "data"), prevent_initial_call=True)
def select(rows, data, current):
    refs = [f"{data[i]['study']}/{data[i]['run_id']}" for i in sorted(rows or []) if i < len(data)]
    if not data:
        return no_update, ""
    return (refs if refs != (current or []) else no_update), ("selected: " + ", ".join(refs)) if refs else ""
