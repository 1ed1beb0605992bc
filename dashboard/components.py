"""Pieces every page is built from: a figure with a loading state and a meaningful export name, and a
button that downloads the data behind a page as CSV."""
from __future__ import annotations

import re

import pandas as pd
from dash import Input, Output, callback, dcc, html
from dash.exceptions import PreventUpdate

from .data import StoreError

LOADING_DELAY_MS = 300
"""A figure shows the loading spinner only when its callback takes longer than this."""


def export_name(figure: str, refs=()) -> str:
    """A file name for a figure or table: threebody_FIGURE_STUDY_RUNID (the first run; "+N" more)."""
    refs = [r for r in (refs or []) if r]
    runs = "_".join(refs[:1]).replace("/", "_") + (f"+{len(refs) - 1}" if len(refs) > 1 else "")
    return re.sub(r"[^A-Za-z0-9_.+-]", "-", "_".join(p for p in ("threebody", figure, runs) if p))


def config(figure: str, refs=()) -> dict:
    """A dcc.Graph config whose camera button saves an SVG (vector, for papers) named by export_name."""
    return {"displaylogo": False, "toImageButtonOptions": {"format": "svg", "filename": export_name(figure, refs),
                                                           "scale": 2}}


def graph(graph_id: str, figure: str, **style) -> dcc.Loading:
    """A dcc.Graph inside a dcc.Loading (a spinner while its callback runs), exported as ``figure``."""
    return dcc.Loading(dcc.Graph(id=graph_id, config=config(figure)), delay_show=LOADING_DELAY_MS,
                       parent_style=style or None)


def name_exports(graphs: dict[str, str], runs, *inputs) -> None:
    """Register the callback that names each graph's SVG export after the runs it shows: ``graphs`` maps
    graph ids to figure names, ``runs(*values)`` gives the run references from the ``inputs``' values."""
    @callback(*[Output(g, "config") for g in graphs], *inputs)
    def _name(*values):
        try:
            refs = runs(*values)
        except (StoreError, ValueError):
            refs = []
        return [config(name, refs) for name in graphs.values()]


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
