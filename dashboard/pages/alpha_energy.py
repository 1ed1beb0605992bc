"""alpha(E) and D(E) with their intervals, the paper's regimes and the D slope 0.32."""
import dash
from dash import Input, Output, State, callback, dcc, html
from dash.exceptions import PreventUpdate

from dashboard import components, figures, state
from dashboard.data import StoreError
from engine.observables.rotation import geometric_column

dash.register_page(__name__, path="/alpha-energy", name="α(E), D(E)", order=1)

COLUMNS = ("group", "energy", "energy_target", "n_trajectories", "alpha", "alpha_lo", "alpha_hi", "alpha_sys", "D",
           "D_lo", "D_hi") + figures.FAMILY_COLUMNS + ("angular_momentum", "rotation_rate") + tuple(
               geometric_column(c) for c in figures.GEOMETRIC_FITS)
"""The summary columns this page reads (a million-group summary has ~40)."""

layout = html.Div([
    html.H2("α(E) and D(E)"),
    html.Div([dcc.Checklist(id="ae-options", options=[{"label": " log energy axis", "value": "log"},
                                                      {"label": " D: log axes", "value": "dlog"},
                                                      {"label": " D: paper's slope 0.32", "value": "ref"},
                                                      {"label": " L ≠ 0: geometric part θ_g", "value": "geometric"}],
                            value=["ref"], inline=True),
              html.Label(["colour by ", dcc.Dropdown(id="ae-colour", options=list(figures.COLOUR_BY),
                                                     value=figures.COLOUR_BY[0], clearable=False,
                                                     style={"width": "16em"})], className="inline-control"),
              components.csv_button("ae")], className="controls"),
    html.Div(id="ae-message"),
    html.Div([html.Span(id="ae-brush-message"),
              html.Button("clear the brush", id="ae-brush-clear", className="export", n_clicks=0)],
             className="controls"),
    components.graph("alpha-graph", "alpha_energy"),
    components.graph("d-graph", "D_energy"),
    dcc.Location(id="ae-location", refresh=True),
    dcc.Store(id="ae-shared-axis"),
])

# alpha and D share the energy axis: a zoom or pan of one moves the other (in the browser, no round trip);
# skipped when the two axes differ in type (log energy on one only), where ranges are not comparable
dash.clientside_callback(
    """function(a, b) {
        const ids = ['alpha-graph', 'd-graph'];
        const from = dash_clientside.callback_context.triggered.map(t => t.prop_id.split('.')[0])[0];
        const i = ids.indexOf(from);
        if (i < 0) return dash_clientside.no_update;
        const src = document.querySelector('#' + ids[i] + ' .js-plotly-plot');
        const dst = document.querySelector('#' + ids[1 - i] + ' .js-plotly-plot');
        if (!src || !dst || !src.layout || !dst.layout || src.layout.xaxis.type !== dst.layout.xaxis.type)
            return dash_clientside.no_update;
        const r = src.layout.xaxis.range, q = dst.layout.xaxis.range;
        if (!r || (q && Math.abs(r[0] - q[0]) < 1e-12 && Math.abs(r[1] - q[1]) < 1e-12)) return dash_clientside.no_update;
        const update = src.layout.xaxis.autorange ? {'xaxis.autorange': true} : {'xaxis.range': r.slice()};
        Plotly.relayout(dst, update);
        return r;
    }""",
    Output("ae-shared-axis", "data"), Input("alpha-graph", "relayoutData"), Input("d-graph", "relayoutData"),
    prevent_initial_call=True)


def _summary(refs):
    refs = state.selected(refs)
    return state.data().tables(refs, "summary", COLUMNS), refs


@callback(Output("alpha-graph", "figure"), Output("d-graph", "figure"), Output("ae-message", "children"),
          Output("ae-colour", "options"), Input("selected-runs", "data"), Input("ae-options", "value"),
          Input("ae-colour", "value"), Input("poll", "n_intervals"), components.watch_drawn("alpha-graph"))
def update(refs, options, by, _, drawn):
    if state.unchanged_on_poll(refs, drawn):
        raise PreventUpdate
    try:
        summary, refs = _summary(refs)
    except StoreError as e:
        return figures.empty_figure(str(e)), figures.empty_figure(str(e)), str(e), list(figures.COLOUR_BY)
    if summary.empty:
        msg = "No summary table in the selected runs (still running, failed, or the store is empty)."
        return figures.empty_figure(msg), figures.empty_figure(msg), msg, list(figures.COLOUR_BY)
    options, choices = options or [], figures.colour_choices(summary)
    if "geometric" in options:
        summary = figures.geometric_view(summary)
    by = by if by in choices else figures.COLOUR_BY[0]
    return (state.hold(figures.alpha_energy_figure(summary, log_x="log" in options, by=by), refs, "log" in options, by),
            state.hold(figures.d_energy_figure(summary, log_axes="dlog" in options, reference="ref" in options, by=by),
                       refs, "dlog" in options, by),
            f"runs: {', '.join(refs)}; error bars: 95% bootstrap interval widened by the window systematic α_sys; "
            "click a point to open its MSD and bouts", choices)


components.name_exports({"alpha-graph": "alpha_energy", "d-graph": "D_energy"}, state.selected,
                        Input("selected-runs", "data"))
components.csv_download("ae", lambda refs: (_summary(refs)[0], components.export_name("alpha_energy", state.selected(refs))),
                        State("selected-runs", "data"))


@callback(Output("ae-location", "href"), Input("alpha-graph", "clickData"), Input("d-graph", "clickData"),
          prevent_initial_call=True)
def open_group(*clicks):
    """A click on a group's point opens its page (points of a median per energy carry no group)."""
    from dash import ctx

    return state.group_page(ctx.triggered[0]["value"] if ctx.triggered else None)


@callback(Output("brushed-groups", "data"), Input("alpha-graph", "selectedData"), Input("d-graph", "selectedData"),
          Input("ae-brush-clear", "n_clicks"), prevent_initial_call=True)
def brush(alpha, d, _):
    """Linked brushing: groups boxed (or lassoed) on alpha(E) or D(E) are ringed on nu vs alpha and on
    the phase map; a double click or the button clears the brush."""
    from dash import ctx

    if ctx.triggered_id == "ae-brush-clear":
        return []
    return state.brushed(ctx.triggered[0]["value"] if ctx.triggered else None)


@callback(Output("ae-brush-message", "children"), Input("brushed-groups", "data"))
def brush_message(brush):
    if not brush:
        return "Box or lasso groups (the toolbar's select tools) to ring them on ν vs α and the phase map."
    runs = sorted({r for r, _ in brush})
    return html.Span(f"{len(brush)} groups brushed in {', '.join(runs)}: ringed on ν vs α and the phase map",
                     id="ae-brushed")
