"""The store the running app reads (set once by create_app), and the default run selection."""
from __future__ import annotations

from .data import Data, StoreError, parse_run_ref

_data: Data | None = None


def set_store(root) -> None:
    global _data
    _data = Data(root)


def data() -> Data:
    return _data


FINAL_REDRAW_S = 30.0
"""After a run completes, polls keep redrawing its views this long (ten polls), so a page that showed
it running draws its final tables; the zoom survives (:func:`hold`)."""


def unchanged_on_poll(refs, drawn="drawn") -> bool:
    """True when the callback was fired by the poll alone and the runs it shows completed more than
    FINAL_REDRAW_S ago: the figure would be redrawn identically, so the callback should not update.
    (Judged by completion alone, the poll that first saw a run complete stopped, and a page that had
    shown it running stayed on "No summary table".)  A call that a control fired in the same batch as a
    poll (Dash merges them: both are in ``ctx.triggered``) draws: skipping it lost the page's first
    drawing, and every later poll of a settled run skipped too.  ``drawn`` is what the browser shows
    (components.watch_drawn; None: nothing yet): a poll never skips while the page has drawn nothing,
    because a first call slower than the poll interval is superseded by the poll's call, whose answer
    Dash applies instead (under load, the page then never drew)."""
    from dash import ctx

    return (drawn is not None and set(ctx.triggered_prop_ids) == {"poll.n_intervals"}
            and _data.settled(selected(refs), FINAL_REDRAW_S))


def hold(fig, refs, *keys):
    """Set the figure's ``uirevision`` to the runs (and ``keys``) it shows, so a redraw of the same view
    (a poll while a run is writing) keeps the user's zoom, pan and hidden traces; another run or key
    resets them."""
    return fig.update_layout(uirevision="|".join([*map(str, refs or []), *map(str, keys)]))


MAX_SELECTED = 50
"""Runs one view shows at most (an address naming a run thousands of times is cut to its distinct first)."""


def selected(refs, table: str = "summary") -> list[str]:
    """Valid run references from the selection, each once, at most MAX_SELECTED; by default the latest
    run that has ``table`` (the one the page needs: a Poincare page defaults to the latest run with
    sections)."""
    out = []
    for ref in refs if isinstance(refs, (list, tuple)) else []:
        try:
            parse_run_ref(ref)
        except ValueError:
            continue
        if ref not in out:
            out.append(ref)
        if len(out) == MAX_SELECTED:
            break
    if out:
        return out
    cat = _data.catalogue()
    cat = cat[cat.tables.str.contains(table, na=False)].sort_values("run_id")
    return [f"{cat.iloc[-1].study}/{cat.iloc[-1].run_id}"] if len(cat) else []


def url_run(url, refs, table: str = "summary") -> str | None:
    """The run a page with a ``?run=STUDY/RUN_ID`` URL shows: the URL's (refused unless it is a run
    reference), else the first selected run or the default for ``table`` (:func:`selected`)."""
    if url and url.get("run"):
        parse_run_ref(url["run"])
        return url["run"]
    refs = selected(refs, table)
    return refs[0] if refs else None


def url_group(url) -> int | None:
    """The group an address names (``group=G``), None if it names none; StoreError unless G is a whole
    number."""
    text = (url or {}).get("group")
    if text is None or text == "":
        return None
    try:
        return int(str(text))
    except ValueError:
        raise StoreError(f"group must be a whole number; got {str(text)[:40]!r}") from None


MAX_BRUSHED = 5000
"""Groups one brush carries at most (a box over a million-group alpha(E) keeps its first)."""


def brushed(selection) -> list[list]:
    """The groups of a box or lasso selection on alpha(E) or D(E) (a graph's ``selectedData``) as [run,
    group] pairs, each once, for the ``brushed-groups`` store that nu vs alpha and the phase map
    highlight; [] for no selection (a double click clears it) or points without a group."""
    out, seen = [], set()
    for point in (selection or {}).get("points", []):
        custom = point.get("customdata")
        if not isinstance(custom, (list, tuple)) or len(custom) < 2:
            continue
        try:
            run, group = str(custom[1]), int(custom[0])
            parse_run_ref(run)
        except (TypeError, ValueError):
            continue
        if (run, group) not in seen:
            seen.add((run, group))
            out.append([run, group])
        if len(out) == MAX_BRUSHED:
            break
    return out


def brushed_mask(summary, brush, ref: str | None = None):
    """Which rows of ``summary`` are groups of a ``brushed-groups`` value: matched on the rows' ``run``
    column (several runs), else as groups of run ``ref``.  All False without a brush."""
    import pandas as pd

    pairs = {(str(r), int(g)) for r, g in (brush or [])}
    if summary.empty or not pairs:
        return pd.Series(False, index=summary.index)
    runs = summary["run"].astype(str) if "run" in summary else pd.Series(ref, index=summary.index)
    return pd.Series([(r, int(g)) in pairs for r, g in zip(runs, summary.group)], index=summary.index)


def group_page(click) -> str:
    """The address of the "MSD and bouts" page of the point in a graph's ``clickData`` (points carry
    customdata (group, run)); PreventUpdate for a point without a group (a median per energy)."""
    from dash.exceptions import PreventUpdate

    point = (click or {}).get("points", [{}])[0]
    if "customdata" not in point:
        raise PreventUpdate
    group, run = point["customdata"][:2]
    return f"/group?run={run}&group={int(group)}"
