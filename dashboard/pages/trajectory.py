"""A single trajectory: theta(t), the power spectra of theta and of the angular velocity, the path on the
shape sphere and the long-exposure image of the three masses (paper Fig. 2); for a run on a sphere, the
swimmer's path on it (animated) and its distance from the start in their place."""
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
        dcc.Store(id="tr-frames"),
        html.Div([dcc.Dropdown(id="tr-pick", placeholder="trajectory with a stored series", style={"width": "30em"}),
                  components.csv_button("tr", "Download this series (CSV)")], className="controls"),
        html.Div(id="tr-message"),
        html.Div(id="tr-nyquist", className="warning"),
        components.graph("tr-theta", "theta"),
        components.graph("tr-spectrum", "spectrum"),
        html.Div([components.graph("tr-sphere", "shape_sphere", flex=1),
                  components.graph("tr-exposure", "long_exposure", flex=1)], style={"display": "flex"}),
    ])


# Plotly drops a figure's frames when Dash redraws a 3-D graph it already drew (seen on the swimmer's path
# after any other page was open first): once the graph is drawn, put back the frames it was sent, so that
# play animates it.
dash.clientside_callback(
    """function(figure) {
        if (!figure || !figure.frames || !figure.frames.length) return window.dash_clientside.no_update;
        const restore = (tries) => {  // for 10 s, whenever the drawn graph has lost them
            const gd = document.querySelector('#tr-sphere .js-plotly-plot');
            if (gd && gd._fullLayout && gd._transitionData && !gd._transitionData._frames.length)
                Plotly.addFrames(gd, figure.frames);
            if (tries > 0) setTimeout(() => restore(tries - 1), 200);
        };
        restore(50);
        return window.dash_clientside.no_update;
    }""",
    Output("tr-frames", "data"), Input("tr-sphere", "figure"))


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
    params = state.data().params(ref)
    if figures.on_sphere(one):
        pictures = (figures.swim_path_figure(small, masses=params.masses),
                    figures.swim_displacement_figure(one, masses=params.masses))
    else:
        pictures = (figures.shape_sphere_figure(small, params), figures.long_exposure_figure(small))
    figs = (figures.theta_figure(small), figures.spectrum_figure(one), *pictures)
    return (*(state.hold(f, [ref], traj) for f in figs), figures.nyquist_warning(one) or "")


components.name_exports(GRAPHS, lambda url, refs: [_ref(url, refs)], Input("tr-url", "data"), Input("selected-runs", "data"))
components.csv_download("tr", lambda url, refs, traj: (_one(url, refs, traj)[0],
                                                       components.export_name(f"series_trajectory{traj}", [_ref(url, refs)])),
                        State("tr-url", "data"), State("selected-runs", "data"), State("tr-pick", "value"))
