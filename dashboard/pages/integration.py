"""Integration quality: how well each selected run was integrated, from its trajectories table
(engine.quality): the largest relative energy error and L and P drifts per group against E, one
series per run labelled by its integrator, dt and precision, and the trajectories the statistics left
out, with the reason."""
import dash
import pandas as pd
from dash import Input, Output, State, callback, dash_table, dcc, html
from dash.exceptions import PreventUpdate

from dashboard import components, figures, state
from dashboard.data import StoreError
from engine import quality

dash.register_page(__name__, path="/integration", name="Integration", order=8)

MAX_ROWS = 500
"""Rows sent to each table at most: the worst groups by energy error, the first excluded trajectories."""
GROUP_COLUMNS = ("run", "group", "energy", "n", "energy_error_rel_max", "energy_error_rel_median",
                 "angular_momentum_max", "linear_momentum_max", "n_excluded", "status_flags")
EXCLUDED_COLUMNS = ("run", "group", "replica", "energy", "energy_error_rel_max", "status_flags", "reason")
NAMES = {"energy_error_rel_max": "max |ΔE|/E₀", "energy_error_rel_median": "median |ΔE|/E₀",
         "angular_momentum_max": "max |ΔL|", "linear_momentum_max": "max |ΔP|", "n_excluded": "excluded",
         "n": "trajectories", "status_flags": "flags"}


def _table(table_id: str, columns) -> dash_table.DataTable:
    return dash_table.DataTable(id=table_id, columns=[{"name": NAMES.get(c, c), "id": c} for c in columns], data=[],
                                sort_action="native", page_size=12, style_table={"overflowX": "auto"},
                                style_cell={"fontFamily": "monospace", "fontSize": 13, "maxWidth": "40em",
                                            "whiteSpace": "normal", "textAlign": "left"})


layout = html.Div([
    html.H2("Integration quality"),
    html.P("Per group, the worst of its trajectories: the relative energy error max |E − E₀| / E₀ and the drifts of "
           "the angular and linear momenta, which the kernel checks every 100 sample points.  A symplectic integrator "
           "keeps the energy error bounded (for symplectic Euler about ω dt / 2, ω = √3), so it compares time steps "
           "and integrators; L and P are conserved by the scheme and drift by round-off only.  Trajectories above the "
           "dashed thresholds (or whose state became non-finite, or that turned too fast near a collision to be "
           "followed) are excluded from every statistic, each counted in its group's n_excluded."),
    html.Div(components.csv_button("iq", "Download the groups' quality (CSV)"), className="controls"),
    html.Div(id="iq-message"),
    components.graph("iq-energy", "energy_error"),
    components.graph("iq-drift", "momentum_drift"),
    html.H3("The worst groups"),
    _table("iq-groups", GROUP_COLUMNS),
    html.H3("Excluded trajectories"),
    html.Div(id="iq-excluded-message"),
    _table("iq-excluded", EXCLUDED_COLUMNS),
    dcc.Location(id="iq-location", refresh=True),
])


def _quality(refs):
    """The per-group quality of the selected runs (default: the latest with a trajectories table), each
    row with its ``run`` and ``scheme`` (the run's label or reference, integrator, dt and precision),
    and their excluded trajectories."""
    refs = state.selected(refs, "trajectories")
    data = state.data()
    groups, bad = [], []
    for ref in refs:
        t = data.table(ref, "trajectories")
        if t is None or t.empty:
            continue
        m = data.manifest(ref)
        scheme = f"{m.label or ref} ({m.variant})"
        try:
            groups.append(quality.per_group(t).assign(run=ref, scheme=scheme))
            bad.append(quality.excluded(t).assign(run=ref))
        except ValueError as e:
            raise StoreError(f"{ref}: {e}") from e
    concat = lambda parts: pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()  # noqa: E731
    return concat(groups), concat(bad), refs


def _rows(df: pd.DataFrame, columns) -> list[dict]:
    cols = [c for c in columns if c in df]
    return df[cols].fillna("").to_dict("records")  # full precision: drifts of 1e-16 are not zeros


@callback(Output("iq-energy", "figure"), Output("iq-drift", "figure"), Output("iq-groups", "data"),
          Output("iq-excluded", "data"), Output("iq-message", "children"), Output("iq-excluded-message", "children"),
          Input("selected-runs", "data"), Input("poll", "n_intervals"), components.watch_drawn("iq-energy"))
def update(refs, _, drawn):
    if state.unchanged_on_poll(refs, drawn):
        raise PreventUpdate
    try:
        groups, bad, refs = _quality(refs)
    except StoreError as e:
        return figures.empty_figure(str(e)), figures.empty_figure(str(e)), [], [], str(e), ""
    if groups.empty:
        msg = "No trajectories table in the selected runs (still running, failed, or the store is empty)."
        return figures.empty_figure(msg), figures.empty_figure(msg), [], [], msg, ""
    worst = groups.sort_values("energy_error_rel_max", ascending=False).head(MAX_ROWS)
    n_bad = len(bad)
    counts = (bad.status_flags.str.split(", ").explode().value_counts() if n_bad else pd.Series(dtype=int))
    said = (f"{n_bad} of {int(groups.n.sum())} trajectories excluded: "
            + "; ".join(f"{n} {flag}" for flag, n in counts.items())
            + (f" (the first {MAX_ROWS} listed)" if n_bad > MAX_ROWS else "")) if n_bad else \
        f"No trajectory excluded: all {int(groups.n.sum())} entered the statistics."
    message = (f"runs: {', '.join(refs)}; {len(groups)} groups; the table lists the "
               f"{min(len(groups), MAX_ROWS)} with the largest energy error; click a point to open its group")
    return (state.hold(figures.energy_error_figure(groups), refs), state.hold(figures.drift_figure(groups), refs),
            _rows(worst, GROUP_COLUMNS), _rows(bad.head(MAX_ROWS), EXCLUDED_COLUMNS),
            html.Span(message, id="iq-runs"), html.Span(said, id="iq-excluded-count"))


components.name_exports({"iq-energy": "energy_error", "iq-drift": "momentum_drift"},
                        lambda refs: state.selected(refs, "trajectories"), Input("selected-runs", "data"))
components.csv_download("iq", lambda refs: (_quality(refs)[0],
                                            components.export_name("integration", state.selected(refs, "trajectories"))),
                        State("selected-runs", "data"))


@callback(Output("iq-location", "href"), Input("iq-energy", "clickData"), Input("iq-drift", "clickData"),
          prevent_initial_call=True)
def open_group(*clicks):
    from dash import ctx

    return state.group_page(ctx.triggered[0]["value"] if ctx.triggered else None)
