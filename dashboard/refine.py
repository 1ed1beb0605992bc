"""Box to recompute, for any page that draws a map with figures.phase_map_figure (the phase map, the
atlas's section map): the controls, the request a box queues (engine.explore.refined_map, run by the
worker), the refinements of a run with their state and progress, and the finished ones to draw over
the coarse cells.  A page keeps its own callbacks and element ids (``prefix``-...)."""
from dash import Input, Output, State, callback, dcc, html
from dash.exceptions import PreventUpdate

from dashboard import state
from dashboard.data import StoreError
from engine import explore, requests
from engine.study import StudyError


def controls(prefix: str) -> list:
    """The resolution picker with the queue message (``PREFIX-resolution``, ``PREFIX-refine-message``), the
    list of refinements (``PREFIX-refinements-list``) and their store (``PREFIX-refinements``)."""
    return [html.Div([html.Label(["box a region to compute it at ",
                                  dcc.Dropdown(id=f"{prefix}-resolution", options=[{"label": f"{n} x {n}", "value": n}
                                                                                   for n in explore.RESOLUTIONS],
                                               value=explore.RESOLUTIONS[1], clearable=False, style={"width": "8em"})],
                                 className="inline-control"),
                      html.Span(id=f"{prefix}-refine-message")], className="controls"),
            html.Ul(id=f"{prefix}-refinements-list"),
            dcc.Store(id=f"{prefix}-refinements", data=[])]


def register(prefix: str, ref_input: Input, ref_of=lambda value: value) -> None:
    """The page's two callbacks over its controls: ``PREFIX-refinements`` follows the refinements of the
    run ``ref_of(ref_input's value)`` (changed only when one is added or moves on, so polls do not
    redraw), and ``PREFIX-refinements-list`` lists them."""
    @callback(Output(f"{prefix}-refinements", "data"), Input("poll", "n_intervals"),
              Input(f"{prefix}-refine-message", "children"), ref_input, State(f"{prefix}-refinements", "data"))
    def follow(_, __, value, known):
        ref = ref_of(value)
        now = refinements(ref) if ref else []
        if now == known:
            raise PreventUpdate
        return now

    @callback(Output(f"{prefix}-refinements-list", "children"), Input(f"{prefix}-refinements", "data"))
    def show(items):
        return listing(items)


def refinements(ref) -> list[dict]:
    """The boxed regions queued for run ``ref``: request id, label, state, run, message, axes, progress."""
    data, out = state.data(), []
    for r in requests.all_requests(data.store.root):
        if r.origin != explore.REFINE_ORIGIN or r.extra.get("parent") != ref:
            continue
        progress = None
        if r.state == "running" and r.run:
            try:
                progress = round(data.manifest(r.run).progress, 2)
            except StoreError:
                pass
        out.append({"id": r.id, "label": r.label, "state": r.state, "run": r.run, "message": r.message,
                    "x": r.extra.get("x"), "y": r.extra.get("y"), "progress": progress})
    return out


def listing(refinements) -> list:
    """One line per refinement: its label, state, progress and message."""
    return [html.Li([r["label"], f" ({r['state']}", f", {r['progress']:.0%}" if r["progress"] is not None else "",
                     f": {r['message']}" if r["message"] else "", ")"], className=f"refinement-{r['state']}")
            for r in refinements]


def finer(refinements, x, y, value) -> list:
    """(label, summary) of the done refinements over axes (x, y), for figures.phase_map_figure's ``finer``."""
    data, out = state.data(), []
    for r in refinements or []:
        if r["state"] == "done" and r["run"] and r["x"] == x and r["y"] == y:
            try:
                df = data.table(r["run"], "summary", ("group", x, y, value))
            except StoreError:
                continue
            if df is not None:
                out.append((r["label"], df))
    return out


def queue(prefix: str, ref: str, x: str, y: str, box: dict, num: int) -> html.Span:
    """Queue the region ``box`` (Plotly's selection range) of run ``ref``'s map over (x, y) at num x num
    points; the message says the request or why it was refused (``PREFIX-queued``, ``PREFIX-refused``)."""
    try:
        manifest = state.data().manifest(ref)
        text, label = explore.refined_map(manifest.study, x, y, box["x"], box["y"], int(num), manifest.force)
        r = requests.submit(state.data().store.root, text, label=label, origin=explore.REFINE_ORIGIN,
                            extra={"parent": ref, "x": x, "y": y, "box": [*box["x"], *box["y"]]})
    except (StudyError, StoreError, ValueError) as e:
        return html.Span(f"not queued: {e}", id=f"{prefix}-refused", style={"color": "#b2182b"})
    return html.Span(f"{label}: queued as request {r.id} (the Jobs page lists it; the worker runs it)", id=f"{prefix}-queued")
