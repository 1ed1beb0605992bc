"""Exploring from the Poincare page in headless Chromium, with a real worker on a real store: with
"a click launches an orbit" on, a click on the section queues the orbit through that point, the worker
runs it, and its crossings are drawn over the section, coloured by its alpha (on a 0-2 scale) and named by
its alpha and lambda, crossing the section where it was launched, and recoloured by log10 lambda on
request; "clear the orbits" removes them.  Every wait is for the state it asserts."""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from selenium.webdriver.common.by import By

from chromium import dashboard_in_chromium, severe_console_errors, wait_for
from engine import explore, requests, runner, study
from engine.store import Store

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def page(tmp_path):
    store = tmp_path / "store"
    path = runner.run(study.load(ROOT / "tests" / "studies" / "sections.toml"), Store(store), progress=False)
    with dashboard_in_chromium(store) as driver:
        driver.store, driver.ref = store, f"{path.parent.name}/{path.name}"
        yield driver


def orbit_traces(driver) -> list:
    return driver.execute_script("""
        const el = document.querySelector('#pc-graph .js-plotly-plot');
        if (!el || !el.data) return [];
        const values = a => Array.from(a._inputArray || a);
        return el.data.filter(t => (t.name || '').startsWith('orbit at')).map(t => [t.name, values(t.x), values(t.y),
            t.marker.cmin, t.marker.cmax, values(t.marker.color)[0]]);""")


def test_a_click_on_the_section_launches_an_orbit_drawn_over_it(page):
    page.get(page.base + f"/poincare?runs={page.ref}")
    energy = wait_for(page, """const el = document.querySelector('#pc-graph .js-plotly-plot');
        return el && el.data && el.data.length > 0 && document.querySelector('#pc-energy').innerText;""")
    assert "E = " in energy
    page.find_element(By.CSS_SELECTOR, "#pc-launch input").click()
    worker = subprocess.Popen([sys.executable, "-m", "engine.cli", "serve", "--store", str(page.store)], cwd=ROOT)
    try:
        page.execute_script("""const el = document.querySelector('#pc-graph .js-plotly-plot');
            el.emit('plotly_click', {points: [{curveNumber: 0, x: 0.3, y: 1.0, data: el.data[0], fullData: el._fullData[0]}]});""")
        queued = wait_for(page, "const e = document.getElementById('pc-queued'); return e && e.innerText;")
        assert queued.startswith("orbit at J1/J2 = 0.300, psi1 = 1.000")
        (request,) = requests.all_requests(page.store)
        assert request.origin == explore.SECTION_ORIGIN
        wait_for(page, """return document.querySelector('#pc-graph .js-plotly-plot').data.some(
            t => (t.name || '').startsWith('orbit at'));""", timeout=180)
        assert "(done)" in page.find_element(By.ID, "pc-seeds").text
    finally:
        worker.terminate()
        worker.wait(60)
    if os.environ.get("THREEBODY_SCREENSHOTS"):
        page.save_screenshot(str(Path(os.environ["THREEBODY_SCREENSHOTS"]) / "poincare_explore.png"))
    (name, x, y, lowest, highest, colour), = orbit_traces(page)
    assert "α = " in name and "λ = " in name and len(x) > 3
    cat = Store(page.store).catalogue()
    alpha = Store(page.store).read_table("explore_section", cat[cat.study == "explore_section"].run_id.iloc[0], "summary").alpha[0]
    assert (lowest, highest) == (0, 2) and colour == pytest.approx(alpha)  # coloured by its alpha on the 0-2 scale
    lam = Store(page.store).read_table("explore_section", cat[cat.study == "explore_section"].run_id.iloc[0],
                                       "summary").lyapunov[0]
    page.find_elements(By.CSS_SELECTOR, "#pc-orbit-colour input")[1].click()  # by lambda
    wait_for(page, """const t = document.querySelector('#pc-graph .js-plotly-plot').data.find(
        t => (t.name || '').startsWith('orbit at')); return t && t.marker.cmin == -3;""")
    (_, _, _, lowest, highest, colour), = orbit_traces(page)
    assert (lowest, highest) == (-3, 0) and colour == pytest.approx(np.log10(lam))  # log10 lambda, one scale
    assert np.min(np.hypot(np.array(x) - 0.3, (np.array(y) - 1.0) / (2 * np.pi))) < 0.05  # it passes where it was seeded
    assert Store(page.store).catalogue().label.str.startswith("orbit at").sum() == 1
    page.find_element(By.ID, "pc-clear").click()
    wait_for(page, """return !document.querySelector('#pc-graph .js-plotly-plot').data.some(
        t => (t.name || '').startsWith('orbit at'));""")
    assert severe_console_errors(page) == []
