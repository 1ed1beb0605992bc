"""The reproduction report: every claim of the paper beside our numbers, from stored runs.

``threebody report [RUN ...]`` picks the runs of the paper's studies (``studies/paper_*.toml``), evaluates
the claims of :mod:`reproduction.claims` on their tables, and writes

* a self-contained HTML page (plotly.js inlined once, so it opens without a network), with the claims
  table and the figures behind it, and
* optionally the claims table as Markdown, replacing the block between ``<!-- report:begin -->`` and
  ``<!-- report:end -->`` of an existing file (docs/REPRODUCTION.md) or writing a new file.

Run selection: ``STUDY/RUN_ID`` names one run; ``STUDY`` names every completed run of it.  With no RUN,
every completed run of every CPU-size paper study in the store (``--full``: the ``*_full`` studies).
Claims that need one run use the latest; the robustness claim compares all runs of its study.
"""
from __future__ import annotations

import html
import re
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import plotly.graph_objects as go

from dashboard import figures
from dashboard.data import decimate
from engine import comparison
from engine.atlas import classified, regime_fractions
from engine.observables.bouts import MEAN_PERIOD
from engine.regimes import regular_bound
from engine.store import Manifest, Store, StoreError

from . import claims as C

PAPER_STUDIES = ("paper_fig2_trajectories", "paper_msd_example", "paper_alpha_energy", "paper_alpha_energy_random",
                 "paper_levy", "paper_poincare", "paper_low_energy", "paper_robustness", "paper_unequal_masses",
                 "paper_segment_scan", "paper_zero_rest_length", "paper_reflections", "paper_reflection_strobe", "high_energy")
ATLAS_STUDY = "atlas"
"""The atlas's claims come from ``atlas_cpu`` (``--full``: ``atlas_gpu``), stored under this key."""
BEGIN, END = "<!-- report:begin -->", "<!-- report:end -->"
FIGURE_POINTS = 20_000


@dataclass
class Run:
    study: str
    run_id: str
    manifest: Manifest
    store: Store

    @property
    def ref(self) -> str:
        return self.manifest.ref

    @property
    def settings(self) -> str:
        return self.manifest.settings

    def table(self, name: str) -> pd.DataFrame:
        try:
            return self.store.read_table(self.study, self.run_id, name)
        except StoreError:
            return pd.DataFrame()


@dataclass
class Report:
    claims: list = field(default_factory=list)
    figures: list = field(default_factory=list)  # (title, plotly Figure)
    runs: list = field(default_factory=list)


def select_runs(store: Store, refs: list[str] | None = None, full: bool = False) -> dict[str, list[Run]]:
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
        names = {s + ("_full" if full else "") for s in PAPER_STUDIES} | {ATLAS_STUDY + ("_gpu" if full else "_cpu")}
        hit = cat[cat.study.isin(names) & (cat.status == "complete")]
        chosen = list(zip(hit.study, hit.run_id))
    out: dict[str, list[Run]] = {}
    for study, run_id in sorted(chosen, key=lambda sr: sr[1]):
        key = ATLAS_STUDY if study in (ATLAS_STUDY + "_cpu", ATLAS_STUDY + "_gpu") else study.removesuffix("_full")
        out.setdefault(key, []).append(Run(study, run_id, store.manifest(study, run_id), store))
    return out


def build(runs: dict[str, list[Run]]) -> Report:
    """Evaluate every claim whose study is among ``runs``; claims without data are listed as such."""
    rep = Report(runs=[r for rs in runs.values() for r in rs])
    latest = {k: v[-1] for k, v in runs.items()}
    _alpha_energy(rep, [latest[k] for k in ("paper_alpha_energy", "paper_alpha_energy_random") if k in latest])
    _msd_example(rep, latest.get("paper_msd_example"))
    _levy(rep, latest.get("paper_levy"))
    _fig2(rep, latest.get("paper_fig2_trajectories"))
    _low_energy(rep, latest.get("paper_low_energy"))
    _poincare(rep, latest.get("paper_poincare"))
    _robustness(rep, runs.get("paper_robustness", []))
    _unequal_masses(rep, runs.get("paper_unequal_masses", []))
    _segment_scan(rep, runs.get("paper_segment_scan", []))
    _zero_rest_length(rep, latest.get("paper_zero_rest_length"))
    _reflections(rep, latest.get("paper_reflections"))
    _reflection_strobe(rep, latest.get("paper_reflection_strobe"))
    _high_energy(rep, latest.get("high_energy"), latest.get("paper_zero_rest_length"))
    _atlas(rep, latest.get(ATLAS_STUDY))
    return rep


def _label(summary: pd.DataFrame) -> pd.Series:
    """One series per initial-condition type: the phase difference, or 'random' for the energy shell."""
    if "phase_difference" in summary:
        return summary.phase_difference.map(lambda p: f"phase difference {p:.4g}")
    return pd.Series("random (energy shell)", index=summary.index)


def _alpha_energy(rep: Report, runs: list[Run]) -> None:
    if not runs:
        rep.claims.append(C.Claim("regimes", "alpha(E) regimes and D(E) slope", "no paper_alpha_energy run", "",
                                  C.NO_DATA))
        return
    tables = [(run, run.table("summary")) for run in runs]
    parts = [s.assign(run=_label(s)) for _, s in tables if len(s)]
    summary = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()
    source = ", ".join(r.ref for r in runs)
    rep.claims += C.regime_claims(summary, source)
    rep.claims.append(C.d_slope_claim(summary, source))
    rep.figures += [("alpha(E) by initial-condition type (paper Fig. alpha&D, top)", figures.alpha_energy_figure(summary)),
                    ("D(E), the paper's slope 0.32 dashed (paper Fig. alpha&D, bottom)", figures.d_energy_figure(summary))]
    grid = next((s for r, s in tables if r.study.startswith("paper_alpha_energy") and "energy_target" in s),
                pd.DataFrame())  # the normal-mode grid: exact energies
    rep.claims.append(C.diffusive_moments_claim(grid, runs[0].ref))
    if len(grid):
        at = grid[np.isclose(grid.energy_target.to_numpy()[:, None], C.ZETA_ENERGIES, atol=0.026).any(axis=1)
                  & ((grid.alpha - 1).abs() <= C.DIFFUSIVE_WITHIN)]
        rep.figures.append((f"zeta(q) of the diffusive groups at E = {C.ZETA_ENERGIES[0]} and {C.ZETA_ENERGIES[1]} "
                            "(SI fractional moments)", figures.zeta_groups_figure(at)))


def _msd_example(rep: Report, run: Run | None) -> None:
    if run is None:
        rep.claims.append(C.Claim("MSD example", "alpha = 1.85", "no paper_msd_example run", "", C.NO_DATA))
        return
    rep.claims += C.msd_example_claims(run.table("summary"), run.ref)
    rep.figures.append(("MSD example: fractional moments S_q(t) (SI Fig. MSD d)", figures.moments_figure(run.table("msd"))))


def _levy(rep: Report, run: Run | None) -> None:
    if run is None:
        rep.claims.append(C.Claim("Levy walk", "alpha = 3 - nu", "no paper_levy run", "", C.NO_DATA))
        return
    summary = run.table("summary")
    rep.claims += C.levy_claim(summary, run.ref)
    rep.figures.append(("nu against alpha, 0.4 < E < 0.67 (paper Fig. Levy)", figures.nu_alpha_figure(summary)))


def _series_with(run: Run, *columns: str) -> pd.DataFrame:
    """The run's kept series with the named summary columns of each trajectory's group (NaN if absent)."""
    series, summary = run.table("series"), run.table("summary").set_index("group")
    for c in columns if len(series) else ():
        series[c] = series.group.map(summary[c]) if c in summary else np.nan
    return series


def _fig2(rep: Report, run: Run | None) -> None:
    if run is None:
        rep.claims.append(C.Claim("spectra", "Fig. 2 spectra", "no paper_fig2_trajectories run", "", C.NO_DATA))
        return
    series = _series_with(run, "energy", "alpha")
    rep.claims += C.spectrum_claims(series, run.ref)
    rep.claims.append(C.beat_claim(series, run.ref))
    if len(series):
        low = series[series.energy.round(4).isin([0.02, 0.28])]
        rep.figures.append(("Fig. 2 b/f: the d theta/dt spectrum near sqrt(3/2) at E = 0.02 (one line) and 0.28 (split)",
                            figures.line_splitting_figure(low)))
    for e, one in series.groupby(series.energy.round(4)) if len(series) else []:
        rep.figures += [(f"Fig. 2, E = {e:g}: theta(t)", figures.theta_figure(decimate(one, FIGURE_POINTS))),
                        (f"Fig. 2, E = {e:g}: power spectra", figures.spectrum_figure(one)),
                        (f"Fig. 2, E = {e:g}: long exposure", figures.long_exposure_figure(decimate(one, FIGURE_POINTS)))]


def _low_energy(rep: Report, run: Run | None) -> None:
    if run is None:
        rep.claims.append(C.Claim("low energy", "eq. constVel and the sections' fixed points", "no paper_low_energy run",
                                  "", C.NO_DATA))
        return
    summary = run.table("summary")
    table = C.constvel_table(summary, run.table("trajectories"), float(run.manifest.duration))
    rep.claims.append(C.constvel_claim(table, run.ref))
    rep.claims += C.fixed_point_claims(summary, run.table("poincare"), run.ref)
    rep.figures.append(("Low-energy rotation rate against eq. constVel", figures.constvel_figure(table)))


def _poincare(rep: Report, run: Run | None) -> None:
    if run is None:
        rep.claims.append(C.Claim("sections", "the six sections", "no paper_poincare run", "", C.NO_DATA))
        return
    points = run.table("poincare")
    rep.claims.append(C.section_order_claim(points, run.ref))
    rep.claims += C.section_feature_claims(points, run.ref)
    rep.figures.append(("The SI's Poincare figure: one panel per energy", figures.poincare_panels_figure(points)))
    for e, pts in points.groupby(points.energy.round(4)) if len(points) else []:
        rep.figures.append((f"Poincare section, E = {e:g} (SI Fig. Poincare maps)", figures.poincare_figure(pts, bins=200)))


def _robustness(rep: Report, runs: list[Run]) -> None:
    pairs = []
    for run in runs:
        s = run.table("summary")
        if len(s):
            pairs.append((run.ref, run.manifest, s))
    rep.claims.append(C.robustness_claim(pairs))
    rep.claims.append(C.nu_robustness_claim(pairs))
    kept = [(run.ref, run.manifest, _series_with(run, "energy")) for run in runs]
    features = [(name, m, C.replica_features(s, MEAN_PERIOD * 2) if len(s) else pd.DataFrame()) for name, m, s in kept]
    rep.claims += C.feature_robustness_claims(features)
    ref = C.reference_and_variants(features, nonempty=True)[0]
    if ref:
        one = pd.concat([k[2][(k[2].group == k[2].group.max()) & (k[2].replica == 0)]
                         .assign(trajectory=f"{k[1].integrator} dt={k[1].dt:g} {k[1].precision}")
                         for k in kept if len(k[2])], ignore_index=True)
        rep.figures.append(("Spectra of the highest-energy group's replica 0 for each integrator, time step and "
                            "precision (SI Methods)", figures.spectrum_figure(one)))
        for column, symbol, what in (("peak", "ω_peak", "velocity-spectrum peak"), ("speed", "bout speed", "median bout speed")):
            diffs = pd.concat([comparison.paired(ref[-1][2], f, column)
                               for _, m, f in features if len(f) and m is not ref[-1][1]], ignore_index=True)
            rep.figures.append((f"The replicas' mean {what} of each variant minus the reference's, per group, with "
                                "its 95% half-width (SI Methods)", figures.comparison_figure(diffs, ("reference", "variant"), symbol)))
    if pairs:
        both = pd.concat([s.assign(run=f"{m.integrator} dt={m.dt:g} {m.precision}") for _, m, s in pairs],
                         ignore_index=True)
        rep.figures.append(("alpha(E) for each integrator, time step and precision", figures.alpha_energy_figure(both)))
        ref = C.reference_and_variants(pairs)[0]
        if ref and "nu" in ref[-1][2]:
            nu = pd.concat([comparison.paired(C.with_tail(ref[-1][2]), C.with_tail(s), "nu") for _, m, s in pairs
                            if m is not ref[-1][1] and "nu" in s],
                           ignore_index=True)
            rep.figures.append(("nu of each variant minus the reference's, per group (SI Methods)",
                                figures.comparison_figure(nu, ("reference", "variant"), "ν")))


def _high_energy(rep: Report, run: Run | None, integrable: Run | None) -> None:
    if run is None:
        rep.claims += C.high_energy_claims(pd.DataFrame(), pd.DataFrame())
        return
    summary = run.table("summary")
    trajectories = run.table("trajectories")
    rep.claims += C.high_energy_claims(summary, trajectories, run.ref, run.manifest.duration)
    every = [trajectories.assign(run="rest length 2")]
    if integrable is not None:
        every.append(integrable.table("trajectories").assign(run="rest length 0 (integrable)"))
    rep.figures.append(("The Lyapunov exponent of every trajectory against E up to 1e4, beside zero rest length "
                        "(beyond the paper)", figures.lyapunov_energy_figure(pd.concat(every, ignore_index=True))))
    alphas = [summary.assign(run="rest length 2")]
    if integrable is not None:
        alphas.append(integrable.table("summary").assign(run="rest length 0 (integrable)"))
    rep.figures.append(("alpha of every state against E up to 1e4, beside zero rest length (beyond the paper)",
                        figures.alpha_energy_figure(pd.concat(alphas, ignore_index=True))))


def _reflection_strobe(rep: Report, run: Run | None) -> None:
    if run is None:
        rep.claims.append(C.strobe_claim(pd.DataFrame()))
        return
    table = C.strobed_alphas(_series_with(run, "energy"), run.manifest.parameters())
    rep.claims.append(C.strobe_claim(table, run.ref))
    if len(table):
        rep.figures.append(("alpha from theta1 strobed only in the unreflected orientation, against the whole series",
                            figures.strobe_figure(table)))


def _reflections(rep: Report, run: Run | None) -> None:
    if run is None:
        rep.claims += C.reflection_claims(pd.DataFrame(), pd.DataFrame(), np.nan)
        return
    points, summary = run.table("poincare"), run.table("summary")
    rep.claims += C.reflection_claims(points, summary, float(run.manifest.duration), run.ref)
    rep.figures.append(("Reflections per unit time against E (none below 2/3)", figures.reflection_rate_figure(
        C.reflection_rates(points, summary, float(run.manifest.duration)), C.COLLINEAR_ENERGY)))


def _zero_rest_length(rep: Report, run: Run | None) -> None:
    if run is None:
        rep.claims.append(C.zero_rest_length_claim(pd.DataFrame(), pd.DataFrame(), np.nan))
        return
    summary = run.table("summary")
    rep.claims.append(C.zero_rest_length_claim(summary, run.table("trajectories"), float(run.manifest.duration), run.ref))
    rep.figures.append(("alpha(E) with springs of zero rest length (integrable: ballistic at every energy)",
                        figures.alpha_energy_figure(summary.assign(run="zero rest length"))))


def _segment_scan(rep: Report, runs: list[Run]) -> None:
    triples = [(r.ref, r.manifest, r.table("summary")) for r in runs]
    triples = [t for t in triples if len(t[2])]
    rep.claims.append(C.segment_claim(triples))
    if triples:
        both = pd.concat([s.assign(run=f"d = {C.segment(m):g}") for _, m, s in triples],
                         ignore_index=True)
        rep.figures.append(("alpha(E) for each segment length d (SI: robust for 1 << d << T)",
                            figures.alpha_energy_figure(both)))


def _unequal_masses(rep: Report, runs: list[Run]) -> None:
    quads = [(r.ref, r.manifest, r.table("summary"), r.table("trajectories")) for r in runs]
    quads = [q for q in quads if len(q[2]) and len(q[3])]
    rep.claims.append(C.unequal_mass_claim(quads))
    if quads:
        rates = pd.concat([C.rotation_rates(s, t, float(m.duration)).assign(
            masses=str(list(C.masses(m)))) for _, m, s, t in quads])
        rep.figures.append(("Mean rotation rate theta1(T)/T at low energy against the phase difference, equal and "
                            "unequal masses (main text after eq. constVel)", figures.rotation_rate_figure(rates)))


def _atlas(rep: Report, run: Run | None) -> None:
    if run is None:
        rep.claims += C.atlas_claims(pd.DataFrame()) + C.random_island_claims(pd.DataFrame())
        return
    table = classified(run.table("summary"), float(run.manifest.duration))
    rep.claims += C.atlas_claims(table, run.ref)
    rep.claims += C.random_island_claims(table, run.ref)
    rep.figures += [("Atlas: fractions of the energy shell in each motion class", figures.regime_fractions_figure(
                        regime_fractions(table))),
                    ("Atlas: alpha against the Lyapunov exponent (regular orbits left of the line)",
                     figures.alpha_lyapunov_figure(table, regular_bound(float(run.manifest.duration)))),
                    ("Atlas: the spread of alpha at each energy (how tightly E predicts alpha)",
                     figures.alpha_distribution_figure(table))]


# ----------------------------------------------------------------------------- writers

VERDICT_STYLE = {C.AGREES: "background:#d4edda", C.DISAGREES: "background:#f8d7da", C.NO_DATA: "background:#eee"}


def to_markdown(rep: Report) -> str:
    """The claims table (and the runs it came from) as Markdown."""
    def cell(x):
        return str(x).replace("|", "\\|").replace("\n", " ")

    def stored(x):  # a string read from a manifest: no markup
        return html.escape(cell(x), quote=False)

    lines = ["| topic | the paper | ours | criterion | verdict |", "|---|---|---|---|---|"]
    lines += [f"| {cell(c.topic)} | {cell(c.paper)} | {cell(c.ours)} | {cell(c.criterion)} | **{c.verdict}** |"
              for c in rep.claims]
    counts = pd.Series([c.verdict for c in rep.claims]).value_counts()
    lines += ["", "Verdicts: " + ", ".join(f"{n} {v}" for v, n in counts.items()) + ".", "",
              "Runs: " + ", ".join(f"`{stored(r.ref)}` ({stored(r.settings)}, {r.manifest.wall_s:.0f} s)"
                                   for r in rep.runs) + "."]
    return "\n".join(lines) + "\n"


def write_markdown(rep: Report, path: Path) -> None:
    """Write the table to a new file ``path``, or replace only the block between the report markers of an
    existing one; an existing file without both markers is left alone (StoreError): it is someone's
    document, not a report."""
    block = f"{BEGIN}\n{to_markdown(rep)}{END}"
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


def to_html(rep: Report) -> str:
    """A self-contained page: plotly.js inlined once, every figure embedded."""
    rows = "".join(
        f"<tr style='{VERDICT_STYLE.get(c.verdict, '')}'><td>{html.escape(c.topic)}</td><td>{html.escape(c.paper)}</td>"
        f"<td>{html.escape(c.ours)}</td><td>{html.escape(c.criterion)}</td><td><b>{html.escape(c.verdict)}</b></td>"
        f"<td><small>{html.escape(c.source)}</small></td></tr>" for c in rep.claims)
    figs = []
    for i, (title, fig) in enumerate(rep.figures):
        fig = go.Figure(fig).update_layout(height=450, title=title)
        figs.append(f"<h3>{html.escape(title)}</h3>" + fig.to_html(full_html=False, include_plotlyjs=(i == 0),
                                                                   config={"displaylogo": False}))
    runs = "".join(f"<li><code>{html.escape(r.ref)}</code>: {html.escape(r.settings)}, {r.manifest.n_trajectories} "
                   f"trajectories, {r.manifest.wall_s:.0f} s</li>" for r in rep.runs)
    return f"""<!DOCTYPE html><html><head><meta charset="utf-8"><title>threebody: reproduction report</title>
<style>body{{font-family:sans-serif;max-width:1200px;margin:2em auto}} table{{border-collapse:collapse}}
td,th{{border:1px solid #ccc;padding:4px 8px;vertical-align:top;font-size:14px}}</style></head><body>
<h1>Reproduction of Katz-Saporta &amp; Efrati, "Rotational random walk of the harmonic three body system"</h1>
<p>Generated {time.strftime('%Y-%m-%d %H:%M')} by <code>threebody report</code>. Each row sets a claim of the paper
beside our number and states the criterion used to call it agreeing (reproduction/claims.py).  The criteria were
written before the runs; every revision is listed with its reason and first outcome in docs/REPRODUCTION.md.  Errors
are 95% bootstrap intervals; alpha_sys is the fit-window systematic beside them.</p>
<table><tr><th>topic</th><th>the paper</th><th>ours</th><th>criterion</th><th>verdict</th><th>runs</th></tr>{rows}</table>
<h2>Runs</h2><ul>{runs}</ul><h2>Figures</h2>{''.join(figs)}</body></html>"""


def main(args) -> int:
    """``threebody report``: see the module docstring."""
    store = Store(args.store)
    if args.markdown:
        check_markdown_target(Path(args.markdown))  # before the work, not after it
    runs = select_runs(store, args.runs, full=args.full)
    if not runs:
        raise StoreError(f"no completed paper_* runs in {store.root}: run scripts/reproduce.sh (or the studies "
                         "in studies/paper_*.toml) first")
    rep = build(runs)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(to_html(rep))
    if args.markdown:
        write_markdown(rep, Path(args.markdown))
    print(to_markdown(rep))
    print(out)
    return 0
