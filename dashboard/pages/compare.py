"""Two runs of the same groups compared: the difference of alpha per group with its uncertainty
(engine.comparison; the robustness question of the SI Methods: another dt, integrator, precision or
estimator setting).  ``/compare?a=STUDY/RUN_ID&b=STUDY/RUN_ID`` opens a given pair."""
import dash
from dash import Input, Output, State, callback, dcc, html

from dashboard import components, figures, state
from dashboard.data import StoreError
from engine import comparison

dash.register_page(__name__, path="/compare", name="Compare runs", order=7)

COLUMNS = ("group", "energy", "alpha", "alpha_lo", "alpha_hi", "alpha_sys")


def layout(a=None, b=None, **_):
    return html.Div([
        html.H2("Compare two runs of the same groups"),
        html.P("Δα = α(b) − α(a) per group, with its 95% half-width from the two bootstrap intervals, each widened by "
               "its window systematic α_sys (read as Gaussian and independent: conservative, since both runs share the "
               "window's curvature).  Red points differ: their widened intervals do not overlap and |Δα| > "
               f"{comparison.TIE:g}."),
        dcc.Store(id="cmp-url", data={"a": a, "b": b}),
        html.Div([html.Label(["a ", dcc.Dropdown(id="cmp-a", style={"width": "30em"})], className="inline-control"),
                  html.Label(["b ", dcc.Dropdown(id="cmp-b", style={"width": "30em"})], className="inline-control"),
                  components.csv_button("cmp")], className="controls"),
        html.Div(id="cmp-message"),
        components.graph("cmp-graph", "compare"),
    ])


def _default_pair(refs: list[str]) -> tuple[str | None, str | None]:
    """The two latest runs of one study (the usual comparison: one study rerun with --set), else the
    two latest runs."""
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
    a, b = wanted if len(wanted) == 2 else (chosen[:2] if len(chosen) >= 2 else _default_pair(refs))
    return options, options, a, b


def _pairs(a, b):
    data = state.data()  # Data.table refuses anything but run references
    return comparison.paired(data.table(a, "summary", COLUMNS), data.table(b, "summary", COLUMNS))


@callback(Output("cmp-graph", "figure"), Output("cmp-message", "children"), Input("cmp-a", "value"),
          Input("cmp-b", "value"))
def update(a, b):
    if not a or not b:
        return figures.empty_figure("choose two runs with a summary"), ""
    if a == b:
        return figures.empty_figure("choose two different runs"), ""
    try:
        pairs = _pairs(a, b)
    except (StoreError, ValueError) as e:
        return figures.empty_figure(str(e)), f"cannot compare: {e}"
    return (state.hold(figures.comparison_figure(pairs, ("a", "b")), [a, b]),
            html.Span(f"a = {a}, b = {b}: {comparison.verdict(pairs)}", id="cmp-verdict"))


components.name_exports({"cmp-graph": "compare"}, lambda a, b: [a, b], Input("cmp-a", "value"), Input("cmp-b", "value"))
components.csv_download("cmp", lambda a, b: (_pairs(a, b) if a and b and a != b else None,
                                             components.export_name("compare", [a, b])),
                        State("cmp-a", "value"), State("cmp-b", "value"))
