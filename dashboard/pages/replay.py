"""Replay of one stored orbit (engine.orbit_replay): the request's state while the worker runs it, then
the replay beside the stored trajectory -- every column of its trajectories row, stored and replayed,
marked where they are the same to the bit -- and the replayed orbit itself: theta1(t), the triangle
moving in the lab frame (play / pause, a time slider, the window chosen here), its Poincare crossings and
its MSD.  ``/replay?request=ID``; the group page's "replay this orbit" opens it."""
import dash
import numpy as np
from dash import Input, Output, State, callback, dcc, html
from dash.exceptions import PreventUpdate

from dashboard import components, figures, state
from dashboard.data import StoreError
from dashboard.figures import decimate
from engine import orbit_replay, requests
from engine.results import CROSSING_COLUMNS

dash.register_page(__name__, path="/replay", name="Replay", order=11)

SPANS = (20.0, 200.0, 2000.0, 20000.0)
"""Time spans of the animation offered (its frames are ANIMATION_FRAMES points spread over the span)."""


def layout(request=None, **_):
    return html.Div([
        html.H2("Replay of one orbit"),
        dcc.Store(id="rp-url", data={"request": request}),
        dcc.Store(id="rp-done"),
        html.Div(id="rp-status"),
        html.Div(id="rp-comparison"),
        components.graph("rp-theta", "replay_theta"),
        html.Div([html.Label("animate"), dcc.Dropdown(id="rp-span", options=[{"label": f"{s:g} time units",
                                                                             "value": s} for s in SPANS],
                                                       value=SPANS[1], clearable=False, style={"width": "12em"}),
                  html.Label("from t ="), dcc.Input(id="rp-start", type="number", value=0, min=0, debounce=True)],
                 className="controls"),
        components.graph("rp-triangle", "replay_triangle"),
        html.Div([components.graph("rp-crossings", "replay_crossings", flex=1),
                  components.graph("rp-msd", "replay_msd", flex=1)], style={"display": "flex"}),
    ])


@callback(Output("rp-status", "children"), Output("rp-done", "data"), Input("poll", "n_intervals"),
          Input("rp-url", "data"), State("rp-done", "data"))
def status(_, url, done):
    """The request's state; ``rp-done`` (the replay run and where it came from) once, when it is done."""
    request_id = (url or {}).get("request")
    if not request_id:
        return "open this page from a group's \"replay this orbit\" (or give ?request=ID)", dash.no_update
    try:
        r = requests.read(state.data().store.root, request_id)
    except StoreError as e:
        return f"refused: {e}", dash.no_update
    text = [f"{r.label}: {r.state}", f" ({r.message})" if r.message else ""]
    if r.state != "done":
        return html.Span(text, id="rp-pending"), dash.no_update
    found = {"run": r.run, **r.extra}
    source = r.extra.get("source")
    links = [" - ", dcc.Link("the stored group", href=f"/group?run={source}&group={r.extra.get('group')}"), ", ",
             dcc.Link("the replay's series", href=f"/trajectory?run={r.run}")]
    if done == found:
        raise PreventUpdate
    return html.Span([*text, f": run {r.run}", *links], id="rp-finished"), found


CROSSING_VALUES = list(CROSSING_COLUMNS[1:])
"""What a crossing records but its trajectory's index (which differs between the runs)."""


def crossings_text(stored, again, done) -> str:
    """Whether the replay crosses the section where the stored trajectory did, every number to the bit."""
    if stored is None or again is None:
        return ""
    mine = stored[stored.replica == done["replica"]]
    same = len(mine) == len(again) and np.array_equal(mine[CROSSING_VALUES].to_numpy(), again[CROSSING_VALUES].to_numpy())
    return (f"; its {len(again)} Poincare crossings are " + ("the same to the bit" if same else
            f"not the same ({len(mine)} stored)"))


def comparison_table(table) -> html.Table:
    """The stored row against the replay's, one line per column, the same-to-the-bit ones ticked."""
    def cell(x):
        return f"{x:.17g}" if isinstance(x, (float, np.floating)) else str(x)

    head = html.Tr([html.Th(c) for c in ("column", "stored", "replayed", "same to the bit", "replayed - stored")])
    rows = [html.Tr([html.Td(r.column), html.Td(cell(r.stored)), html.Td(cell(r.replayed)),
                     html.Td("✓" if r.same else "✗", className="same" if r.same else "differs"),
                     html.Td("" if r.same else f"{r.difference:.3g}")]) for r in table.itertuples()]
    return html.Table([head, *rows], id="rp-table", className="settings-diff")


@callback(Output("rp-comparison", "children"), Output("rp-theta", "figure"), Output("rp-crossings", "figure"),
          Output("rp-msd", "figure"), Input("rp-done", "data"))
def replayed(done):
    if not done:
        wait = figures.empty_figure("the replay has not finished")
        return "", wait, wait, wait
    try:
        data = state.data()
        stored = data.group_rows(done["source"], "trajectories", done["group"])
        stored = stored[stored.replica == done["replica"]].iloc[0]
        again = data.table(done["run"], "trajectories").iloc[0]
        series = data.table(done["run"], "series")
        crossings = data.table(done["run"], "poincare")
        stored_crossings = data.group_rows(done["source"], "poincare", done["group"]) if crossings is not None else None
        msd = data.group_rows(done["run"], "msd", 0)
        window = data.fit_window(done["run"])
    except (StoreError, KeyError, IndexError) as e:
        msg = figures.empty_figure(f"refused: {e}")
        return f"refused: {e}", msg, msg, msg
    table = orbit_replay.compare(stored, again)
    same = int(table.same.sum())
    summary = html.P(f"{same} of {len(table)} columns of trajectory (group {done['group']}, replica {done['replica']}) "
                     f"of {done['source']} are the same to the bit in the replay" +
                     ("" if same == len(table) else f"; {len(table) - same} differ") + crossings_text(stored_crossings, crossings, done),
                     id="rp-verdict")
    refs = [done["run"]]
    theta = figures.theta_figure(decimate(series)) if series is not None else figures.empty_figure("no series")
    cross = (figures.poincare_figure(crossings, highlight=crossings) if crossings is not None and len(crossings)
             else figures.empty_figure("no Poincare crossings: the run had no [observe.poincare]"))
    msd_fig = figures.msd_fit_figure(msd, data.table(done["run"], "summary").iloc[0], window)
    return ([summary, comparison_table(table)], *(state.hold(f, refs) for f in (theta, cross, msd_fig)))


@callback(Output("rp-triangle", "figure"), Input("rp-done", "data"), Input("rp-span", "value"),
          Input("rp-start", "value"))
def triangle(done, span, start):
    if not done:
        return figures.empty_figure("the replay has not finished")
    try:
        series = state.data().table(done["run"], "series")
    except StoreError as e:
        return figures.empty_figure(f"refused: {e}")
    return state.hold(figures.triangle_animation(series, float(start or 0.0), float(span)), [done["run"]], span, start)
