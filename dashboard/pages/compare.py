"""Two runs of the same groups compared: what their settings differ in, and the difference of alpha (or
D, nu) per group with its uncertainty (engine.comparison; the robustness question of the SI
Methods: another dt, integrator, precision or estimator setting).
``/compare?a=STUDY/RUN_ID&b=STUDY/RUN_ID&statistic=nu`` opens a given pair and statistic."""
import dash
from dash import Input, Output, State, callback, dcc, html

from dashboard import components, figures, state
from dashboard.data import StoreError
from engine import comparison

dash.register_page(__name__, path="/compare", name="Compare runs", order=7)

STATISTICS = ("alpha", "D", "nu")
"""What can be compared: each has a 95% interval (``_lo``, ``_hi``) in the summary (lambda has none: the
summary keeps its group mean only)."""
COLUMNS = ("group", "energy") + tuple(f"{c}{s}" for c in STATISTICS for s in ("", "_lo", "_hi", "_sys"))
RECENT = 200
"""Runs the default pair is chosen among (the latest)."""


def layout(a=None, b=None, statistic="alpha", **_):
    return html.Div([
        html.H2("Compare two runs of the same groups"),
        html.P("Δ = b − a per group, with its 95% half-width from the two bootstrap intervals, each widened by its "
               "window systematic where it has one (α_sys; read as Gaussian and independent: conservative, since both "
               "runs share the window's curvature).  Red points differ: their widened intervals do not overlap (and, "
               f"for the exponents α and ν, |Δ| > {comparison.TIE:g}).  Click a point to open the group in run b."),
        dcc.Store(id="cmp-url", data={"a": a, "b": b}),
        html.Div([html.Label(["a ", dcc.Dropdown(id="cmp-a", style={"width": "30em"})], className="inline-control"),
                  html.Label(["b ", dcc.Dropdown(id="cmp-b", style={"width": "30em"})], className="inline-control"),
                  html.Label(["statistic ", dcc.Dropdown(id="cmp-statistic", options=[
                      {"label": figures.symbol(c), "value": c} for c in STATISTICS],
                      value=statistic if statistic in STATISTICS else "alpha", clearable=False,
                      style={"width": "14em"})], className="inline-control"),
                  components.csv_button("cmp")], className="controls"),
        html.Div(id="cmp-settings"),
        html.Div(id="cmp-message"),
        components.graph("cmp-graph", "compare"),
        dcc.Location(id="cmp-location", refresh=True),
    ])


def _same_groups(m) -> str:
    """What fixes a run's groups (its model and initial conditions): two runs with the same key pair up."""
    return repr((m.study.get("model"), m.study.get("initial")))


def default_pair(refs: list[str], manifest) -> tuple[str | None, str | None]:
    """A reference and a variant: the latest run b that has an earlier run a of the same groups (same
    model and initial conditions) run with other settings (another fingerprint), a the latest such;
    never two identical runs.  Else the two latest runs of one study, else the two latest runs.
    ``refs`` oldest first; ``manifest(ref)`` reads a run's manifest."""
    recent = refs[-RECENT:]
    manifests = {}
    for ref in recent:
        try:
            manifests[ref] = manifest(ref)
        except (StoreError, ValueError):
            continue
    for j in range(len(recent) - 1, 0, -1):
        b = manifests.get(recent[j])
        if b is None:
            continue
        for i in range(j - 1, -1, -1):
            a = manifests.get(recent[i])
            if a is not None and _same_groups(a) == _same_groups(b) and a.fingerprint != b.fingerprint:
                return recent[i], recent[j]
    by_study: dict[str, list[str]] = {}
    for ref in refs:
        by_study.setdefault(ref.split("/")[0], []).append(ref)
    pairs = [v[-2:] for v in by_study.values() if len(v) >= 2]
    if pairs:
        return tuple(max(pairs, key=lambda p: p[1].split("/")[1]))
    return (refs[-2], refs[-1]) if len(refs) >= 2 else (refs[-1] if refs else None, None)


@callback(Output("cmp-a", "options"), Output("cmp-b", "options"), Output("cmp-a", "value"), Output("cmp-b", "value"),
          Input("cmp-url", "data"), Input("selected-runs", "data"))
def runs(url, selected):
    cat = state.data().catalogue()
    cat = cat[cat.tables.str.contains("summary", na=False)].sort_values("run_id")
    refs = [f"{s}/{r}" for s, r in zip(cat.study, cat.run_id)]
    labels = dict(zip(refs, cat.label.fillna("")))
    options = [{"label": f"{r} {labels[r]}".strip(), "value": r} for r in refs]
    wanted = [v for v in ((url or {}).get("a"), (url or {}).get("b")) if v in refs]
    chosen = [r for r in (selected or []) if r in refs]
    a, b = wanted if len(wanted) == 2 else (chosen[:2] if len(chosen) >= 2 else
                                            default_pair(refs, state.data().manifest))
    return options, options, a, b


def _pairs(a, b, column="alpha"):
    data = state.data()  # Data.table refuses anything but run references
    return comparison.paired(data.table(a, "summary", COLUMNS), data.table(b, "summary", COLUMNS), column)


def settings_table(a, b) -> html.Div:
    """The settings a and b were run with that differ (engine.comparison.settings_diff), as a table."""
    data = state.data()
    ma, mb = data.manifest(a), data.manifest(b)
    diff = comparison.settings_diff(ma.study, mb.study)
    text = lambda v: "not set" if v is None else str(v)  # noqa: E731
    if not diff:
        return html.P("a and b were run with the same settings: an identical rerun (their tables agree to the bit on "
                      "one machine type).", id="cmp-same")
    return html.Div([html.P(f"What a ({ma.variant}) and b ({mb.variant}) set differently:"),
                     html.Table([html.Thead(html.Tr([html.Th("setting"), html.Th("a"), html.Th("b")])),
                                 html.Tbody([html.Tr([html.Td(k), html.Td(text(va)), html.Td(text(vb))])
                                             for k, va, vb in diff])], id="cmp-diff", className="settings-diff")])


@callback(Output("cmp-graph", "figure"), Output("cmp-message", "children"), Output("cmp-settings", "children"),
          Input("cmp-a", "value"), Input("cmp-b", "value"), Input("cmp-statistic", "value"))
def update(a, b, column):
    if not a or not b:
        return figures.empty_figure("choose two runs with a summary"), "", ""
    if a == b:
        return figures.empty_figure("choose two different runs"), "", ""
    try:
        settings = settings_table(a, b)
    except StoreError as e:
        return figures.empty_figure(str(e)), f"cannot compare: {e}", ""
    try:
        pairs = _pairs(a, b, column)
    except (StoreError, ValueError) as e:
        return figures.empty_figure(str(e)), f"cannot compare: {e}", settings
    return (state.hold(figures.comparison_figure(pairs, ("a", "b"), column, run=b), [a, b], column),
            html.Span(f"a = {a}, b = {b}: {comparison.verdict(pairs, column)}", id="cmp-verdict"), settings)


components.name_exports({"cmp-graph": "compare"}, lambda a, b: [a, b], Input("cmp-a", "value"), Input("cmp-b", "value"))
components.csv_download("cmp", lambda a, b, column: (_pairs(a, b, column) if a and b and a != b else None,
                                                     components.export_name(f"compare_{column}", [a, b])),
                        State("cmp-a", "value"), State("cmp-b", "value"), State("cmp-statistic", "value"))


@callback(Output("cmp-location", "href"), Input("cmp-graph", "clickData"), prevent_initial_call=True)
def open_group(click):
    return state.group_page(click)
