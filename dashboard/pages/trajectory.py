"""A single trajectory: theta(t), the power spectra of theta and of the angular velocity, the path on the
shape sphere and the long-exposure image of the three masses (paper Fig. 2)."""
import dash
from dash import Input, Output, State, callback, dcc, html

from dashboard import components, figures, state
from dashboard.data import StoreError
from dashboard.figures import decimate

dash.register_page(__name__, path="/trajectory", name="Trajectory", order=6)

GRAPHS = {"tr-theta": "theta", "tr-spectrum": "spectrum", "tr-sphere": "shape_sphere", "tr-exposure": "long_exposure"}


def layout(run=None, group=None, **_):
    return html.Div([
        html.H2("Trajectory"),
        dcc.Store(id="tr-url", data={"run": run, "group": group}),
        html.Div([dcc.Dropdown(id="tr-pick", placeholder="trajectory with a stored series", style={"width": "30em"}),
                  components.csv_button("tr", "Download this series (CSV)")], className="controls"),
        html.Div(id="tr-message"),
        html.Div(id="tr-nyquist", className="warning"),
        components.graph("tr-theta", "theta"),
        components.graph("tr-spectrum", "spectrum"),
        html.Div([components.graph("tr-sphere", "shape_sphere", flex=1),
                  components.graph("tr-exposure", "long_exposure", flex=1)], style={"display": "flex"}),
    ])


def _ref(url, refs):
    return state.url_run(url, refs, "series")


@callback(Output("tr-pick", "options"), Output("tr-pick", "value"), Output("tr-message", "children"),
          Input("tr-url", "data"), Input("selected-runs", "data"))
def options(url, refs):
    try:
        ref = _ref(url, refs)
        series = state.data().table(ref, "series", ("trajectory", "group", "replica")) if ref else None
        summary = state.data().table(ref, "summary", ("group", "energy")) if ref else None
    except StoreError as e:
        return [], None, f"refused: {e}"
    if series is None or series.empty:
        return [], None, "This run kept no theta series (add [observe.series] to the study)."
    keys = series.drop_duplicates()
    energy = dict(zip(summary.group, summary.energy)) if summary is not None else {}
    opts = [{"label": f"trajectory {t}: E = {energy[g]:.4g} (group {g}, replica {r})" if g in energy else
             f"trajectory {t} (group {g}, replica {r})", "value": int(t)} for t, g, r in keys.to_numpy()]
    value = opts[0]["value"]
    if url and url.get("group") is not None:
        hit = keys[keys.group == int(url["group"])]
        if hit.empty:
            return opts, value, f"group {url['group']} kept no series; showing trajectory {value}"
        value = int(hit.trajectory.iloc[0])
    return opts, value, f"run {ref}"


def _one(url, refs, traj):
    ref = _ref(url, refs)
    series = state.data().table(ref, "series") if ref else None
    return (None if series is None or traj is None else series[series.trajectory == traj]), ref


@callback(*[Output(g, "figure") for g in GRAPHS], Output("tr-nyquist", "children"), Input("tr-pick", "value"),
          Input("tr-url", "data"), Input("selected-runs", "data"))
def update(traj, url, refs):
    try:
        one, ref = _one(url, refs, traj)
    except StoreError as e:
        msg = figures.empty_figure(f"refused: {e}")
        return msg, msg, msg, msg, ""
    if one is None:
        msg = figures.empty_figure("no theta series stored for this run")
        return msg, msg, msg, msg, ""
    small = decimate(one)
    figs = (figures.theta_figure(small), figures.spectrum_figure(one),
            figures.shape_sphere_figure(small, state.data().params(ref)), figures.long_exposure_figure(small))
    return (*(state.hold(f, [ref], traj) for f in figs), figures.nyquist_warning(one) or "")


components.name_exports(GRAPHS, lambda url, refs: [_ref(url, refs)], Input("tr-url", "data"), Input("selected-runs", "data"))
components.csv_download("tr", lambda url, refs, traj: (_one(url, refs, traj)[0],
                                                       components.export_name(f"series_trajectory{traj}", [_ref(url, refs)])),
                        State("tr-url", "data"), State("selected-runs", "data"), State("tr-pick", "value"))
