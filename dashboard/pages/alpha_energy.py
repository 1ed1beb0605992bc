"""alpha(E) and D(E) with their intervals, the paper's regimes and the D slope 0.32."""
import dash
from dash import Input, Output, callback, dcc, html
from dash.exceptions import PreventUpdate

from dashboard import figures, state
from dashboard.data import StoreError

dash.register_page(__name__, path="/alpha-energy", name="alpha(E), D(E)", order=1)

COLUMNS = ("group", "energy", "energy_target", "alpha", "alpha_lo", "alpha_hi", "alpha_sys", "D", "D_lo", "D_hi") + figures.FAMILY_COLUMNS
"""The summary columns this page reads (a million-group summary has ~40)."""

layout = html.Div([
    html.H2("alpha(E) and D(E)"),
    dcc.Checklist(id="ae-options", options=[{"label": " log energy axis", "value": "log"},
                                            {"label": " D: log axes", "value": "dlog"},
                                            {"label": " D: paper's slope 0.32", "value": "ref"}],
                  value=["ref"], inline=True),
    html.Div(id="ae-message"),
    dcc.Graph(id="alpha-graph"),
    dcc.Graph(id="d-graph"),
    dcc.Location(id="ae-location", refresh=True),
])


@callback(Output("alpha-graph", "figure"), Output("d-graph", "figure"), Output("ae-message", "children"),
          Input("selected-runs", "data"), Input("ae-options", "value"), Input("poll", "n_intervals"))
def update(refs, options, _):
    if state.unchanged_on_poll(refs):
        raise PreventUpdate
    try:
        refs = state.selected(refs)
        summary = state.data().tables(refs, "summary", COLUMNS)
    except StoreError as e:
        return figures.empty_figure(str(e)), figures.empty_figure(str(e)), str(e)
    if summary.empty:
        msg = "No summary table in the selected runs (still running, failed, or the store is empty)."
        return figures.empty_figure(msg), figures.empty_figure(msg), msg
    options = options or []
    return (state.hold(figures.alpha_energy_figure(summary, log_x="log" in options), refs, "log" in options),
            state.hold(figures.d_energy_figure(summary, log_axes="dlog" in options, reference="ref" in options), refs,
                       "dlog" in options),
            f"runs: {', '.join(refs)}; click a point to open its MSD and bouts")


@callback(Output("ae-location", "href"), Input("alpha-graph", "clickData"), Input("d-graph", "clickData"),
          prevent_initial_call=True)
def open_group(*clicks):
    """A click on a group's point opens its page (points of a median per energy carry no group)."""
    from dash import ctx

    return state.group_page(ctx.triggered[0]["value"] if ctx.triggered else None)
