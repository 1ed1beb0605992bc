"""Box to recompute, in headless Chromium with a real worker (`threebody serve`) on a real store: a box
on a run's phase map queues the boxed region at a finer resolution, the page lists its progress, and
once the worker has run it its cells are drawn over the coarse map (the stored alphas of the finer run).
A box that is not over the run's own axes is refused with its one-line reason.  Every wait is for the
state it asserts."""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from chromium import dashboard_in_chromium, severe_console_errors, wait_for
from engine import explore, requests, runner
from engine import study as study_mod
from engine.store import Store

ROOT = Path(__file__).resolve().parents[1]
COARSE = """
[study]
name = "coarse"
[initial]
family = "normal_modes"
replicas = 1
[[initial.grid]]
parameter = "energy"
values = [0.3, 0.6, 0.9]
[[initial.grid]]
parameter = "phase_difference"
values = [0.4, 0.8, 1.2]
[integrate]
dt = 0.01
duration = 300.0
[observe.msd]
segment = 60.0
moments = [2.0]
[run]
n_boot = 20
"""


@pytest.fixture
def page(tmp_path):
    root = tmp_path / "store"
    store = Store(root)
    path = runner.run(study_mod.parse(study_mod.tomllib.loads(COARSE)), store, progress=False)
    with dashboard_in_chromium(root) as driver:
        driver.store, driver.ref = store, f"coarse/{path.name}"
        yield driver


def select_box(driver, x, y):
    """Emit Plotly's box selection over x = [x0, x1], y = [y0, y1] on the map, as the toolbar's box select does."""
    driver.execute_script(f"""const el = document.querySelector('#pm-graph .js-plotly-plot');
        el.emit('plotly_selected', {{points: [], range: {{x: {list(x)}, y: {list(y)}}}}});""")


def test_a_box_queues_a_finer_map_that_is_drawn_over_the_coarse_one(page):
    page.get(f"{page.base}/phase-map?runs={page.ref}")
    wait_for(page, "const el = document.querySelector('#pm-graph .js-plotly-plot'); return el && el.data && el.data[0].z")
    select_box(page, [0.45, 0.75], [0.5, 1.0])
    assert "queued as request" in wait_for(page, "const e = document.getElementById('pm-queued'); return e && e.innerText;")
    (request,) = requests.all_requests(page.store.root)
    assert request.origin == explore.REFINE_ORIGIN and request.extra["parent"] == page.ref
    wait_for(page, "return document.getElementById('pm-refinements-list').innerText.includes('queued')")
    worker = subprocess.Popen([sys.executable, "-m", "engine.cli", "serve", "--store", str(page.store.root)], cwd=ROOT)
    try:
        wait_for(page, "return document.getElementById('pm-refinements-list').innerText.includes('done')", timeout=180)
    finally:
        worker.terminate()
        worker.wait(60)
    finer_ref = requests.read(page.store.root, request.id).run
    finer = page.store.read_table(*finer_ref.split("/"), "summary")
    assert len(finer) == 16 * 16 and finer.energy_target.min() == pytest.approx(0.45)
    drawn = wait_for(page, """const el = document.querySelector('#pm-graph .js-plotly-plot');
        const t = el && el.data && el.data.find(t => t.type === 'heatmap' && (t.name || '').startsWith('finer map'));
        if (!t) return null;
        const flat = a => Array.from(a._inputArray || a).flatMap(r => typeof r === 'number' ? [r] : Array.from(r));
        return [Array.from(t.x._inputArray || t.x), Array.from(t.y._inputArray || t.y), flat(t.z)];""", timeout=60)
    x, y, z = drawn
    assert min(x) == pytest.approx(0.45) and max(x) == pytest.approx(0.75)
    assert min(y) == pytest.approx(0.5) and max(y) == pytest.approx(1.0)
    cells = finer.pivot_table(index="phase_difference", columns="energy_target", values="alpha")
    np.testing.assert_allclose(z, cells.to_numpy().ravel(), rtol=1e-9)
    assert "1 finer region(s) drawn over it" in page.find_element("id", "pm-message").text
    if os.environ.get("THREEBODY_SCREENSHOTS"):
        page.save_screenshot(str(Path(os.environ["THREEBODY_SCREENSHOTS"]) / "phase_map_refined.png"))
    assert severe_console_errors(page) == []


def test_a_region_off_the_runs_axes_or_beyond_the_limits_is_refused(tmp_path):
    """refined_map keeps the run's own two map axes (a box over another column is refused with its reason),
    and the request limit refuses a region too large to be a request, as for any request."""
    study = study_mod.parse(study_mod.tomllib.loads(COARSE)).model_dump(mode="json")
    with pytest.raises(ValueError, match="not an axis of this run's grid"):
        explore.refined_map(study, "amplitude_1", "phase_difference", (1, 2), (0, 1))
    with pytest.raises(ValueError, match="resolution must be one of"):
        explore.refined_map(study, "energy_target", "phase_difference", (0.3, 0.9), (0.4, 1.2), 12)
    text, label = explore.refined_map(study, "energy_target", "phase_difference", (0.3, 0.9), (0.4, 1.2), 32)
    refined = study_mod.parse(study_mod.tomllib.loads(text))
    assert refined.n_groups() == 32 * 32 and refined.integrate.duration == 300.0 and "32x32" in label
    assert refined.study.name == "coarse_refined"
    (tmp_path / "store").mkdir()
    with pytest.raises(requests.RequestRefused, match="more than a request may ask"):
        requests.submit(tmp_path / "store", text.replace("duration = 300.0", "duration = 3000000.0"))


SECTION_GRID = """
[study]
name = "section_grid"
[initial]
family = "section"
energy = [0.5]
replicas = 1
[[initial.grid]]
parameter = "J1_over_J2"
values = [0.2, 0.5, 0.8]
[[initial.grid]]
parameter = "psi1"
values = [0.5, 2.5, 4.5]
[integrate]
dt = 0.01
duration = 300.0
[observe.msd]
segment = 60.0
moments = [2.0]
[run]
n_boot = 20
"""


def test_a_box_on_the_atlas_section_map_queues_a_finer_section_grid(tmp_path):
    """The atlas's alpha map on the section's coordinates takes a box as the phase map does: the region of
    (J1/J2, psi1) at 16 x 16 points (the default) at the run's energy, drawn over the coarse cells once the worker ran it."""
    root = tmp_path / "store"
    store = Store(root)
    path = runner.run(study_mod.parse(study_mod.tomllib.loads(SECTION_GRID)), store, progress=False)
    with dashboard_in_chromium(root) as page:
        page.get(f"{page.base}/atlas?run=section_grid/{path.name}")
        wait_for(page, "const el = document.querySelector('#at-map .js-plotly-plot'); return el && el.data && el.data[0].z")
        page.execute_script("""const el = document.querySelector('#at-map .js-plotly-plot');
            el.emit('plotly_selected', {points: [], range: {x: [0.3, 0.7], y: [1.0, 4.0]}});""")
        assert "queued as request" in wait_for(page, "const e = document.getElementById('at-map-queued'); return e && e.innerText;")
        (request,) = requests.all_requests(root)
        assert request.extra["parent"] == f"section_grid/{path.name}" and request.extra["x"] == "J1_over_J2"
        worker = subprocess.Popen([sys.executable, "-m", "engine.cli", "serve", "--store", str(root)], cwd=ROOT)
        try:
            wait_for(page, "return document.getElementById('at-map-refinements-list').innerText.includes('done')",
                     timeout=180)
        finally:
            worker.terminate()
            worker.wait(60)
        finer = store.read_table(*requests.read(root, request.id).run.split("/"), "summary")
        assert len(finer) == 16 * 16 and finer.energy.round(6).unique().tolist() == [0.5]
        x = wait_for(page, """const el = document.querySelector('#at-map .js-plotly-plot');
            const t = el && el.data && el.data.find(t => t.type === 'heatmap' && (t.name || '').startsWith('finer map'));
            return t && Array.from(t.x._inputArray || t.x);""", timeout=60)
        assert min(x) == pytest.approx(0.3) and max(x) == pytest.approx(0.7)
        if os.environ.get("THREEBODY_SCREENSHOTS"):
            page.execute_script("document.getElementById('at-map').scrollIntoView()")
            page.save_screenshot(str(Path(os.environ["THREEBODY_SCREENSHOTS"]) / "atlas_section_refined.png"))
        assert severe_console_errors(page) == []
