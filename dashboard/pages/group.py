"""One group (an initial condition and its replicas): the MSD with its fit and window, zeta(q) with its
bilinear fit, the bout-length distribution with the nu fit, the scan nu(t_min), the bouts' turning
points over theta(t) where the group kept a series, and the running Lyapunov estimate lambda(t) where
the run kept it (the paper's Fig. 3 and the SI's MSD figure); "replay this orbit" queues the exact replay of
one of its trajectories (the Replay page).  ``/group?run=STUDY/RUN_ID&group=G`` opens a given group."""
import dash
import numpy as np
import pandas as pd
from dash import Input, Output, State, callback, dcc, html

from dashboard import components, figures, state
from dashboard.data import StoreError
from engine import orbit_replay, requests
from engine.study import StudyError

dash.register_page(__name__, path="/group", name="MSD and bouts", order=5)

MAX_OPTIONS = 2000
"""Groups listed in the picker at most (a million-group run opens a given group through the URL)."""


def layout(run=None, group=None, **_):
    return html.Div([
        html.H2("MSD and bouts of one group"),
        dcc.Store(id="gr-url", data={"run": run, "group": group}),
        html.Div([dcc.Dropdown(id="gr-pick", placeholder="group", style={"width": "30em"}),
                  components.csv_button("gr-msd", "MSD (CSV)"), components.csv_button("gr-bouts", "bouts (CSV)")],
                 className="controls"),
        html.Div(id="gr-message"),
        html.Pre(id="gr-fit", style={"whiteSpace": "pre-wrap"}),
        html.Div(id="gr-links"),
        html.Div([html.Button("replay this orbit", id="gr-replay"), html.Label("replica"),
                  dcc.Input(id="gr-replica", type="number", value=0, min=0, step=1, style={"width": "5em"}),
                  html.Span(id="gr-replay-message")], className="controls",
                 title="re-integrate this trajectory's stored initial state with a kept series: the replay equals "
                       "the stored run to the bit, and shows the triangle moving"),
        html.Div([components.graph("gr-msd", "msd", flex=1), components.graph("gr-zeta", "zeta", flex=1)],
                 style={"display": "flex"}),
        html.Div([components.graph("gr-bouts", "bouts", flex=1), components.graph("gr-scan", "nu_scan", flex=1)],
                 style={"display": "flex"}),
        html.Div([components.graph("gr-turns", "turning_points", flex=1),
                  components.graph("gr-lyapunov", "lyapunov_time", flex=1)], style={"display": "flex"}),
    ])


@callback(Output("gr-pick", "options"), Output("gr-pick", "value"), Output("gr-message", "children"),
          Input("gr-url", "data"), Input("selected-runs", "data"))
def options(url, refs):
    try:
        ref = state.url_run(url, refs)
        wanted = state.url_group(url)
        summary = state.data().table(ref, "summary", ("group", "energy")) if ref else None
    except (StoreError, ValueError) as e:
        return [], None, f"refused: {e}"
    if summary is None or summary.empty:
        return [], None, "No summary in this run."
    groups = set(summary.group)
    shown = summary.head(MAX_OPTIONS)
    if wanted in groups and wanted not in set(shown.group):
        shown = pd.concat([summary[summary.group == wanted], shown])
    opts = [{"label": f"group {int(g)}: E = {e:.4g}", "value": int(g)} for g, e in zip(shown.group, shown.energy)]
    more = f" (the first {MAX_OPTIONS} of {len(summary)} listed)" if len(summary) > MAX_OPTIONS else ""
    if wanted is not None and wanted not in groups:
        return opts, None, (f"run {ref} has no group {wanted} (its groups are {int(summary.group.min())} .. "
                            f"{int(summary.group.max())}): choose one{more}")
    return opts, wanted if wanted is not None else opts[0]["value"], f"run {ref}{more}"


def _flag(row, name) -> bool:
    value = row.get(name)
    return isinstance(value, (bool, np.bool_)) and bool(value)


def fit_text(row, window=None) -> str:
    """The group's fits in words: alpha with both errors and the ``window`` it was fitted on (as the run
    stored it), the coefficients, and the tail."""
    def f(x):
        return f"{x:.4g}" if x is not None and np.isfinite(x) else "n/a"

    lines = [f"E = {f(row.energy)}, {int(row.n_trajectories)} trajectories ({int(row.n_excluded)} excluded)"]
    if "alpha" in row:
        fitted = f" on [{f(window[0])}, {f(window[1])}]" if window else ""
        lines.append(f"alpha = {f(row.alpha)}{fitted} [{f(row.alpha_lo)}, {f(row.alpha_hi)}] (95% bootstrap) "
                     f"+- {f(row.get('alpha_sys'))} (window: {f(row.get('alpha_shorter'))} shorter, "
                     f"{f(row.get('alpha_longer'))} longer)"
                     + ("; the bootstrap interval has collapsed (replicas never separated)"
                        if _flag(row, "alpha_ci_collapsed") else ""))
        lines.append(f"K_alpha = {f(row.get('K_alpha'))} rad^2/t^alpha; D = {f(row.get('D'))} "
                     + ("(diffusive)" if _flag(row, "diffusive") else "(not reported: |alpha - 1| > 0.1)"))
    if "nu" in row and np.isfinite(row.get("nu", np.nan)):
        lines.append(f"nu = {f(row.nu)} [{f(row.nu_lo)}, {f(row.nu_hi)}] above t_min = {f(row.nu_t_min)} "
                     f"({int(row.n_bouts_tail)} of {int(row.n_bouts)} bouts); KS {f(row.get('nu_ks'))}, goodness of "
                     f"fit p = {f(row.get('nu_gof_p'))}; against a log-normal R = {f(row.get('nu_lr_lognormal'))} "
                     f"(p = {f(row.get('nu_lr_p'))}); Levy walk: 3 - nu = {f(3 - row.nu)}")
    return "\n".join(lines)


@callback(Output("gr-fit", "children"), Output("gr-links", "children"), Output("gr-msd", "figure"),
          Output("gr-zeta", "figure"), Output("gr-bouts", "figure"), Output("gr-scan", "figure"),
          Output("gr-turns", "figure"), Output("gr-lyapunov", "figure"), Input("gr-pick", "value"), Input("gr-url", "data"),
          Input("selected-runs", "data"))
def update(group, url, refs):
    try:
        ref = state.url_run(url, refs)
        summary = state.data().table(ref, "summary") if ref is not None and group is not None else None
        if summary is None or group not in set(summary.group):
            msg = figures.empty_figure("choose a group")
            return "", "", msg, msg, msg, msg, msg, msg
        data = state.data()
        row = summary[summary.group == group].iloc[0]
        msd, bouts = data.group_rows(ref, "msd", group), data.group_rows(ref, "bouts", group)
        series = data.group_rows(ref, "series", group)
        running, trajectories = data.group_rows(ref, "lyapunov_time", group), data.group_rows(ref, "trajectories", group)
        window, smoothing = data.fit_window(ref), data.manifest(ref).bout_window
        diagnostics = data.has_table(ref, "ergodicity")
    except (StoreError, ValueError) as e:
        msg = figures.empty_figure(f"refused: {e}" if not isinstance(e, StoreError) else str(e))
        return "", "", msg, msg, msg, msg, msg, msg
    series = series if series is not None else pd.DataFrame()
    figs = (figures.msd_fit_figure(msd, row, window), figures.zeta_figure(row),
            figures.bouts_figure(bouts, row), figures.nu_scan_figure(bouts, row),
            figures.turning_points_figure(series, smoothing),
            figures.lyapunov_time_figure(running, None if trajectories is None or "lyapunov" not in trajectories else
                                         trajectories[trajectories.status == 0].lyapunov))  # as the band: good ones
    links = [dcc.Link("θ₁(t), spectra and shape of this group's trajectory", href=f"/trajectory?run={ref}&group={group}",
                      id="gr-trajectory-link")] if len(series) else []
    if diagnostics:
        links.append(dcc.Link("Levy-walk diagnostics: time against ensemble averages, EB",
                              href=f"/diagnostics?run={ref}&group={group}", id="gr-diagnostics-link"))
    links = [x for link in links for x in (link, html.Br())][:-1]
    return (fit_text(row, window), links, *(state.hold(f, [ref], group) for f in figs))


@callback(Output("gr-replay-message", "children"), Input("gr-replay", "n_clicks"), State("gr-pick", "value"),
          State("gr-replica", "value"), State("gr-url", "data"), State("selected-runs", "data"), prevent_initial_call=True)
def replay(_, group, replica, url, refs):
    """Queue the replay of (group, replica) (engine.orbit_replay) and link to its page."""
    try:
        ref = state.url_run(url, refs)
        if ref is None or group is None:
            raise ValueError("choose a group first")
        manifest = state.data().manifest(ref)
        text, label = orbit_replay.replay_study(manifest.study, int(group), int(replica or 0), ref, manifest.force)
        r = requests.submit(state.data().store.root, text, label=label, origin=orbit_replay.REPLAY_ORIGIN,
                            extra={"source": ref, "group": int(group), "replica": int(replica or 0)})
    except (StudyError, StoreError, ValueError) as e:
        return html.Span(f"not queued: {e}", id="gr-replay-refused", style={"color": "#b2182b"})
    return html.Span([f"{label}: queued as request {r.id} - ", dcc.Link("follow it", href=f"/replay?request={r.id}",
                                                                       id="gr-replay-link")], id="gr-replay-queued")


def _rows(name):
    def table(group, url, refs):
        ref = state.url_run(url, refs)
        return (None if ref is None or group is None else state.data().group_rows(ref, name, group),
                components.export_name(f"{name}_group{group}", [ref]))
    return table


for _name in ("msd", "bouts"):
    components.csv_download(f"gr-{_name}", _rows(_name), State("gr-pick", "value"), State("gr-url", "data"),
                            State("selected-runs", "data"))
components.name_exports({"gr-msd": "msd", "gr-zeta": "zeta", "gr-bouts": "bouts", "gr-scan": "nu_scan",
                         "gr-turns": "turning_points", "gr-lyapunov": "lyapunov_time"}, lambda url, refs: [state.url_run(url, refs)],
                        Input("gr-url", "data"), Input("selected-runs", "data"))
