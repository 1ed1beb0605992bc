"""The Levy-walk diagnostics page in headless Chromium on a real stored run with the ergodicity
observable: reached by the group page's link, it draws the stored EAMSD, mean TAMSD, their ratio, EB
with the Brownian reference and the single-trajectory exponents; a run without the observable says
what to add.  The propagator panel draws the stored increment histograms, the autocorrelation panel
the kept series' velocity autocorrelation.  Every wait is for the state
it asserts."""
import os
from pathlib import Path

import numpy as np
import pytest
from selenium.webdriver.common.by import By

from chromium import dashboard_in_chromium, severe_console_errors, wait_for
from engine import runner
from engine.autocorrelation import green_kubo
from engine import study as study_mod
from engine.store import Store

STUDY = """
[study]
name = "ergodic"
[initial]
family = "microcanonical"
energy = [0.6, 1.2]
states_per_energy = 1
replicas = 8
seed = 5
[integrate]
dt = 0.01
duration = 2000.0
[observe.msd]
segment = 500.0
[observe.ergodicity]
window = [10.0, 200.0]
ages = [500.0]
[observe.series]
stride = 0.5
groups = 2
[run]
n_boot = 50
"""


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    root = tmp_path_factory.mktemp("ergodic-store")
    store = Store(root)
    path = runner.run(study_mod.parse(study_mod.tomllib.loads(STUDY)), store, progress=False)
    plain = study_mod.tomllib.loads(STUDY.replace('name = "ergodic"', 'name = "plain"'))
    del plain["observe"]["ergodicity"]
    plain_path = runner.run(study_mod.parse(plain), store, progress=False)
    with dashboard_in_chromium(root) as driver:
        driver.ref, driver.plain = f"ergodic/{path.name}", f"plain/{plain_path.name}"
        driver.table = store.read_table("ergodic", path.name, "ergodicity")
        driver.propagator = store.read_table("ergodic", path.name, "propagator")
        driver.trajectories = store.read_table("ergodic", path.name, "trajectories")
        driver.series = store.read_table("ergodic", path.name, "series")
        driver.ageing = store.read_table("ergodic", path.name, "ageing")
        yield driver


def trace(driver, graph, name):
    """x and y of the trace of ``graph`` whose name starts with ``name`` (once drawn)."""
    return wait_for(driver, f"""const el = document.querySelector('#{graph} .js-plotly-plot');
        const t = el && el.data && el.data.find(t => (t.name || '').startsWith('{name}'));
        return t && [Array.from(t.x._inputArray || t.x), Array.from(t.y ? (t.y._inputArray || t.y) : [])];""")


def test_the_group_page_links_to_the_diagnostics_which_draw_the_stored_table(page):
    page.get(f"{page.base}/group?run={page.ref}&group=1")
    link = wait_for(page, "return document.getElementById('gr-diagnostics-link')")
    link.click()
    wait_for(page, "return window.location.pathname == '/diagnostics'")
    rows = page.table[page.table.group == 1].sort_values("lag")
    for graph, name, column in (("dg-averages", "EAMSD", "eamsd"), ("dg-averages", "mean TAMSD", "tamsd"),
                                ("dg-eb", "EB(t)", "eb"), ("dg-eb", "Brownian", "eb_brownian")):
        x, y = trace(page, graph, name)
        np.testing.assert_allclose(x, rows.lag, rtol=1e-12)
        np.testing.assert_allclose(y, rows[column], rtol=1e-9)
    aged = page.ageing[page.ageing.group == 1].sort_values("lag")
    x, y = trace(page, "dg-averages", "EAMSD from t_a = 500")
    np.testing.assert_allclose(x, aged.lag, rtol=1e-12)
    np.testing.assert_allclose(y, aged.eamsd, rtol=1e-9)
    increments = page.propagator[(page.propagator.group == 1) & (page.propagator.density > 0)]
    assert sorted(increments.lag.unique()) == [10.0, 96.0, 1024.0]  # the grid lags nearest 10, 100, 1000
    x, y = trace(page, "dg-propagator", "t = 96")
    at = increments[increments.lag == 96.0]
    np.testing.assert_allclose(y, at.density, rtol=1e-9)
    np.testing.assert_allclose(x, 0.5 * (at.dtheta_lo + at.dtheta_hi), rtol=1e-9)
    x, _ = trace(page, "dg-alpha-ta", "trajectories")
    expected = page.trajectories[(page.trajectories.group == 1) & (page.trajectories.status == 0)].alpha_ta.dropna()
    np.testing.assert_allclose(sorted(x), sorted(expected), rtol=1e-9)
    one = page.series[page.series.group == 1].sort_values("time")
    expected = green_kubo(one.theta.to_numpy(), 0.5, (25.0, 250.0), blocks=0)
    x, y = trace(page, "dg-vacf", "trajectory")
    np.testing.assert_allclose(y, expected["C"] / expected["C"][0], rtol=1e-9)
    np.testing.assert_allclose(x, expected["lag"], rtol=1e-12)
    message = page.find_element(By.ID, "dg-message").text
    assert "group 1: 8 trajectories" in message and "EB =" in message
    if os.environ.get("THREEBODY_SCREENSHOTS"):
        page.save_screenshot(str(Path(os.environ["THREEBODY_SCREENSHOTS"]) / "diagnostics.png"))
    assert severe_console_errors(page) == []


def test_a_run_without_the_observable_says_what_to_add(page):
    page.get(f"{page.base}/group?run={page.plain}&group=0")
    wait_for(page, "return document.getElementById('gr-fit').innerText.includes('alpha =')")
    assert page.execute_script("return document.getElementById('gr-diagnostics-link')") is None
    page.get(f"{page.base}/diagnostics?run={page.plain}&group=0")
    wait_for(page, "return document.querySelector('#dg-eb').textContent.includes('[observe.ergodicity]')")
