"""Atlas: the motion classes of the microcanonical energy shell against E, the distribution of alpha per
energy, alpha against lambda, the alpha-coloured Poincare section at a chosen energy, and the alpha map
on the section's own coordinates, where a box queues the region at a finer resolution (dashboard.refine)
(docs/atlas.md).  ``/atlas?run=STUDY/RUN_ID`` opens a given run."""
import dash
from dash import Input, Output, State, callback, dcc, html
from dash.exceptions import PreventUpdate

from dashboard import components, figures, refine, state
from dashboard.data import StoreError
from engine import atlas, regimes

dash.register_page(__name__, path="/atlas", name="Atlas", order=4.5)

SHELL_FAMILIES = ("microcanonical", "energy_shell")
DEFAULT_ENERGY = 0.5
"""The section shown first: the energy nearest the middle of the Levy-walk band, where islands and sea meet."""
SECTION_FAMILIES = ("section",)
CLASSES_TEXT = (f"Classes (engine.regimes, shared with the report): ballistic alpha >= {regimes.BALLISTIC_FROM:g}, "
                f"Levy-like {1 + regimes.DIFFUSIVE_WITHIN:g} < alpha < {regimes.BALLISTIC_FROM:g}, diffusive "
                f"|alpha - 1| <= {regimes.DIFFUSIVE_WITHIN:g}, non-rotating alpha < {regimes.NON_ROTATING_ALPHA:g} with "
                f"an rms turn under pi; regular orbits have lambda < {regimes.REGULAR_FACTOR:g} ln(T)/T.  Intervals: 95% "
                "Clopper-Pearson.  Click a point or a section bin to open its MSD and bouts.")


def layout(run=None, **_):
    return html.Div([
        html.H2("Atlas of the energy shell"),
        html.P(CLASSES_TEXT, style={"maxWidth": "70em"}),
        dcc.Store(id="at-url", data={"run": run}),
        html.Div([dcc.Dropdown(id="at-run", placeholder="microcanonical run", style={"width": "40em"}),
                  components.csv_button("at", "Download the classified samples (CSV)")], className="controls"),
        html.Div(id="at-message"),
        components.graph("at-fractions", "atlas_fractions"),
        html.Div([components.graph("at-violin", "atlas_alpha", flex=1),
                  components.graph("at-lyapunov", "atlas_alpha_lyapunov", flex=1)], style={"display": "flex"}),
        html.Div([dcc.Dropdown(id="at-energy", placeholder="energy of the section", style={"width": "14em"}),
                  dcc.RadioItems(id="at-colour", options=["alpha", "lyapunov"], value="alpha", inline=True)],
                 style={"display": "flex", "gap": "1em", "alignItems": "center"}),
        components.graph("at-section", "atlas_section"),
        html.H3("α on the section's coordinates"),
        dcc.Dropdown(id="at-map-run", placeholder="section-grid run", style={"width": "40em"}),
        *refine.controls("at-map"),
        components.graph("at-map", "atlas_section_map"),
        dcc.Location(id="at-location", refresh=True),
    ])


def _runs(families) -> list[str]:
    """Runs with a summary whose study draws its states from one of ``families``, oldest first."""
    data = state.data()
    cat = data.catalogue()
    cat = cat[cat.tables.str.contains("summary", na=False)].sort_values("run_id")
    out = []
    for study, run_id in zip(cat.study, cat.run_id):
        ref = f"{study}/{run_id}"
        try:
            family = data.manifest(ref).family
        except StoreError:
            continue
        if family in families:
            out.append(ref)
    return out


@callback(Output("at-run", "options"), Output("at-run", "value"), Output("at-map-run", "options"),
          Output("at-map-run", "value"), Input("at-url", "data"))
def runs(url):
    shell, grid = _runs(SHELL_FAMILIES), _runs(SECTION_FAMILIES)
    wanted = (url or {}).get("run")
    return (shell, wanted if wanted in shell else (shell[-1] if shell else None),
            grid, wanted if wanted in grid else (grid[-1] if grid else None))


def _table(ref):
    """The run's classified summary (engine.atlas.classified) and its duration T."""
    data = state.data()
    duration = float(data.manifest(ref).duration)
    return atlas.classified(data.table(ref, "summary"), duration).assign(run=ref), duration


@callback(Output("at-fractions", "figure"), Output("at-violin", "figure"), Output("at-lyapunov", "figure"),
          Output("at-energy", "options"), Output("at-energy", "value"), Output("at-message", "children"),
          Input("at-run", "value"), Input("poll", "n_intervals"), State("at-energy", "value"),
          components.watch_drawn("at-fractions"))
def update(ref, _, energy, drawn):
    if state.unchanged_on_poll([ref] if ref else [], drawn):
        raise PreventUpdate
    if not ref:
        msg = figures.empty_figure("no microcanonical run in the store: threebody run studies/atlas_cpu.toml")
        return msg, msg, msg, [], None, ""
    try:
        table, duration = _table(ref)
    except (StoreError, ValueError) as e:
        msg = figures.empty_figure(f"refused: {e}")
        return msg, msg, msg, [], None, str(e)
    eta2, lo, hi, n = atlas.energy_explains(table, n_boot=200)
    energies = sorted(table.shell_energy.unique())
    pick = energy if energy in energies else min(energies, key=lambda e: abs(e - DEFAULT_ENERGY))
    figs = (figures.regime_fractions_figure(atlas.regime_fractions(table)),
            figures.alpha_distribution_figure(table), figures.alpha_lyapunov_figure(table, regimes.regular_bound(duration)))
    return (*(state.hold(f, [ref]) for f in figs), [{"label": f"E = {e:.4g}", "value": e} for e in energies], pick,
            f"{ref}: {len(table)} samples at {len(energies)} energies; the energy explains eta^2 = {eta2:.3f} "
            f"[{lo:.3f}, {hi:.3f}] of alpha's variance ({n} rotating samples)")


@callback(Output("at-section", "figure"), Input("at-run", "value"), Input("at-energy", "value"),
          Input("at-colour", "value"))
def section(ref, energy, colour):
    if not ref or energy is None:
        return figures.empty_figure("choose a run and an energy")
    try:
        points = state.data().table(ref, "poincare", ("group", "J1_over_J2", "psi1"))
        table, _ = _table(ref)
    except (StoreError, ValueError) as e:
        return figures.empty_figure(f"refused: {e}")
    if points is None:
        return figures.empty_figure("this run kept no section crossings: add [observe.poincare] to the study")
    return state.hold(figures.coloured_section_figure(atlas.coloured_crossings(points, table, energy, colour), colour),
                      [ref], energy, colour)


SECTION_AXES = ("J1_over_J2", "psi1")
"""The section map's axes: a box on it refines the section-grid run over these two (dashboard.refine)."""


@callback(Output("at-map", "figure"), Input("at-map-run", "value"), Input("at-map-refinements", "data"))
def section_map(ref, refinements):
    if not ref:
        return figures.empty_figure("no section-grid run in the store: threebody run studies/atlas_section_cpu.toml")
    try:
        summary = state.data().table(ref, "summary")
    except StoreError as e:
        return figures.empty_figure(f"refused: {e}")
    finer = refine.finer(refinements, *SECTION_AXES, "alpha")
    return state.hold(figures.phase_map_figure(summary, *SECTION_AXES, "alpha", finer=finer), [ref])


refine.register("at-map", Input("at-map-run", "value"))


@callback(Output("at-map-refine-message", "children"), Input("at-map", "selectedData"), State("at-map-run", "value"),
          State("at-map-resolution", "value"), prevent_initial_call=True)
def refine_box(selection, ref, num):
    """A box on the section map queues its region of (J1/J2, psi1) at ``num`` x ``num`` points."""
    box = (selection or {}).get("range")
    if not box or not ref:
        raise PreventUpdate
    return refine.queue("at-map", ref, *SECTION_AXES, box, num)


components.name_exports({"at-fractions": "atlas_fractions", "at-violin": "atlas_alpha",
                         "at-lyapunov": "atlas_alpha_lyapunov", "at-section": "atlas_section"}, lambda ref: [ref],
                        Input("at-run", "value"))
components.name_exports({"at-map": "atlas_section_map"}, lambda ref: [ref], Input("at-map-run", "value"))
components.csv_download("at", lambda ref: (_table(ref)[0] if ref else None, components.export_name("atlas", [ref])),
                        State("at-run", "value"))


@callback(Output("at-location", "href"), Input("at-lyapunov", "clickData"), Input("at-section", "clickData"),
          Input("at-map", "clickData"), State("at-run", "value"), State("at-map-run", "value"),
          prevent_initial_call=True)
def open_group(lyap, sec, grid, ref, map_ref):
    from dash import ctx

    click = {"at-lyapunov": lyap, "at-section": sec, "at-map": grid}[ctx.triggered_id]
    point = (click or {}).get("points", [{}])[0]
    group = point.get("customdata")
    if isinstance(group, list):  # (group, run)
        group = group[0]
    if group is None or int(group) < 0:
        raise PreventUpdate
    run = map_ref if ctx.triggered_id == "at-map" else ref
    return f"/group?run={run}&group={int(group)}"
