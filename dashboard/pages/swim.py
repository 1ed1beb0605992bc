"""The swim on a sphere (runs of the spherical model): the swimmer's exponent against energy beside the
orientation's, pooled over each energy's independent states (engine.pooling), and the swim MSD of every
energy with its saturation.  A run that kept a series links to the Trajectory page, which draws the
swimmer's path on the sphere."""
import dash
import pandas as pd
from dash import Input, Output, callback, dcc, html
from dash.exceptions import PreventUpdate

from dashboard import components, figures, state
from dashboard.data import StoreError
from engine.pooling import pool_by_energy

dash.register_page(__name__, path="/swim", name="Swim (sphere)", order=9)

GRAPHS = {"swim-alpha": "swim_alpha", "swim-msd": "swim_msd"}
N_BOOT = 200

layout = html.Div([
    html.H2("The swim on a sphere"),
    html.P("Runs of the spherical model (model.geometry = \"sphere\"): the swimmer's geodesic displacement. "
           "Each energy's states are pooled into one ensemble; intervals are 95% bootstrap over the states."),
    html.Div(id="swim-message"),
    components.graph("swim-alpha", "swim_alpha"),
    components.graph("swim-msd", "swim_msd"),
    html.Div(id="swim-paths"),
])


def _pooled(ref):
    """(swim pooled, orientation pooled, curves, radius) of one run; None where it has no swim table."""
    data = state.data()
    summary, swim = data.table(ref, "summary", ("group", "energy")), data.table(ref, "swim")
    if summary is None or swim is None or swim.empty:
        return None
    manifest = data.manifest(ref)
    window = tuple(manifest.observable("swim")["fit_window"])
    pooled = pool_by_energy(summary, swim, window, N_BOOT).assign(radius=manifest.radius)
    msd, msd_cfg = data.table(ref, "msd"), manifest.observable("msd")
    orientation = (pool_by_energy(summary, msd, tuple(msd_cfg["fit_window"]), N_BOOT)
                   .assign(radius=manifest.radius) if msd is not None and msd_cfg else pd.DataFrame())
    energy = summary.set_index("group").energy.round(9)  # one curve per energy, as engine.pooling pools them
    curves = swim.assign(energy=energy.reindex(swim.group).to_numpy()).groupby(["energy", "lag"], as_index=False).msd.mean()
    return pooled, orientation, curves, manifest.radius


@callback(*[Output(g, "figure") for g in GRAPHS], Output("swim-message", "children"), Output("swim-paths", "children"),
          Input("selected-runs", "data"), Input("poll", "n_intervals"), components.watch_drawn("swim-alpha"))
def update(refs, _, drawn):
    if state.unchanged_on_poll(refs, drawn):
        raise PreventUpdate
    try:
        refs = state.selected(refs, "swim")
        found = {ref: p for ref in refs if (p := _pooled(ref)) is not None}
    except StoreError as e:
        msg = figures.empty_figure(f"refused: {e}")
        return msg, msg, f"refused: {e}", None
    if not found:
        msg = figures.empty_figure("no run of the spherical model selected")
        return msg, msg, "Select a run with a swim table (a study with model.geometry = \"sphere\" and [observe.swim]).", None
    swim = pd.concat([p[0] for p in found.values()], ignore_index=True)
    orientation = pd.concat([p[1] for p in found.values()], ignore_index=True)
    first = next(iter(found))
    _, _, curves, radius = found[first]
    links = [dcc.Link(f"the swimmer's path: {ref}", href=f"/trajectory?run={ref}") for ref in found
             if state.data().has_table(ref, "series")]
    text = f"{len(found)} run(s); the MSD curves are those of {first} (R = {radius:g})"
    return (state.hold(figures.swim_alpha_figure(swim, orientation), list(found)),
            state.hold(figures.swim_msd_figure(curves, radius), [first]), text,
            html.Ul([html.Li(link) for link in links]) if links else None)


components.name_exports(GRAPHS, lambda refs: state.selected(refs, "swim"), Input("selected-runs", "data"))
