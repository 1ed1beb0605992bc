"""The reproduction report: every claim of the paper beside our numbers, from stored runs.

``threebody report [RUN ...]`` picks the runs of the paper's studies (``studies/paper_*.toml``), evaluates
the claims of :mod:`reproduction.claims` on their tables, and writes

* a self-contained HTML page (plotly.js inlined once, so it opens without a network), with the claims
  table and the figures behind it, and
* optionally the claims table as Markdown, replacing the block between ``<!-- report:begin -->`` and
  ``<!-- report:end -->`` of an existing file (docs/REPRODUCTION.md) or writing a new file.

Run selection: ``STUDY/RUN_ID`` names one run; ``STUDY`` names every completed run of it.  With no RUN,
every completed run of every CPU-size study a claim module reads (``--full``: the ``*_full`` studies).
Claims that need one run use the latest; the robustness claim compares all runs of its study.

``--paper-size STORE`` evaluates the same claims on the paper-size (``*_full``) runs of a second store
(the repository ships one, data/paper-size: see its README) and sets them beside the CPU-size ones: a
second "ours" column and both verdicts.
"""
from __future__ import annotations

import html
import re
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd
import plotly.graph_objects as go

from engine.store import Store, StoreError

from .claims import AGREES, DISAGREES, NO_DATA, REGISTRY, Run, Runs

ATLAS_STUDY = "atlas"
"""The atlas's claims come from ``atlas_cpu`` (``--full``: ``atlas_gpu``), stored under this key."""


def paper_studies() -> tuple[str, ...]:
    """The CPU-size studies the registered claim modules read (the atlas apart), in registration order."""
    seen = dict.fromkeys(s for home in REGISTRY for s in home.studies if s != ATLAS_STUDY)
    return tuple(seen)


BEGIN, END = "<!-- report:begin -->", "<!-- report:end -->"


@dataclass
class Report:
    claims: list = field(default_factory=list)
    figures: list = field(default_factory=list)  # (title, plotly Figure)
    runs: list = field(default_factory=list)

    @property
    def problems(self) -> list[str]:
        """The damaged tables the claims met (their claims say "no data")."""
        return [p for r in self.runs for p in r.problems]


def select_runs(store: Store, refs: list[str] | None = None, full: bool = False) -> Runs:
    """Runs by paper study (the ``_full`` suffix dropped), oldest first; StoreError for an unknown run."""
    cat = store.catalogue()
    chosen = []
    if refs:
        for ref in refs:
            if "/" in ref:
                study, run_id = store.find_run(ref)
                chosen.append((study, run_id))
            else:
                hit = cat[(cat.study == ref) & (cat.status == "complete")]
                if hit.empty:
                    raise StoreError(f"no completed run of {ref!r} in {store.root}")
                chosen += list(zip(hit.study, hit.run_id))
    else:
        names = {s + ("_full" if full else "") for s in paper_studies()} | {ATLAS_STUDY + ("_gpu" if full else "_cpu")}
        hit = cat[cat.study.isin(names) & (cat.status == "complete")]
        chosen = list(zip(hit.study, hit.run_id))
    out: dict[str, list[Run]] = {}
    for study, run_id in sorted(chosen, key=lambda sr: sr[1]):
        key = ATLAS_STUDY if study in (ATLAS_STUDY + "_cpu", ATLAS_STUDY + "_gpu") else study.removesuffix("_full")
        out.setdefault(key, []).append(Run(study, run_id, store.manifest(study, run_id), store))
    return Runs(out)


def build(runs: Runs) -> Report:
    """Evaluate every registered claim module (reproduction.claims) on ``runs``, in registration order;
    claims without data are listed as such."""
    rep = Report(runs=runs.every())
    for home in REGISTRY:
        rep.claims += home.claims(runs)
        rep.figures += home.figures(runs)
    return rep


# ----------------------------------------------------------------------------- writers

VERDICT_STYLE = {AGREES: "background:#d4edda", DISAGREES: "background:#f8d7da", NO_DATA: "background:#eee"}


def paired(rep: Report, paper: Report | None) -> list[tuple]:
    """Rows (CPU-size claim, paper-size claim or None) matched by topic and the paper's statement, in the
    CPU report's order; paper-size claims without data are left out, those without a CPU twin appended
    as (None, claim)."""
    if paper is None:
        return [(c, None) for c in rep.claims]
    key = lambda c: (c.topic, c.paper)  # noqa: E731
    big = {key(c): c for c in paper.claims if c.verdict != NO_DATA}
    rows = [(c, big.pop(key(c), None)) for c in rep.claims]
    return rows + [(None, c) for c in paper.claims if key(c) in big]


def verdict_counts(claims) -> str:
    counts = pd.Series([c.verdict for c in claims], dtype=object).value_counts()
    return ", ".join(f"{n} {v}" for v, n in counts.items()) or "none"


def to_markdown(rep: Report, paper: Report | None = None) -> str:
    """The claims table (and the runs it came from) as Markdown; with ``paper`` (the paper-size report)
    a second column of our numbers and both verdicts."""
    def cell(x):
        return str(x).replace("|", "\\|").replace("\n", " ")

    def stored(x):  # a string read from a manifest: no markup
        return html.escape(cell(x), quote=False)

    def runs(report):
        return ", ".join(f"`{stored(r.ref)}` ({stored(r.settings)}, {r.manifest.wall_s:.0f} s)" for r in report.runs)

    if paper is None:
        lines = ["| topic | the paper | ours | criterion | verdict |", "|---|---|---|---|---|"]
        lines += [f"| {cell(c.topic)} | {cell(c.paper)} | {cell(c.ours)} | {cell(c.criterion)} | **{c.verdict}** |"
                  for c in rep.claims]
        lines += ["", f"Verdicts: {verdict_counts(rep.claims)}.", "", f"Runs: {runs(rep)}."]
    else:
        lines = ["| topic | the paper | ours, CPU size | ours, paper size | criterion | verdict (CPU / paper size) |",
                 "|---|---|---|---|---|---|"]
        for c, big in paired(rep, paper):
            first = c or big
            lines.append(f"| {cell(first.topic)} | {cell(first.paper)} | {cell(c.ours) if c else ''} | "
                         f"{cell(big.ours) if big else ''} | {cell(first.criterion)} | **{c.verdict if c else '-'}** / "
                         f"**{big.verdict if big else '-'}** |")
        judged = [big for _, big in paired(rep, paper) if big is not None]
        lines += ["", f"Verdicts, CPU size: {verdict_counts(rep.claims)}; paper size: {verdict_counts(judged)}.", "",
                  f"Runs, CPU size: {runs(rep)}.", "", f"Runs, paper size: {runs(paper)}."]
    problems = rep.problems + (paper.problems if paper else [])
    if problems:
        lines += ["", "Damaged tables (their claims say no data): " + "; ".join(stored(p) for p in problems) + "."]
    if cut := cut_down(rep, paper):
        lines += ["", f"**Warning**: {CUT_DOWN} " + "; ".join(stored(c) for c in cut) + "."]
    return "\n".join(lines) + "\n"


CUT_DOWN = "claims are judged on runs cut down by --set from their study files (a smaller ensemble or a shorter T):"


def cut_down(rep: Report, paper: Report | None = None) -> list[str]:
    """One sentence per run of the report made smaller than its study file (reproduction.claims.base.Run.cut_down)."""
    return [c for r in rep.runs + (paper.runs if paper else []) if (c := r.cut_down)]


def write_markdown(rep: Report, path: Path, paper: Report | None = None) -> None:
    """Write the table to a new file ``path``, or replace only the block between the report markers of an
    existing one; an existing file without both markers is left alone (StoreError): it is someone's
    document, not a report."""
    block = f"{BEGIN}\n{to_markdown(rep, paper)}{END}"
    check_markdown_target(path)
    if not path.exists():
        path.write_text(block + "\n")
        return
    path.write_text(re.sub(re.escape(BEGIN) + ".*?" + re.escape(END), lambda _: block, path.read_text(), flags=re.S))


def check_markdown_target(path: Path) -> None:
    """StoreError unless ``path`` is new or holds both report markers."""
    if path.exists() and not ((text := path.read_text()) and BEGIN in text and END in text):
        raise StoreError(f"--markdown {path}: the file exists and has no {BEGIN} ... {END} block to replace; "
                         "add the two markers where the table goes, or name a new file")


def to_html(rep: Report, paper: Report | None = None) -> str:
    """A self-contained page: plotly.js inlined once, every figure embedded; with ``paper`` (the
    paper-size report) its numbers and verdicts beside the CPU-size ones, and its figures after them."""
    def verdict_cell(c):
        return (f"<td style='{VERDICT_STYLE.get(c.verdict, '')}'><b>{html.escape(c.verdict)}</b></td>" if c
                else "<td>-</td>")

    rows = []
    for c, big in paired(rep, paper):
        first = c or big
        rows.append(f"<tr><td>{html.escape(first.topic)}</td><td>{html.escape(first.paper)}</td>"
                    f"<td>{html.escape(c.ours) if c else ''}</td>"
                    + (f"<td>{html.escape(big.ours) if big else ''}</td>" if paper else "")
                    + f"<td>{html.escape(first.criterion)}</td>{verdict_cell(c)}"
                    + (verdict_cell(big) if paper else "")
                    + f"<td><small>{html.escape(', '.join(x.source for x in (c, big) if x and x.source))}</small></td></tr>")
    head = ("<tr><th>topic</th><th>the paper</th><th>ours, CPU size</th><th>ours, paper size</th><th>criterion</th>"
            "<th>verdict, CPU size</th><th>verdict, paper size</th><th>runs</th></tr>" if paper else
            "<tr><th>topic</th><th>the paper</th><th>ours</th><th>criterion</th><th>verdict</th><th>runs</th></tr>")
    figures = rep.figures + ([(f"{title} (paper size)", fig) for title, fig in paper.figures] if paper else [])
    figs = []
    for i, (title, fig) in enumerate(figures):
        fig = go.Figure(fig).update_layout(height=450, title=title)
        figs.append(f"<h3>{html.escape(title)}</h3>" + fig.to_html(full_html=False, include_plotlyjs=(i == 0),
                                                                   config={"displaylogo": False}))
    every = rep.runs + (paper.runs if paper else [])
    runs = "".join(f"<li><code>{html.escape(r.ref)}</code>: {html.escape(r.settings)}, {r.manifest.n_trajectories} "
                   f"trajectories, {r.manifest.wall_s:.0f} s</li>" for r in every)
    problems = rep.problems + (paper.problems if paper else [])
    damaged = ("<p><b>Damaged tables</b> (their claims say no data): " + "; ".join(html.escape(p) for p in problems)
               + "</p>") if problems else ""
    cut = cut_down(rep, paper)
    damaged += (f"<p style='color:#b2182b'><b>Warning</b>: {html.escape(CUT_DOWN)} "
                + "; ".join(html.escape(c) for c in cut) + ".</p>") if cut else ""
    return f"""<!DOCTYPE html><html><head><meta charset="utf-8"><title>threebody: reproduction report</title>
<style>body{{font-family:sans-serif;max-width:1400px;margin:2em auto}} table{{border-collapse:collapse}}
td,th{{border:1px solid #ccc;padding:4px 8px;vertical-align:top;font-size:14px}}</style></head><body>
<h1>Reproduction of Katz-Saporta &amp; Efrati, "Rotational random walk of the harmonic three body system"</h1>
<p>Generated {time.strftime('%Y-%m-%d %H:%M')} by <code>threebody report</code>. Each row sets a claim of the paper
beside our number and states the criterion used to call it agreeing (reproduction/claims/, one module per paper study).  The criteria were
written before the runs; every revision is listed with its reason and first outcome in docs/REPRODUCTION.md.  Errors
are 95% bootstrap intervals; alpha_sys is the fit-window systematic beside them.</p>
<table>{head}{''.join(rows)}</table>
<h2>Runs</h2><ul>{runs}</ul>{damaged}<h2>Figures</h2>{''.join(figs)}</body></html>"""


def main(args) -> int:
    """``threebody report``: see the module docstring."""
    store = Store(args.store)
    if args.markdown:
        check_markdown_target(Path(args.markdown))  # before the work, not after it
    runs = select_runs(store, args.runs, full=args.full)
    if not runs:
        raise StoreError(f"no completed paper_* runs in {store.root}: run scripts/reproduce.sh (or the studies "
                         "in studies/paper_*.toml) first")
    paper = None
    if getattr(args, "paper_size", None):
        big = Store(args.paper_size)
        if not big.root.is_dir():
            raise StoreError(f"--paper-size {args.paper_size}: no such store")
        big_runs = select_runs(big, full=True)
        if not big_runs:
            raise StoreError(f"--paper-size {args.paper_size}: no completed *_full runs there")
        paper = build(big_runs)
    rep = build(runs)
    for problem in rep.problems + (paper.problems if paper else []):
        print(f"threebody: warning: {problem}: its claims say no data", file=sys.stderr)
    for sentence in cut_down(rep, paper):
        print(f"threebody: warning: {sentence}; its claims judge that smaller run", file=sys.stderr)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(to_html(rep, paper))
    if args.markdown:
        write_markdown(rep, Path(args.markdown), paper)
    print(to_markdown(rep, paper))
    print(out)
    return 0
