"""nu against alpha, with the Levy-walk line alpha = 3 - nu."""
import dash
from dash import Input, Output, State, callback, dcc, html
from dash.exceptions import PreventUpdate

from dashboard import components, figures, state
from dashboard.data import StoreError

dash.register_page(__name__, path="/levy", name="ν vs α", order=2)

COLUMNS = ("group", "energy", "n_trajectories", "alpha", "alpha_lo", "alpha_hi", "alpha_sys", "nu", "nu_lo", "nu_hi",
           "nu_t_min", "nu_gof_p", "n_bouts_tail")

layout = html.Div([html.H2("Bout exponent ν against α"), html.Div(components.csv_button("levy"), className="controls"),
                   html.Div(id="levy-message"), components.graph("levy-graph", "nu_alpha"),
                   dcc.Location(id="levy-location", refresh=True)])


def _summary(refs):
    refs = state.selected(refs, "bouts")
    return state.data().tables(refs, "summary", COLUMNS), refs


@callback(Output("levy-graph", "figure"), Output("levy-message", "children"), Input("selected-runs", "data"),
          Input("brushed-groups", "data"), Input("poll", "n_intervals"), components.watch_drawn("levy-graph"))
def update(refs, brush, _, drawn):
    if state.unchanged_on_poll(refs, drawn):
        raise PreventUpdate
    try:
        summary, refs = _summary(refs)
    except StoreError as e:
        return figures.empty_figure(str(e)), str(e)
    ringed = state.brushed_mask(summary, brush)
    shown = int((ringed & summary.nu.notna() & summary.alpha.notna()).sum()) if {"nu", "alpha"} <= set(summary) else 0
    text = "click a point to open its MSD and bouts" + (
        f"; {shown} of the {int(ringed.sum())} groups brushed on α(E) are ringed (the others have no fitted ν)"
        if shown < ringed.sum() else f"; {shown} groups brushed on α(E) are ringed" if shown else "")
    return state.hold(figures.nu_alpha_figure(summary, ringed), refs), (text if len(summary) else
                                                                        "No summary table in the selected runs.")


components.name_exports({"levy-graph": "nu_alpha"}, lambda refs: state.selected(refs, "bouts"), Input("selected-runs", "data"))
components.csv_download("levy", lambda refs: (_summary(refs)[0], components.export_name("nu_alpha", _summary(refs)[1])),
                        State("selected-runs", "data"))


@callback(Output("levy-location", "href"), Input("levy-graph", "clickData"), prevent_initial_call=True)
def open_group(click):
    return state.group_page(click)
