"""Replaying an orbit from the dashboard in headless Chromium, with a real worker on a real store: on a
group page (opened from a phase-map cell) "replay this orbit" queues the replay of the chosen replica, the worker runs it, and the Replay
page shows every column of that trajectory's stored row equal to the bit in the replay, theta1(t), its
crossings and MSD, and the triangle animated (play moves it); the group page is reached from a cell of
the run's phase map, as a user would.  Every wait is for the state it asserts."""
import os
import subprocess
import sys
from pathlib import Path

import pytest
from selenium.webdriver.common.by import By

from chromium import click_cell, click_until, dashboard_in_chromium, severe_console_errors, wait_for
from engine import orbit_replay, requests, runner
from engine import study as study_mod
from engine.store import Store

ROOT = Path(__file__).resolve().parents[1]
STUDY = """
[study]
name = "replayable"
[initial]
family = "normal_modes"
replicas = 3
[[initial.grid]]
parameter = "energy"
values = [0.5, 0.9]
[[initial.grid]]
parameter = "phase_difference"
values = [0.4, 0.8]
[integrate]
dt = 0.01
duration = 500.0
[observe.msd]
segment = 100.0
[observe.lyapunov]
[observe.poincare]
"""


@pytest.fixture
def page(tmp_path):
    store = tmp_path / "store"
    path = runner.run(study_mod.parse(study_mod.tomllib.loads(STUDY)), Store(store), progress=False)
    with dashboard_in_chromium(store) as driver:
        driver.store, driver.ref = store, f"{path.parent.name}/{path.name}"
        yield driver


def test_a_replay_from_a_map_cell_equals_the_stored_trajectory_and_animates(page):
    page.get(f"{page.base}/phase-map?runs={page.ref}")
    wait_for(page, "const el = document.querySelector('#pm-graph .js-plotly-plot'); return el && el.data && el.data[0].z")
    click_until(page, lambda: click_cell(page, "pm-graph"), "return window.location.pathname === '/group'")
    group = int(wait_for(page, "return new URLSearchParams(window.location.search).get('group')"))
    wait_for(page, "return document.getElementById('gr-fit').innerText.includes('alpha =')")
    replica = page.find_element(By.CSS_SELECTOR, "#gr-replica")
    replica.clear()
    replica.send_keys("2")
    page.find_element(By.ID, "gr-replay").click()
    queued = wait_for(page, "const e = document.getElementById('gr-replay-queued'); return e && e.innerText;")
    assert queued.startswith(f"replay of replayable, group {group}, replica 2: queued")
    (request,) = requests.all_requests(page.store)
    assert request.origin == orbit_replay.REPLAY_ORIGIN and request.extra == {"source": page.ref, "group": group, "replica": 2}
    worker = subprocess.Popen([sys.executable, "-m", "engine.cli", "serve", "--store", str(page.store)], cwd=ROOT)
    try:
        page.find_element(By.ID, "gr-replay-link").click()
        verdict = wait_for(page, "const e = document.getElementById('rp-verdict'); return e && e.innerText;", timeout=180)
    finally:
        worker.terminate()
        worker.wait(60)
    columns = len(page.find_elements(By.CSS_SELECTOR, "#rp-table tr")) - 1
    assert verdict.startswith(f"{columns} of {columns} columns of trajectory (group {group}, replica 2)") and "differ" not in verdict
    assert "Poincare crossings are the same to the bit" in verdict
    assert columns >= 6 and not page.find_elements(By.CSS_SELECTOR, "#rp-table td.differs")
    frames = wait_for(page, """const el = document.querySelector('#rp-triangle .js-plotly-plot');
        return el && el._transitionData && el._transitionData._frames && el._transitionData._frames.length;""")
    assert frames > 10
    masses = "const x = document.querySelector('#rp-triangle .js-plotly-plot').data[2].x; return Array.from(x._inputArray || x);"
    first = page.execute_script(masses)
    page.execute_script("""const el = document.querySelector('#rp-triangle .js-plotly-plot');
        Plotly.animate(el, null, {frame: {duration: 20, redraw: false}, transition: {duration: 0}});""")  # the play button's call
    wait_for(page, f"const now = (() => {{ {masses} }})(); return now[0] != {first[0]!r};")
    assert wait_for(page, """const el = document.querySelector('#rp-crossings .js-plotly-plot');
        return el && el.data && el.data.length > 1;""")
    if os.environ.get("THREEBODY_SCREENSHOTS"):
        page.save_screenshot(str(Path(os.environ["THREEBODY_SCREENSHOTS"]) / "replay.png"))
        page.execute_script("document.getElementById('rp-span').scrollIntoView()")
        page.save_screenshot(str(Path(os.environ["THREEBODY_SCREENSHOTS"]) / "replay_triangle.png"))
    assert severe_console_errors(page) == []
