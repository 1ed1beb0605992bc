"""App factory: ``create_app(store)`` builds the multi-page Dash app (``use_pages``) on a store.

Global layout: navigation, the run selection (a session ``dcc.Store`` set on the Runs page and read by
every other page, mirrored in the address as ``?runs=STUDY/RUN_ID,...`` so that a view can be
bookmarked and shared) and a polling ``dcc.Interval``, so pages refresh while a run is still writing.
Styles: dashboard/assets/threebody.css (served by Dash from the package's assets folder).
"""
from __future__ import annotations

from pathlib import Path
from urllib.parse import parse_qs, urlencode

import dash
from dash import Input, Output, ctx, dcc, html, no_update

from . import state
from .components import IMAGE_FORMATS
from .data import parse_run_ref

POLL_MS = 3000


def runs_from_search(search: str | None) -> list[str] | None:
    """The run references of an address's ``runs=`` parameter (comma-separated; anything that is not a
    run reference is dropped), None when it has none."""
    values = parse_qs((search or "").lstrip("?")).get("runs")
    if not values:
        return None
    out = []
    for ref in ",".join(values).split(","):
        try:
            parse_run_ref(ref)
        except ValueError:
            continue
        if ref not in out:
            out.append(ref)
        if len(out) == state.MAX_SELECTED:
            break
    return out


def search_with_runs(search: str | None, refs) -> str:
    """``search`` with its ``runs=`` parameter set to ``refs`` (removed when there are none), the other
    parameters (a page's run and group) kept."""
    query = {k: v for k, v in parse_qs((search or "").lstrip("?")).items() if k != "runs"}
    if refs:
        query["runs"] = [",".join(refs)]
    text = urlencode(query, doseq=True, safe="/,")
    return f"?{text}" if text else ""


def sync_selection(search, refs):
    """The address and the selection follow each other: an address that names runs sets the selection
    (a bookmark opened); otherwise the address is rewritten to name the selection (no page reload)."""
    if search is None:  # the address is not known yet (the first call, before dcc.Location has read it)
        return no_update, no_update
    named = runs_from_search(search)
    if "address.search" in ctx.triggered_prop_ids and named is not None:  # the first call reports both inputs
        return (named if named != (refs or []) else no_update), no_update
    wanted = search_with_runs(search, refs)
    return no_update, (wanted if wanted != (search or "") else no_update)


def view_failed(error: Exception) -> None:
    """Every callback's last resort (Dash's ``on_error``): a view that cannot be drawn says why in the
    banner at the top of the page, instead of an HTTP 500 and a view that silently stays as it was."""
    import logging

    logging.getLogger("dashboard").exception("a callback failed")
    dash.set_props("view-error", {"children": f"This view could not be drawn ({type(error).__name__}: "
                                              f"{str(error)[:300]}); the other views are unaffected."})


def create_app(store: str | Path = "results") -> dash.Dash:
    state.set_store(store)
    app = dash.Dash(__name__, use_pages=True, pages_folder=str(Path(__file__).parent / "pages"),
                    title="threebody", suppress_callback_exceptions=True, on_error=view_failed)
    nav = html.Nav([html.Span("threebody", className="brand")] +
                   [dcc.Link(page["name"], href=page["relative_path"], id=f"nav-{page['module'].split('.')[-1]}")
                    for page in sorted(dash.page_registry.values(), key=lambda p: p.get("order", 99))] +
                   [html.Label(["figures save as ", dcc.RadioItems(id="image-format", options=list(IMAGE_FORMATS),
                                                                   value=IMAGE_FORMATS[0], inline=True, persistence=True,
                                                                   persistence_type="session")],
                               className="image-format")])
    app.layout = html.Div([
        nav,
        dcc.Location(id="address", refresh=False),
        dcc.Store(id="selected-runs", storage_type="session"),
        dcc.Store(id="brushed-groups", storage_type="session"),  # [[run, group], ...] boxed on alpha(E) (state.brushed)
        dcc.Interval(id="poll", interval=POLL_MS),
        html.Div(id="view-error", className="view-error"),
        html.Main(dash.page_container),
    ])
    app.callback(Output("view-error", "children"), Input("address", "pathname"))(lambda _: "")  # a new view
    app.callback(Output("selected-runs", "data", allow_duplicate=True), Output("address", "search"),
                 Input("address", "search"), Input("selected-runs", "data"),
                 prevent_initial_call="initial_duplicate")(sync_selection)
    return app


def serve(store: str | Path = "results", host: str = "127.0.0.1", port: int = 8050, debug: bool = False) -> None:
    app = create_app(store)
    print(f"threebody dashboard on http://{host}:{port} (store {Path(store).resolve()})")
    app.run(host=host, port=port, debug=debug)
