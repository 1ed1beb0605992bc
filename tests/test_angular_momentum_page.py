"""alpha(E) of a run at L != 0 in headless Chromium, on a real stored run: coloured by the angular
momentum (one series per L), and switched to the geometric part theta_g, whose alphas the live figure
then shows (the stored alpha_geometric), while L = 0 keeps theta1's.  Every wait is for the state it
asserts."""
import numpy as np
import pytest
from selenium.webdriver.common.by import By

from chromium import dashboard_in_chromium, severe_console_errors, wait_for
from engine import runner
from engine import study as study_mod
from engine.store import Store

TURNING = """
[study]
name = "turning"
[initial]
family = "microcanonical"
states_per_energy = 3
replicas = 2
seed = 4
[[initial.grid]]
parameter = "energy"
values = [0.5, 1.0]
[[initial.grid]]
parameter = "angular_momentum"
values = [0.0, 0.5]
[integrate]
dt = 0.01
duration = 1000.0
[observe.msd]
segment = 100.0
[run]
n_boot = 20
"""


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    root = tmp_path_factory.mktemp("turning-store")
    store = Store(root)
    path = runner.run(study_mod.parse(study_mod.tomllib.loads(TURNING)), store, progress=False)
    with dashboard_in_chromium(root) as driver:
        driver.summary = store.read_table("turning", path.name, "summary")
        yield driver


def choose_colour(driver, value):
    """Open the colour-by dropdown and click the option ``value`` (once the page has offered it)."""
    find = f"return [...document.querySelectorAll('[role=option]')].find(o => o.innerText.trim() == '{value}')"
    for _ in range(3):
        driver.find_element(By.ID, "ae-colour").click()
        try:
            wait_for(driver, find + " !== undefined", 10)
            break
        except AssertionError:
            driver.find_element(By.TAG_NAME, "body").click()  # closed before the options arrived: again
    driver.execute_script(find.replace("return ", "") + ".click()")
    wait_for(driver, f"return document.getElementById('ae-colour').innerText.includes('{value}')")


def test_alpha_energy_colours_by_L_and_shows_the_geometric_part(page):
    page.get(page.base + "/alpha-energy")
    wait_for(page, "return document.querySelector('#alpha-graph .js-plotly-plot') !== null")
    choose_colour(page, "angular_momentum")
    raw = wait_for(page, "return (" + SERIES_JS + ")(2)")
    s = page.summary
    expected = {f"angular momentum L = {L:g}": sorted(g.alpha.dropna()) for L, g in s.groupby(s.angular_momentum)}
    assert set(raw) == set(expected)
    for name, values in expected.items():
        np.testing.assert_allclose(raw[name], values, rtol=1e-9)
    page.find_element(By.CSS_SELECTOR, "#ae-options input[value=geometric]").click()
    geometric = {f"angular momentum L = {L:g}": sorted(g.alpha_geometric.dropna()) for L, g in s.groupby(s.angular_momentum)}
    turning = "angular momentum L = 0.5"
    assert geometric[turning] != expected[turning]  # the drift made the raw walk ballistic; theta_g is not
    shown = wait_for(page, f"""const s = ({SERIES_JS})(2);
        return s && Math.abs(s['{turning}'][0] - {geometric[turning][0]}) < 1e-9 ? s : null;""")
    for name, values in geometric.items():
        np.testing.assert_allclose(shown[name], values, rtol=1e-9)
    assert severe_console_errors(page) == []


SERIES_JS = """function(n) {
    const el = document.querySelector('#alpha-graph .js-plotly-plot');
    if (!el || !el.data) return null;
    const out = {};
    el.data.filter(t => t.y && t.name && t.name.startsWith('angular momentum L =') && t.name.endsWith(' (each state)'))
           .forEach(t => out[t.name.replace(' (each state)', '')] = Array.from(t.y._inputArray || t.y).sort((a, b) => a - b));
    return Object.keys(out).length == n ? out : null;
}"""
