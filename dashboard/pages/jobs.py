"""Jobs: the requests to compute made from the dashboard (engine.requests), their progress and their
runs, a cancel button, and a box to submit a study as a request.  The worker beside the dashboard
(``threebody dashboard`` starts one; engine.service) runs them one at a time; each becomes an ordinary
stored run with the request's label."""
import dash
from dash import Input, Output, State, callback, dash_table, dcc, html
from dash.exceptions import PreventUpdate

from dashboard import state
from engine import requests
from engine.errors import StoreError
from engine.study import StudyError

dash.register_page(__name__, path="/jobs", name="Jobs", order=9)

COLUMNS = ("id", "label", "origin", "state", "progress", "submitted", "finished", "run", "message")
EXAMPLE = """[study]
name = "explore"
description = "one orbit at E = 0.6"

[initial]
family = "normal_modes"
amplitudes = [1.3, 1.3, 1.3]
phases = [0.0, 0.3927, 0.0]
energy = [0.6]
replicas = 2

[integrate]
duration = 2000.0

[observe.msd]
segment = 200.0
"""


layout = html.Div([
    html.H2("Jobs"),
    dcc.Markdown("Requests to compute, made from this page (or `threebody submit`), run one at a time by the worker "
                 "beside the dashboard (`threebody serve`, which `threebody dashboard` starts).  Each is an ordinary "
                 f"study, checked like a study file; at most {requests.MAX_PENDING} queued or running, and "
                 f"{requests.MAX_TRIANGLE_STEPS:.0e} triangle-steps each.  A cancelled run stops after its current "
                 "slice and is saved (`interrupted`, resumable with `threebody run --resume`).".replace("e+", "e")),
    dash_table.DataTable(id="jobs-table", columns=[{"name": c, "id": c} for c in COLUMNS], data=[],
                         row_selectable="single", page_size=15, style_table={"overflowX": "auto"},
                         style_cell={"fontFamily": "monospace", "fontSize": 13, "textAlign": "left",
                                     "whiteSpace": "normal", "maxWidth": "30em"}),
    html.Div([html.Button("Cancel the selected request", id="jobs-cancel", n_clicks=0)], className="controls"),
    html.Div(id="jobs-message"),
    html.H3("Submit a study"),
    dcc.Textarea(id="jobs-study", value=EXAMPLE, style={"width": "100%", "height": "18em", "fontFamily": "monospace"}),
    html.Div([dcc.Input(id="jobs-label", placeholder="label (default: the study name)", style={"width": "30em"}),
              html.Button("Submit", id="jobs-submit", n_clicks=0)], className="controls"),
    html.Div(id="jobs-submitted"),
])


def _rows() -> list[dict]:
    data = state.data()
    rows = []
    for r in reversed(requests.all_requests(data.store.root)):
        progress = ""
        if r.run:
            try:
                progress = f"{100 * data.manifest(r.run).progress:.0f}%"
            except (StoreError, ValueError):
                progress = "?"
        rows.append({"id": r.id, "label": r.label, "origin": r.origin, "state": r.state, "progress": progress,
                     "submitted": r.submitted, "finished": r.finished or "", "run": r.run or "", "message": r.message or ""})
    return rows


@callback(Output("jobs-table", "data"), Output("jobs-table", "selected_rows"), Input("poll", "n_intervals"),
          Input("jobs-submitted", "children"), Input("jobs-message", "children"), State("jobs-table", "selected_row_ids"))
def refresh(*args):
    """The requests, newest first; the selection follows its request (by id) as new rows push it down."""
    rows, chosen = _rows(), set(args[-1] or ())
    return rows, [i for i, row in enumerate(rows) if row["id"] in chosen]


@callback(Output("jobs-message", "children"), Input("jobs-cancel", "n_clicks"), State("jobs-table", "selected_row_ids"),
          prevent_initial_call=True)
def cancel(_, selected):
    """Cancels the request selected by its id (the rows' ``id``), not by its position: the table
    refreshes while the user chooses, and a new request shifts the rows."""
    if not selected:
        return "Select a request first (the round button of its row)."
    request_id = selected[0]
    try:
        r = requests.cancel(state.data().store.root, request_id)
    except StoreError as e:
        return str(e)
    return html.Span(f"request {request_id}: " + ("cancelled" if r.state == "cancelled" else
                                                  "asked to stop (the worker stops it after the current slice)"
                                                  if r.state == "running" else f"already {r.state}"),
                     id="jobs-cancelled")


@callback(Output("jobs-submitted", "children"), Input("jobs-submit", "n_clicks"), State("jobs-study", "value"),
          State("jobs-label", "value"), prevent_initial_call=True)
def submit(n, text, label):
    if not n:
        raise PreventUpdate
    try:
        r = requests.submit(state.data().store.root, text or "", label=(label or "").strip(), origin="dashboard: jobs page")
    except (StudyError, StoreError) as e:
        return html.Span(f"refused: {e}", id="jobs-refused", style={"color": "#b2182b"})
    return html.Span(f"queued as request {r.id} ({r.triangle_steps:.3g} triangle-steps)", id="jobs-queued")
