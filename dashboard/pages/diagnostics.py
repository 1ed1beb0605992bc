"""Levy-walk diagnostics of one group: time against ensemble averages (engine.observables.ergodicity) --
the ensemble MSD from the start (and from later starts, ``ages``) beside the mean time-averaged MSD and
their ratio, the
ergodicity-breaking parameter EB against the lag with the Brownian reference and the kurtosis of the
propagator, the propagator with its collapse and fronts (engine.propagator), the scatter of
single-trajectory exponents, and, where the group kept a series, the angular velocity's autocorrelation
with its Green-Kubo integral (engine.autocorrelation).  ``/diagnostics?run=STUDY/RUN_ID&group=G``;
the group page links here when its run has the ``ergodicity`` table."""
import dash
from dash import Input, Output, callback, dcc, html

from dashboard import components, figures, state
from dashboard.data import StoreError

dash.register_page(__name__, path="/diagnostics", name="Levy-walk diagnostics", order=6)


def layout(run=None, group=None, **_):
    return html.Div([
        html.H2("Levy-walk diagnostics of one group"),
        dcc.Store(id="dg-url", data={"run": run, "group": group}),
        html.Div(id="dg-message"),
        html.Div([components.graph("dg-averages", "time_and_ensemble_averages", flex=1),
                  components.graph("dg-eb", "ergodicity_breaking", flex=1)], style={"display": "flex"}),
        components.graph("dg-propagator", "propagator"),
        components.graph("dg-alpha-ta", "single_trajectory_alpha"),
        components.graph("dg-vacf", "velocity_autocorrelation"),
    ])


@callback(Output("dg-message", "children"), Output("dg-averages", "figure"), Output("dg-eb", "figure"),
          Output("dg-propagator", "figure"), Output("dg-alpha-ta", "figure"), Output("dg-vacf", "figure"),
          Input("dg-url", "data"),
          Input("selected-runs", "data"))
def update(url, refs):
    try:
        ref, group = state.url_run(url, refs), state.url_group(url)
        if ref is None or group is None:
            raise StoreError("open this page from a group (MSD and bouts: the diagnostics link), or give "
                             "?run=STUDY/RUN_ID&group=G")
        data = state.data()
        rows, trajectories = data.group_rows(ref, "ergodicity", group), data.group_rows(ref, "trajectories", group)
        propagator = data.group_rows(ref, "propagator", group)
        ageing = data.group_rows(ref, "ageing", group)
        series = data.group_rows(ref, "series", group)
        summary = data.table(ref, "summary", ("group", "alpha", "D"))
        window = data.fit_window(ref)
    except (StoreError, ValueError) as e:
        msg = figures.empty_figure(str(e))
        return str(e), msg, msg, msg, msg, msg
    alpha = summary.set_index("group").alpha.get(group, float("nan")) if summary is not None and "alpha" in summary else float("nan")
    text = f"run {ref}, group {group}"
    if rows is not None and len(rows):
        r = rows.sort_values("lag").iloc[-1]
        text += (f": {int(r.n)} trajectories of T = {data.manifest(ref).duration:g}; at the longest lag "
                 f"{r.lag:.4g}, TAMSD / EAMSD = {r.ratio:.3g} [{r.ratio_lo:.3g}, {r.ratio_hi:.3g}], "
                 f"EB = {r.eb:.3g} [{r.eb_lo:.3g}, {r.eb_hi:.3g}] (Brownian: {r.eb_brownian:.3g})")
    vacf = (figures.velocity_autocorrelation_figure(series, window, summary)
            if series is not None and len(series) and window else
            figures.empty_figure("no kept series for this group: add it to [observe.series] groups for the velocity "
                                 "autocorrelation"))
    figs = (figures.ergodicity_figure(rows, ageing), figures.eb_figure(rows), figures.propagator_figure(propagator, alpha, window),
            figures.alpha_ta_figure(trajectories), vacf)
    return (text, *(state.hold(f, [ref], group) for f in figs))
