"""A single trajectory: theta(t), the power spectra of theta and of the angular velocity, the path on the
shape sphere and the long-exposure image of the three masses (paper Fig. 2)."""
import dash
from dash import Input, Output, callback, dcc, html

from dashboard import figures, state
from dashboard.data import StoreError, decimate

dash.register_page(__name__, path="/trajectory", name="Trajectory", order=6)


def layout(run=None, group=None, **_):
    return html.Div([
        html.H2("Trajectory"),
        dcc.Store(id="tr-url", data={"run": run, "group": group}),
        dcc.Dropdown(id="tr-pick", placeholder="trajectory with a stored series", style={"width": "24em"}),
        html.Div(id="tr-message"),
        dcc.Graph(id="tr-theta"),
        dcc.Graph(id="tr-spectrum"),
        html.Div([dcc.Graph(id="tr-sphere", style={"flex": 1}), dcc.Graph(id="tr-exposure", style={"flex": 1})],
                 style={"display": "flex"}),
    ])


@callback(Output("tr-pick", "options"), Output("tr-pick", "value"), Output("tr-message", "children"),
          Input("tr-url", "data"), Input("selected-runs", "data"))
def options(url, refs):
    try:
        ref = state.url_run(url, refs, "series")
        series = state.data().table(ref, "series") if ref else None
    except StoreError as e:
        return [], None, f"refused: {e}"
    if series is None or series.empty:
        return [], None, "This run kept no theta series (add [observe.series] to the study)."
    keys = series[["trajectory", "group", "replica"]].drop_duplicates()
    opts = [{"label": f"trajectory {t} (group {g}, replica {r})", "value": int(t)} for t, g, r in keys.to_numpy()]
    value = opts[0]["value"]
    if url and url.get("group") is not None:
        hit = keys[keys.group == int(url["group"])]
        if hit.empty:
            return opts, value, f"group {url['group']} kept no series; showing trajectory {value}"
        value = int(hit.trajectory.iloc[0])
    return opts, value, f"run {ref}"


@callback(Output("tr-theta", "figure"), Output("tr-spectrum", "figure"), Output("tr-sphere", "figure"),
          Output("tr-exposure", "figure"), Input("tr-pick", "value"), Input("tr-url", "data"),
          Input("selected-runs", "data"))
def update(traj, url, refs):
    try:
        ref = state.url_run(url, refs, "series")
        series = state.data().table(ref, "series") if ref else None
    except StoreError as e:
        msg = figures.empty_figure(f"refused: {e}")
        return msg, msg, msg, msg
    if series is None or traj is None:
        msg = figures.empty_figure("no theta series stored for this run")
        return msg, msg, msg, msg
    one = series[series.trajectory == traj]
    small = decimate(one)
    figs = (figures.theta_figure(small), figures.spectrum_figure(one),
            figures.shape_sphere_figure(small, state.data().params(ref)), figures.long_exposure_figure(small))
    return tuple(state.hold(f, [ref], traj) for f in figs)
