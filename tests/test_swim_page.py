"""The swim on a sphere in headless Chromium, on a real stored run of the spherical model: the Swim page
draws the pooled swim and orientation exponents the store's tables give (engine.pooling) and the swim MSD
of each energy; the Trajectory page draws the swimmer's path on the sphere from the kept series (its last
point the stored final state's) and play animates it.  Every wait is for the state it asserts."""
import numpy as np
import pytest

from chromium import dashboard_in_chromium, severe_console_errors, wait_for
from engine import runner
from engine import study as study_mod
from engine.pooling import pool_by_energy
from engine.store import Store

STUDY = """
[study]
name = "swimmer"
[model]
geometry = "sphere"
radius = 5.0
[initial]
family = "microcanonical"
energy = [0.3, 1.2]
states_per_energy = 4
replicas = 1
seed = 2
[integrate]
duration = 4000.0
integrator = "verlet"
[observe.msd]
segment = 1000.0
moments = [2.0]
[observe.swim]
segment = 1000.0
[observe.series]
stride = 10.0
groups = 8
[run]
n_boot = 50
"""


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    root = tmp_path_factory.mktemp("swim-store")
    store = Store(root)
    path = runner.run(study_mod.parse(study_mod.tomllib.loads(STUDY)), store, progress=False)
    with dashboard_in_chromium(root) as driver:
        driver.ref = f"swimmer/{path.name}"
        driver.tables = {t: store.read_table("swimmer", path.name, t) for t in ("summary", "swim", "series", "trajectories")}
        driver.window = tuple(store.manifest("swimmer", path.name).observable("swim")["fit_window"])
        yield driver


def trace(driver, graph, name):
    return wait_for(driver, f"""const el = document.querySelector('#{graph} .js-plotly-plot');
        const t = el && el.data && el.data.find(t => (t.name || '').startsWith('{name}'));
        return t && [Array.from(t.x._inputArray || t.x), Array.from(t.y._inputArray || t.y)];""")


def test_the_swim_page_draws_the_pooled_exponents(page):
    page.get(f"{page.base}/swim")
    x, y = trace(page, "swim-alpha", "swim, R = 5")
    expected = pool_by_energy(page.tables["summary"], page.tables["swim"], page.window, 200)
    np.testing.assert_allclose(x, expected.energy, rtol=1e-12)
    np.testing.assert_allclose(y, expected.alpha, rtol=1e-9)
    assert trace(page, "swim-alpha", "orientation, R = 5")
    x, y = trace(page, "swim-msd", "E = 1.2")
    rows = page.tables["swim"][page.tables["swim"].group >= 4].groupby("lag").msd.mean()
    np.testing.assert_allclose(x, rows.index, rtol=1e-12)
    np.testing.assert_allclose(y, rows.to_numpy(), rtol=1e-9)
    assert wait_for(page, "return document.querySelector('#swim-paths a') != null")
    assert severe_console_errors(page) == []


def test_the_trajectory_page_draws_and_animates_the_path_on_the_sphere(page):
    final = page.tables["trajectories"]
    page.get(f"{page.base}/trajectory?run={page.ref}&group=5")
    x, y = trace(page, "tr-sphere", "swimmer R n(t)")
    one = page.tables["series"][page.tables["series"].group == 5].sort_values("time")
    last = one[["x1", "y1", "z1", "x2", "y2", "z2", "x3", "y3", "z3"]].to_numpy()[-1].reshape(3, 3)
    centre = last.mean(axis=0)
    np.testing.assert_allclose([x[-1], y[-1]], (5.0 * centre / np.linalg.norm(centre))[:2], rtol=1e-9)
    assert np.isclose(one.theta.iloc[-1], final[final.group == 5].theta_final.iloc[0], rtol=1e-12)
    frames = wait_for(page, """const el = document.querySelector('#tr-sphere .js-plotly-plot');
        return el && el._transitionData && el._transitionData._frames && el._transitionData._frames.length;""")
    assert frames > 10
    length = ("const x = document.querySelector('#tr-sphere .js-plotly-plot').data[2].x; "
              "return Array.from(x._inputArray || x).length;")
    full = page.execute_script(length)
    page.execute_script("""const el = document.querySelector('#tr-sphere .js-plotly-plot');
        Plotly.animate(el, null, {frame: {duration: 20, redraw: true}, transition: {duration: 0}});""")  # play
    wait_for(page, f"const n = (() => {{ {length} }})(); return n < {full};")
    assert trace(page, "tr-exposure", "arc from the start")
    assert severe_console_errors(page) == []
