"""Pieces every page is built from: a figure with a loading state and a meaningful export name, and a
button that downloads the data behind a page as CSV."""
from __future__ import annotations

import json
import re

import pandas as pd
from dash import Input, Output, State, callback, clientside_callback, dcc, html
from dash.exceptions import PreventUpdate

from .data import StoreError

LOADING_DELAY_MS = 300
"""A figure shows the loading spinner only when its callback takes longer than this."""


def export_name(figure: str, refs=()) -> str:
    """A file name for a figure or table: threebody_FIGURE_STUDY_RUNID (the first run; "+N" more)."""
    refs = [r for r in (refs or []) if r]
    runs = "_".join(refs[:1]).replace("/", "_") + (f"+{len(refs) - 1}" if len(refs) > 1 else "")
    return re.sub(r"[^A-Za-z0-9_.+-]", "-", "_".join(p for p in ("threebody", figure, runs) if p))


IMAGE_FORMATS = ("svg", "png")
"""What a figure's camera button saves: SVG (vector, for a paper; the default) or PNG (at twice the
screen's resolution); chosen once for every page in the navigation bar."""


def config(figure: str, refs=(), image_format: str = "svg") -> dict:
    """A dcc.Graph config whose camera button saves an ``image_format`` file named by export_name."""
    image_format = image_format if image_format in IMAGE_FORMATS else IMAGE_FORMATS[0]
    return {"displaylogo": False, "toImageButtonOptions": {"format": image_format,
                                                           "filename": export_name(figure, refs), "scale": 2}}


def graph(graph_id: str, figure: str, **style) -> dcc.Loading:
    """A dcc.Graph inside a dcc.Loading (a spinner while its callback runs), exported as ``figure``, with
    the store ``<graph_id>-drawn`` that :func:`watch_drawn` keeps (what the browser has drawn)."""
    return dcc.Loading([dcc.Graph(id=graph_id, config=config(figure)), dcc.Store(id=f"{graph_id}-drawn")],
                       delay_show=LOADING_DELAY_MS, parent_style=style or None)


def watch_drawn(graph_id: str) -> State:
    """Keep ``<graph_id>-drawn`` at the uirevision of the figure the browser shows ("drawn" without one;
    None while it shows nothing), in the browser, and return it as a State for the graph's callback, so
    that a poll skips a redraw only once a figure is on the page (dashboard.state.unchanged_on_poll).
    Call once per graph, at module level."""
    clientside_callback(
        """function(fig) {
            if (!fig || !fig.data || !fig.data.length) return null;
            return (fig.layout && fig.layout.uirevision) || 'drawn';
        }""", Output(f"{graph_id}-drawn", "data"), Input(graph_id, "figure"))
    return State(f"{graph_id}-drawn", "data")


def name_exports(graphs: dict[str, str], runs, *inputs) -> None:
    """Register the callback that names each graph's image export after the runs it shows, in the format
    chosen in the navigation bar (``image-format``): ``graphs`` maps graph ids to figure names,
    ``runs(*values)`` gives the run references from the ``inputs``' values."""
    @callback(*[Output(g, "config") for g in graphs], *inputs, Input("image-format", "value"))
    def _name(*values):
        *values, image_format = values
        try:
            refs = runs(*values)
        except (StoreError, ValueError):
            refs = []
        configs = [config(name, refs, image_format) for name in graphs.values()]
        return configs if len(configs) > 1 else configs[0]  # one Output takes the value itself

    for graph_id in graphs:  # dcc.Graph replots only for a new figure: apply a new config to the plot now
        clientside_callback(f"""function(config) {{
            const el = document.querySelector({json.dumps('#' + graph_id + ' .js-plotly-plot')});
            if (el && el.data && el.layout) Plotly.react(el, el.data, el.layout, config);
        }}""", Input(graph_id, "config"), prevent_initial_call=True)


def csv_button(prefix: str, text: str = "Download data (CSV)") -> html.Span:
    """A button ``PREFIX-csv-button`` and its dcc.Download ``PREFIX-csv``."""
    return html.Span([html.Button(text, id=f"{prefix}-csv-button", className="export", n_clicks=0),
                      dcc.Download(id=f"{prefix}-csv")])


def csv_download(prefix: str, table, *states) -> None:
    """Register the download of button ``PREFIX-csv-button``: ``table(*values)`` of the ``states``
    returns (DataFrame, name); the file is NAME.csv with every row and column of the frame."""
    @callback(Output(f"{prefix}-csv", "data"), Input(f"{prefix}-csv-button", "n_clicks"), *states,
              prevent_initial_call=True)
    def _download(clicks, *values):
        if not clicks:
            raise PreventUpdate
        df, name = table(*values)
        if df is None or (isinstance(df, pd.DataFrame) and df.empty):
            raise PreventUpdate
        return dcc.send_data_frame(df.to_csv, f"{name}.csv", index=False)
