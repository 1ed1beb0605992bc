"""nu against alpha, with the Levy-walk line alpha = 3 - nu."""
import dash
from dash import Input, Output, callback, dcc, html
from dash.exceptions import PreventUpdate

from dashboard import figures, state
from dashboard.data import StoreError

dash.register_page(__name__, path="/levy", name="nu vs alpha", order=2)

COLUMNS = ("group", "energy", "alpha", "alpha_lo", "alpha_hi", "alpha_sys", "nu", "nu_lo", "nu_hi")

layout = html.Div([html.H2("Bout exponent nu against alpha"), html.Div(id="levy-message"), dcc.Graph(id="levy-graph"),
                   dcc.Location(id="levy-location", refresh=True)])


@callback(Output("levy-graph", "figure"), Output("levy-message", "children"), Input("selected-runs", "data"),
          Input("poll", "n_intervals"))
def update(refs, _):
    if state.unchanged_on_poll(refs):
        raise PreventUpdate
    try:
        refs = state.selected(refs, "bouts")
        summary = state.data().tables(refs, "summary", COLUMNS)
    except StoreError as e:
        return figures.empty_figure(str(e)), str(e)
    return state.hold(figures.nu_alpha_figure(summary), refs), ("click a point to open its MSD and bouts" if len(summary)
                                              else "No summary table in the selected runs.")


@callback(Output("levy-location", "href"), Input("levy-graph", "clickData"), prevent_initial_call=True)
def open_group(click):
    return state.group_page(click)
