"""Runs outlive the code that made them: the stored runs of tests/stored_runs (written by an earlier
release, one of them edited to look as a schema-1 release wrote it, with a key the schema has since
dropped) open with list, show and report, and on every dashboard page; the group page shows the window
each was fitted on, read from the run, not recomputed from today's defaults."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

from engine.store import SCHEMA_VERSION, Store

from chromium import bad_axes, dashboard_in_chromium, severe_console_errors, trace_points, wait_for

STORED = Path(__file__).parent / "stored_runs"
THREEBODY = [sys.executable, "-m", "engine.cli"]


def refs() -> dict[str, str]:
    return {p.parent.name: f"{p.parent.name}/{p.name}" for p in Store(STORED).run_dirs()}


def test_the_fixture_holds_both_schemas():
    store = Store(STORED)
    versions = {r.split("/")[0]: store.manifest(*r.split("/")).schema_version for r in refs().values()}
    assert versions == {"stored-tiny": SCHEMA_VERSION, "stored-map": SCHEMA_VERSION, "stored-atlas": SCHEMA_VERSION,
                        "stored-earlier": 1}
    earlier = json.loads(next((STORED / "stored-earlier").glob("*/manifest.json")).read_text())
    assert "max_lag_fraction" in earlier["study"]["observe"]["msd"] and "fits" not in earlier


def test_list_show_and_report_read_every_stored_run(tmp_path):
    out = subprocess.run(THREEBODY + ["list", "--store", str(STORED)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.count("complete") == 4, out.stdout + out.stderr
    for ref in refs().values():
        for table in ("summary", "msd"):
            shown = subprocess.run(THREEBODY + ["show", ref, "--store", str(STORED), "--table", table],
                                   capture_output=True, text=True, timeout=120)
            assert shown.returncode == 0 and ref in shown.stdout, shown.stderr
    report = subprocess.run(THREEBODY + ["report", *refs().values(), "--store", str(STORED), "--out",
                                         str(tmp_path / "r.html")], capture_output=True, text=True, timeout=300)
    assert report.returncode == 0 and "| regimes |" in report.stdout, report.stderr


def test_the_fit_window_is_the_runs_own():
    store = Store(STORED)
    r = refs()
    assert store.manifest(*r["stored-tiny"].split("/")).fit_window == (5.0, 50.0)  # stored resolved (schema 2)
    assert store.manifest(*r["stored-earlier"].split("/")).fit_window == (5.0, 50.0)  # [d/20, d/2] of d = 100
    assert store.manifest(*r["stored-map"].split("/")).bout_window is None
    assert store.manifest(*r["stored-tiny"].split("/")).bout_window == pytest.approx(10.3, abs=0.05)


@pytest.fixture(scope="module")
def browser():
    with dashboard_in_chromium(STORED) as driver:
        yield driver


@pytest.mark.parametrize("name", ["stored-tiny", "stored-earlier"])
def test_every_page_opens_a_stored_run(browser, name):
    r = refs()
    run = r[name]
    browser.get(browser.base + "/")
    wait_for(browser, f"return document.body.innerText.includes('{run.split('/')[1]}')")
    browser.get(browser.base + f"/alpha-energy?runs={run}")
    assert trace_points(browser, "alpha-graph")[0] == 3
    browser.get(browser.base + f"/levy?runs={run}")
    wait_for(browser, "return document.querySelector('#levy-graph .js-plotly-plot') !== null")
    browser.get(browser.base + f"/group?run={run}&group=1")
    text = wait_for(browser, "const t = document.getElementById('gr-fit').innerText; return t.includes('alpha = ') && t")
    assert "on [5, 50]" in text  # the window it was fitted on
    assert trace_points(browser, "gr-msd")[0] > 5
    browser.get(browser.base + f"/trajectory?run={run}&group=0")
    assert trace_points(browser, "tr-theta")[0] > 100
    browser.get(browser.base + f"/compare?a={r['stored-tiny']}&b={r['stored-earlier']}")
    wait_for(browser, "return document.body.innerText.includes('stored-earlier')")
    assert severe_console_errors(browser) == [] and bad_axes(browser) == []


def test_map_sections_and_atlas_pages_open_stored_runs(browser):
    r = refs()
    browser.get(browser.base + f"/phase-map?runs={r['stored-map']}")
    assert trace_points(browser, "pm-graph")[0] >= 2
    browser.get(browser.base + f"/poincare?runs={r['stored-map']}")
    assert all(n > 3 for n in trace_points(browser, "pc-graph")[1:])
    browser.get(browser.base + f"/atlas?run={r['stored-atlas']}")
    wait_for(browser, "return document.querySelector('#at-fractions .js-plotly-plot') && "
                      "document.querySelector('#at-fractions .js-plotly-plot').data.length > 0")
    assert severe_console_errors(browser) == [] and bad_axes(browser) == []
