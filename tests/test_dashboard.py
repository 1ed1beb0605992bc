"""The dashboard: pure figure functions, store access, and real headless Chromium on a store made by
real small runs (every page, plotted points, the run selector, no console errors, path traversal)."""
import os
import shutil
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from dashboard import figures
from dashboard.data import Data, parse_run_ref
from engine import runner, study as study_mod
from engine.observables.moments import zeta_columns
from engine.store import Manifest, Store, StoreError

from chromium import (bad_axes, click_cell, click_point, click_until, dashboard_in_chromium,  # noqa: F401
                      select_points, severe_console_errors, trace_points, wait_for)

HERE = Path(__file__).parent


# ----------------------------------------------------------------------------- pure figures

def data_names(fig):
    """The legend entries of a figure's data series (the paper's reference marks left out)."""
    return [t.name for t in fig.data if not (t.name or "").startswith("paper:")]


def test_alpha_and_d_figures_plot_every_group():
    summary = pd.DataFrame({"energy": [0.2, 0.5, 1.0, 1.3], "alpha": [1.9, 1.6, 1.0, 0.95], "alpha_lo": [1.8, 1.5, 0.9, 0.9],
                            "alpha_hi": [2.0, 1.7, 1.1, 1.0], "D": [0.01, 0.02, 0.2, 0.3], "D_lo": [0.0, 0.01, 0.1, 0.2],
                            "D_hi": [0.02, 0.03, 0.3, 0.4], "run": ["a/x"] * 4})
    fig = figures.alpha_energy_figure(summary)
    assert list(fig.data[0].x) == [0.2, 0.5, 1.0, 1.3] and len(fig.layout.shapes) >= 3  # regimes shaded
    d = figures.d_energy_figure(summary, reference=True)
    assert any("0.32" in (t.name or "") for t in d.data)
    slope = np.diff(d.data[-1].y) / np.diff(d.data[-1].x)
    np.testing.assert_allclose(slope, 0.32)
    assert not any("0.32" in (t.name or "") for t in figures.d_energy_figure(summary, reference=False).data)
    # families of one run (a phase-difference grid) are drawn apart, not zig-zagging through one line
    families = pd.concat([summary.assign(phase_difference=1.0), summary.assign(phase_difference=0.39)])
    names = data_names(figures.alpha_energy_figure(families))
    assert names == ["Δφ = 0.39", "Δφ = 1"]  # one run: its id not repeated; sorted by value
    # labelled by the study's own definition: normal_modes sets phases[1] - phases[2], the paper's phi2 - phi3
    cartesian = families.assign(phase_1=0.0, phase_3=0.0, phase_2=families.phase_difference)
    assert data_names(figures.alpha_energy_figure(cartesian)) == ["φ₂ − φ₃ = 0.39", "φ₂ − φ₃ = 1"]
    shape = pd.concat([summary.assign(phase_difference=p, phase_1=p + 0.5, phase_2=0.5, phase_3=0.0)
                       for p in (np.pi / 2, np.pi / 8, 3 * np.pi / 2)])
    assert data_names(figures.alpha_energy_figure(shape)) == ["φ₁ − φ₂ = π/8", "φ₁ − φ₂ = π/2",
                                                                         "φ₁ − φ₂ = 3π/2"]
    two = pd.concat([families, families.assign(run="b/y")])
    assert data_names(figures.alpha_energy_figure(two)) == ["a/x, Δφ = 0.39", "a/x, Δφ = 1",
                                                                       "b/y, Δφ = 0.39", "b/y, Δφ = 1"]
    assert [figures.pi_text(v) for v in (0.0, np.pi, -np.pi / 2, 2 * np.pi / 3, 1.0, np.nan)] == \
        ["0", "π", "−π/2", "2π/3", "1", "not set"]
    # error bars: the bootstrap interval widened by the window systematic
    bars = figures.alpha_energy_figure(summary.assign(alpha_sys=0.05)).data[0].error_y
    np.testing.assert_allclose(bars.array, summary.alpha_hi - summary.alpha + 0.05)


def test_a_large_run_is_drawn_as_medians_per_energy_and_a_coarsened_map(rng):
    """A 100 x 600 map (6e4 groups, more than figures.MAX_POINTS): alpha(E) becomes one point per energy,
    the median over the row with its 16-84% quantiles; with MAX_CELLS lowered below the grid, the heatmap
    holds block means of the cells, each block's mean exactly."""
    energies, phases = np.linspace(0.1, 1.5, 100), np.linspace(0, 3, 600)
    e, p = np.meshgrid(energies, phases, indexing="ij")
    alpha = 1 + e + 0.1 * rng.standard_normal(e.shape)
    summary = pd.DataFrame({"group": np.arange(e.size), "energy": e.ravel(), "energy_target": e.ravel(),
                            "phase_difference": p.ravel(), "alpha": alpha.ravel()})
    fig = figures.alpha_energy_figure(summary)
    trace, paper = fig.data
    assert len(trace.x) == 100 and "median" in trace.name and paper.name.startswith("paper:")
    np.testing.assert_allclose(trace.y, np.median(alpha, axis=1))
    old = figures.MAX_CELLS
    try:
        figures.MAX_CELLS = 20_000
        heat = figures.phase_map_figure(summary, "energy_target", "phase_difference", "alpha").data[0]
    finally:
        figures.MAX_CELLS = old
    z = np.asarray(heat.z)
    assert z.size <= 20_000 and z.shape == (150, 100)  # the longer axis coarsened by 2 until it fits: 4
    np.testing.assert_allclose(z[:, 7], alpha[7].reshape(150, 4).mean(axis=1))
    np.testing.assert_allclose(heat.y, phases.reshape(150, 4).mean(axis=1))


def test_alpha_energy_marks_the_papers_values_ensembles_as_bands_and_alpha_outside_0_2():
    """The SI example (alpha = 1.85 at the energy of its initial condition, A = 1.3, phi2 = pi/8) as a
    star, the regime onsets labelled; random states (two per energy) as markers with a median line and
    a 16-84% band, not a line through the samples; alpha beyond [0, 2] drawn as open diamonds."""
    from engine import Parameters, initial, model
    from engine.paper import ALPHA_MSD_EXAMPLE, MSD_EXAMPLE_ENERGY

    q, v = initial.normal_modes(Parameters(), [[1.3, 1.3, 1.3]], [[0.0, np.pi / 8, 0.0]])
    np.testing.assert_allclose(model.energy(Parameters(), q, v), MSD_EXAMPLE_ENERGY, rtol=1e-6)
    target = np.repeat([0.2, 0.5, 1.0], 2)
    summary = pd.DataFrame({"group": range(6), "energy": target + [0, 1e-3] * 3, "energy_target": target,
                            "alpha": [2.2, 1.9, 1.5, 1.3, 1.0, 0.9], "run": "a/x", "n_trajectories": 3})
    fig = figures.alpha_energy_figure(summary)
    states, band, median, star = fig.data
    assert states.mode == "markers" and list(states.marker.symbol) == ["diamond-open"] + ["circle"] * 5
    assert "outside [0, 2]" in states.text[0] and states.text[1] == ""
    np.testing.assert_allclose(median.y, [2.05, 1.4, 0.95])
    assert band.fill == "toself" and len(band.x) == 6
    assert (star.x[0], star.y[0]) == (MSD_EXAMPLE_ENERGY, ALPHA_MSD_EXAMPLE) and star.marker.symbol == "star"
    texts = [a.text.strip() for a in fig.layout.annotations]
    assert texts == ["paper: ballistic begins to end (0.35)", "paper: diffusion begins (0.7)"]
    logged = figures.alpha_energy_figure(summary, log_x=True)  # labels in log10 of E on a log axis
    assert [a.x for a in logged.layout.annotations] == pytest.approx(list(np.log10([0.35, 0.7])))
    one = summary.drop_duplicates("energy_target")  # one state per energy: a line through them
    assert figures.alpha_energy_figure(one).data[0].mode == "markers+lines"


def test_nu_alpha_and_phase_map_figures():
    summary = pd.DataFrame({"group": range(4), "energy": [0.4, 0.5, 0.6, 0.65], "alpha": [1.8, 1.6, 1.4, 1.3],
                            "nu": [1.2, 1.4, 1.6, 1.7], "x": [0, 1, 0, 1.0], "y": [0, 0, 1, 1.0]})
    fig = figures.nu_alpha_figure(summary)
    assert len(fig.data[0].x) == 4 and "3 − ν" in fig.data[1].name
    pm = figures.phase_map_figure(summary, "x", "y", "alpha")
    assert np.asarray(pm.data[0].z).shape == (2, 2)
    assert "no phase map" in figures.phase_map_figure(summary, "x", "missing").layout.annotations[0].text


def test_shape_sphere_path_is_on_the_unit_sphere_and_exposure_has_three_masses():
    from engine import Parameters, initial

    q, _ = initial.normal_modes(Parameters(), [[0.5, 0.5, 0.5]] * 50, np.linspace(0, 6, 150).reshape(50, 3))
    df = pd.DataFrame(q.reshape(50, 6), columns=["x1", "y1", "x2", "y2", "x3", "y3"]).assign(time=np.arange(50.0))
    sphere = figures.shape_sphere_figure(df)
    path = sphere.data[1]
    np.testing.assert_allclose(np.asarray(path.x) ** 2 + np.asarray(path.y) ** 2 + np.asarray(path.z) ** 2, 1.0)
    assert np.all(np.asarray(path.z) > 0)  # near-equilateral shapes: the upper hemisphere
    assert len(figures.long_exposure_figure(df).data) == 3


def test_conventions_colour_by_log_colours_and_a_slope_line_that_stays_positive():
    """Axis titles carry symbols and units; psi1 is ticked in multiples of pi; D on a map is log10; a
    colour-by column pools the runs; the D slope line never goes below half the smallest D (log axes)."""
    summary = pd.DataFrame({"group": range(4), "energy": [0.8, 0.9, 1.0, 1.1], "alpha": 1.0, "alpha_lo": 0.95,
                            "alpha_hi": 1.05, "D": [1e-3, 0.3, 0.33, 0.37], "D_lo": 0.0, "D_hi": 0.4,
                            "run": ["a/x", "a/x", "b/y", "b/y"], "J1_over_J2": [0.2, 0.4, 0.2, 0.4],
                            "psi1": [1.0, 1.0, 4.0, 4.0], "phase_difference": [0.4, 1.2, 0.4, 1.2]})
    fig = figures.alpha_energy_figure(summary)
    assert fig.layout.xaxis.title.text == "energy E [k L²]" and fig.layout.yaxis.title.text == "MSD exponent α"
    assert "group %{customdata[0]}" in fig.data[0].hovertemplate and "n = " in fig.data[0].hovertemplate
    by = figures.alpha_energy_figure(summary, by="phase_difference")
    assert data_names(by) == ["Δφ = 0.4", "Δφ = 1.2"] and all(len(t.x) == 2 for t in by.data[:2])
    assert figures.colour_choices(summary) == ["run and family", "run", "J1_over_J2", "psi1", "phase_difference"]
    with pytest.raises(ValueError, match="cannot colour by"):
        figures.alpha_energy_figure(summary, by="nothing")
    line = [t for t in figures.d_energy_figure(summary, log_axes=True).data if "0.32" in t.name][0]
    assert min(line.y) >= 0.5 * summary.D.min()
    heat = figures.phase_map_figure(summary, "J1_over_J2", "psi1", "D")
    np.testing.assert_allclose(np.nanmin(np.asarray(heat.data[0].z, float)), np.log10(1e-3))
    assert heat.data[0].colorbar.title.text == "log₁₀ D" and list(heat.layout.yaxis.ticktext)[:3] == ["0", "π/2", "π"]
    assert heat.layout.template.layout.xaxis.exponentformat == "power"


def test_sections_turning_points_spectra_and_comparison_figures(rng):
    points = pd.DataFrame({"energy": np.repeat([0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8], 50),
                           "J1_over_J2": rng.random(400), "psi1": 2 * np.pi * rng.random(400)})
    panels = figures.poincare_panels_figure(points)
    assert len(panels.data) == figures.MAX_PANELS  # eight energies: six evenly chosen
    assert [a.text for a in panels.layout.annotations] == ["E = 0.1", "E = 0.2", "E = 0.4", "E = 0.5", "E = 0.7", "E = 0.8"]
    assert all(np.asarray(t.z).sum() > 0 for t in panels.data)
    t = np.arange(0, 200.0, 0.5)
    series = pd.DataFrame({"trajectory": 0, "time": t, "theta": np.sin(2 * np.pi * t / 40)})  # turns every 20
    turns = figures.turning_points_figure(series, window=2.0)
    np.testing.assert_allclose(turns.data[1].x, 10.0 + 20.0 * np.arange(10), atol=1.0)  # the extrema of sin
    coarse = pd.DataFrame({"trajectory": 0, "time": np.arange(0, 3000.0, 2.5), "theta": rng.standard_normal(1200)})
    assert "Nyquist" in figures.spectrum_figure(coarse).layout.title.text and figures.nyquist_warning(coarse)
    assert figures.nyquist_warning(series) is None
    from engine import comparison

    base = pd.DataFrame({"group": [0, 1], "energy": [0.3, 0.6], "alpha": [1.9, 1.5], "alpha_lo": [1.85, 1.45],
                         "alpha_hi": [1.95, 1.55]})
    moved = base.assign(alpha=[1.9, 1.8], alpha_lo=[1.85, 1.75], alpha_hi=[1.95, 1.85])
    fig = figures.comparison_figure(comparison.paired(base, moved), run="x/y")
    assert sorted(t.name for t in fig.data) == ["agree (intervals overlap or |Δα| ≤ 0.02)", "differ"]
    agree = [t for t in fig.data if t.name.startswith("agree")][0]
    assert [list(c[:2]) for c in agree.customdata] == [["0", "x/y"]]  # a click opens the group of run b
    d = figures.comparison_figure(comparison.paired(base.assign(D=base.alpha, D_lo=base.alpha_lo, D_hi=base.alpha_hi),
                                                    moved.assign(D=moved.alpha, D_lo=moved.alpha_lo, D_hi=moved.alpha_hi),
                                                    "D"), column="D")
    assert d.layout.yaxis.title.text.startswith("ΔD = D(b) − D(a) [rad²") and "agree (intervals overlap)" in d.data[-1].name


def test_empty_inputs_give_a_message_not_an_error():
    for fig in (figures.alpha_energy_figure(pd.DataFrame()), figures.nu_alpha_figure(pd.DataFrame()),
                figures.poincare_figure(pd.DataFrame()), figures.theta_figure(pd.DataFrame()),
                figures.spectrum_figure(pd.DataFrame()), figures.msd_fit_figure(pd.DataFrame(), None, None),
                figures.zeta_figure(None), figures.bouts_figure(pd.DataFrame(), None),
                figures.nu_scan_figure(pd.DataFrame(), None), figures.poincare_panels_figure(pd.DataFrame()),
                figures.turning_points_figure(pd.DataFrame(), 10.0), figures.comparison_figure(pd.DataFrame())):
        assert fig.layout.annotations and fig.layout.annotations[0].text


@pytest.mark.parametrize("ref", ["../etc/passwd", "/etc/passwd", "a/../../b", "smoke/..", "smoke/20260101-000000-abc/..",
                                 "smoke", "..%2F..", "smoke/20260101-000000-abcdef/x"])
def test_run_references_outside_the_store_are_refused(ref):
    with pytest.raises(StoreError):
        parse_run_ref(ref)


# ----------------------------------------------------------------------------- a real store

TINY_MAP = {  # a 6 x 2 map of (energy, phase difference) with Poincare sections at six energies
    "study": {"name": "tiny-map"},
    "initial": {"replicas": 2, "seed": 4, "grid": [{"parameter": "energy", "values": [0.2, 0.45, 0.7, 0.95, 1.2, 1.45]},
                                                   {"parameter": "phase_difference", "values": [0.4, 1.2]}]},
    "integrate": {"dt": 0.01, "duration": 400.0},
    "observe": {"msd": {"segment": 100.0, "window": [5.0, 40.0]}, "poincare": {}},
    "run": {"n_boot": 20},
}


TINY_ATLAS = {  # 20 microcanonical states at each of three energies, with Lyapunov exponents and sections
    "study": {"name": "tiny-atlas"},
    "initial": {"family": "microcanonical", "states_per_energy": 20, "replicas": 1, "seed": 4,
                "grid": [{"parameter": "energy", "values": [0.2, 0.5, 1.2]}]},
    "integrate": {"dt": 0.02, "duration": 2000.0},
    "observe": {"msd": {"segment": 200.0}, "lyapunov": {}, "poincare": {}},
    "run": {"n_boot": 20},
}
TINY_SECTION = {  # a 4 x 4 alpha map on the section's coordinates (J1/J2, psi1) at E = 0.5
    "study": {"name": "tiny-section"},
    "initial": {"family": "section", "energy": [0.5], "replicas": 1,
                "grid": [{"parameter": "J1_over_J2", "values": [0.125, 0.375, 0.625, 0.875]},
                         {"parameter": "psi1", "values": [0.8, 2.4, 3.9, 5.5]}]},
    "integrate": {"dt": 0.02, "duration": 2000.0},
    "observe": {"msd": {"segment": 200.0}},
    "run": {"n_boot": 20},
}
TINY_COARSE = {  # a time step too large for the stretch mode: some trajectories are excluded (INACCURATE_ENERGY)
    "study": {"name": "tiny-coarse"},
    "initial": {"energy": [0.3, 1.2], "replicas": 3, "seed": 3},
    "integrate": {"dt": 0.5, "duration": 500.0},
    "observe": {"msd": {"segment": 50.0, "window": [5.0, 20.0]}},
    "run": {"n_boot": 20},
}


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    root = tmp_path_factory.mktemp("dash-store")
    st = Store(root)
    run_id, path = st.new_run("dmg-table")  # first (the oldest): a complete run whose summary is damaged
    st.write_manifest(path, Manifest(study_name="dmg-table", run_id=run_id, status="complete", progress=1.0))
    (path / "summary.parquet").write_bytes(b"PAR1 this is not a Parquet file")
    _, path = st.new_run("dmg-manifest")  # and one whose manifest is not an object
    (path / "manifest.json").write_text("[1, 2]")
    time.sleep(1.1)  # the next run ids sort after these
    runner.run(study_mod.parse(TINY_ATLAS), st, progress=False)  # before tiny-map: the latest sections stay tiny-map's
    runner.run(study_mod.parse(TINY_SECTION), st, progress=False)
    runner.run(study_mod.parse(TINY_COARSE), st, progress=False)
    runner.run(study_mod.parse(TINY_MAP), st, progress=False)  # first: tiny-b stays the latest run
    runner.run(study_mod.load(HERE / "studies" / "tiny.toml"), st, progress=False)
    # the same groups with half the time step, for the comparison page
    runner.run(study_mod.load(HERE / "studies" / "tiny.toml", ['study.name="tiny-dt"', "integrate.dt=0.005"]), st,
               progress=False, overrides=["integrate.dt=0.005"], label="half dt")
    raw = study_mod.Study.model_validate(__import__("tomllib").loads((HERE / "studies" / "tiny.toml").read_text()))
    other = raw.model_dump()
    other["study"]["name"] = "tiny-b"
    other["initial"]["energy"] = [0.4, 0.9]
    other["observe"]["lyapunov"]["running"] = True  # the running lambda(t) on the group page
    runner.run(study_mod.parse(other), st, progress=False)
    run_id, path = st.new_run("broken")  # a failed run with no tables
    st.write_manifest(path, Manifest(study_name="broken", run_id=run_id, status="failed", progress=0.2))
    return st


def test_default_run_is_the_latest_with_the_needed_table_and_views_hold_still(store):
    from dashboard import state

    state.set_store(store.root)
    assert state.selected(None)[0].startswith("tiny-b/")  # the latest run with a summary
    assert state.selected(None, "poincare")[0].startswith("tiny-map/")  # the latest with sections
    assert state.selected(["tiny/20260101-000000-abcdef"], "poincare") == ["tiny/20260101-000000-abcdef"]
    fig = state.hold(figures.alpha_energy_figure(pd.DataFrame()), ["a/1", "b/2"], True)
    assert fig.layout.uirevision == "a/1|b/2|True"  # the same view keeps its zoom across redraws


def test_data_layer_reads_and_refuses(store):
    data = Data(store.root)
    cat = data.catalogue()
    assert set(cat.study) == {"tiny", "tiny-dt", "tiny-b", "tiny-map", "tiny-atlas", "tiny-section", "tiny-coarse",
                              "broken", "dmg-table", "dmg-manifest"}
    dt = cat[cat.study == "tiny-dt"].iloc[0]  # the catalogue says how the run differs and what it is
    assert (dt.overrides, dt.label, dt.description, dt.replicas, dt["dt"]) == ("integrate.dt=0.005", "half dt",
                                                                            "runner tests", 3, 0.005)
    refs = [f"{r.study}/{r.run_id}" for r in cat.itertuples() if r.study in ("tiny", "tiny-b")]
    assert len(data.tables(refs, "summary")) == 5
    broken = cat[cat.study == "broken"].iloc[0]
    assert data.table(f"broken/{broken.run_id}", "summary") is None


# ----------------------------------------------------------------------------- the browser

@pytest.fixture(scope="module")
def browser(store):
    with dashboard_in_chromium(store.root) as driver:
        yield driver


SHOTS = Path(os.environ["THREEBODY_SCREENSHOTS"]) if os.environ.get("THREEBODY_SCREENSHOTS") else None


def trace_names(driver, graph_id):
    return driver.execute_script(f"return document.querySelector('#{graph_id} .js-plotly-plot').data.map(t => t.name)")


def shot(driver, name, tmp_path, full_page=False):
    """Screenshot the page (the whole scrolled height when full_page) for docs/screenshots, after checking
    that every axis of its figures has a finite, data-driven range (chromium.bad_axes)."""
    time.sleep(0.8)
    assert bad_axes(driver) == []
    if full_page:
        width, height = driver.get_window_size()["width"], driver.get_window_size()["height"]
        driver.set_window_size(width, driver.execute_script("return document.body.scrollHeight") + 140)
        time.sleep(1.5)  # plotly relayouts the graphs to the new width/height
    driver.save_screenshot(str((SHOTS or tmp_path) / f"{name}.png"))
    if full_page:
        driver.set_window_size(width, height)


def test_every_page_loads_with_data(browser, store, tmp_path):
    if SHOTS:
        SHOTS.mkdir(parents=True, exist_ok=True)
    browser.get(browser.base + "/")
    rows = wait_for(browser, "return document.querySelectorAll('#runs-table tbody tr').length > 3 && "
                             "document.querySelectorAll('#runs-table tbody tr').length")
    assert rows >= 4  # header + 3 runs
    assert "runner tests [run with --set integrate.dt=0.005]" in browser.find_element("id", "runs-table").text  # as run
    shot(browser, "runs", tmp_path)
    browser.get(browser.base + "/alpha-energy")
    points = trace_points(browser, "alpha-graph")
    assert max(points) == 2  # default: the latest run with a summary (tiny-b, two energies)
    cat = store.catalogue()
    tiny_b = store.read_table("tiny-b", cat[cat.study == "tiny-b"].run_id.iloc[0], "summary")
    diffusive = int(tiny_b.D.notna().sum())  # D only where |alpha - 1| <= 0.1
    if diffusive:
        assert trace_points(browser, "d-graph")[0] == diffusive  # the data; the paper slope line follows
    else:
        wait_for(browser, "return document.querySelector('#d-graph').textContent.includes('no diffusive groups')")
    shot(browser, "alpha_energy", tmp_path)
    browser.get(browser.base + "/levy")
    assert trace_points(browser, "levy-graph")[0] >= 1
    click_point(browser, "levy-graph", 0)
    wait_for(browser, "return window.location.pathname === '/group' && window.location.search.includes('group=')")
    assert trace_points(browser, "gr-msd")[0] > 5  # a point of nu vs alpha opens its group's MSD
    browser.get(browser.base + "/alpha-energy")
    trace_points(browser, "alpha-graph")
    click_point(browser, "alpha-graph", 1)
    wait_for(browser, "return window.location.pathname === '/group'")
    assert trace_points(browser, "gr-msd")[0] > 5  # and a point of alpha(E)
    browser.get(browser.base + "/levy")
    trace_points(browser, "levy-graph")
    shot(browser, "levy", tmp_path)
    browser.get(browser.base + "/trajectory")
    assert trace_points(browser, "tr-theta")[0] > 100
    assert trace_points(browser, "tr-spectrum")[0] > 10
    assert trace_points(browser, "tr-sphere")[1] > 100  # the w/|w| path (trace 0 is the sphere)
    assert trace_points(browser, "tr-exposure") == [2000, 2000, 2000]  # three masses, every stored time
    shot(browser, "trajectory", tmp_path, full_page=True)
    browser.get(browser.base + "/phase-map")
    wait_for(browser, "return document.body.innerText.includes('no 2-D grid')")
    # with no selection each page shows the latest run that has the table it needs: the latest run
    # (tiny-b) has no sections, so the Poincare page falls back to the one that does (tiny-map)
    browser.get(browser.base + "/poincare")
    assert all(n > 10 for n in trace_points(browser, "pc-graph")[1:])
    assert severe_console_errors(browser) == [] and bad_axes(browser) == []


def select_only(driver, study):
    """On the runs page, tick exactly the runs of ``study`` (ticking again where a tick was lost to a
    redraw of the table by the poll)."""
    driver.get(driver.base + "/")
    wait_for(driver, "return document.querySelectorAll('#runs-table tbody tr input[type=checkbox]').length >= 4")
    done = f"""const t = document.getElementById('runs-selection').innerText;
        return t.startsWith('selected: ') && t.slice(10).split(', ').every(r => r.startsWith('{study}/'));"""
    for _ in range(3):
        rows = driver.execute_script("return Array.from(document.querySelectorAll('#runs-table tbody tr')).slice(1)"
                                     ".map(r => [r.innerText, r.querySelector('input').checked])")
        for i, (text, checked) in enumerate(rows):
            if (text.split()[0] == study) != checked:
                driver.execute_script(f"document.querySelectorAll('#runs-table tbody tr input[type=checkbox]')[{i}].click()")
                time.sleep(0.3)
        try:
            return wait_for(driver, done, 8)
        except AssertionError:
            continue
    raise AssertionError(f"could not select only {study}: "
                         + driver.execute_script("return document.getElementById('runs-selection').innerText"))


def test_phase_map_and_poincare_pages_show_a_sections_run(browser, store, tmp_path):
    """The 2 x 2 map run: a 2 x 2 heatmap of alpha, and a section density image with highlighted
    trajectories (points counted in the live figure)."""
    select_only(browser, "tiny-map")
    browser.find_element("id", "nav-phase_map").click()
    shape = wait_for(browser, """
        const el = document.querySelector('#pm-graph .js-plotly-plot');
        if (!el || !el.data || !el.data.length || !el.data[0].z) return null;
        const z = el.data[0].z;  // plotly keeps a 2-D typed array as {shape, _inputArray}
        return z.shape ? String(z.shape).split(',').map(Number) : [z.length, z[0].length];""")
    assert sorted(shape) == [2, 6]
    shot(browser, "phase_map", tmp_path)
    # a cell opens its group's MSD and bouts (clicked again while a late redraw of the map replaces the plot)
    click_until(browser, lambda: click_cell(browser, "pm-graph"),
                "return window.location.pathname === '/group' && window.location.search.includes('tiny-map')")
    assert trace_points(browser, "gr-msd")[0] > 5
    browser.find_element("id", "nav-poincare").click()
    density = wait_for(browser, """
        const el = document.querySelector('#pc-graph .js-plotly-plot');
        if (!el || !el.data || el.data.length < 2 || !el.data[0].z) return null;
        const z = el.data[0].z;  // plotly keeps it as {_inputArray: rows of typed arrays} or as rows
        const sum = a => typeof a === 'number' ? a : Array.from(a).reduce((s, b) => s + sum(b), 0);
        return sum(z._inputArray || z);""")
    assert density > 0
    assert all(n > 10 for n in trace_points(browser, "pc-graph")[1:])  # the highlighted trajectories' crossings
    shot(browser, "poincare", tmp_path)
    assert severe_console_errors(browser) == [] and bad_axes(browser) == []


def test_group_page_shows_the_msd_fit_the_moments_and_the_bout_tail(browser, store, tmp_path):
    """/group?run=...&group=G: the MSD of both estimators with the fitted line and the t, t^2 guides
    (the fit window shaded) and the 95% band over the replicas around the mean, zeta(q) with its
    bootstrap bars and bilinear fit, the bout histogram and the nu(t_min) scan where the tail has 50
    bouts; the fit text states alpha with both errors."""
    cat = store.catalogue()
    run = cat[cat.study == "tiny"].run_id.iloc[0]
    summary = store.read_table("tiny", run, "summary")
    g = int(summary.sort_values("n_bouts").group.iloc[-1])  # the group with the most bouts
    browser.get(browser.base + f"/group?run=tiny/{run}&group={g}")
    names = wait_for(browser, """
        const el = document.querySelector('#gr-msd .js-plotly-plot');
        return el && el.data && el.data.length >= 4 && el.data.map(t => t.name);""")
    assert names[:2] == ["95% band over replicas (segments)", "MSD (segments)"]
    assert any(n.startswith("fit: α") for n in names) and "∝ t²" in names
    band, msd = wait_for(browser, """
        const el = document.querySelector('#gr-msd .js-plotly-plot');
        const values = a => Array.from(a._inputArray || a);
        return [values(el.data[0].y), values(el.data[1].y)];""")
    upper, lower = np.array(band[:len(msd)]), np.array(band[len(msd):][::-1])
    assert (lower <= np.array(msd)).all() and (np.array(msd) <= upper).all() and (upper > lower).any()
    assert wait_for(browser, "return document.querySelector('#gr-fit').textContent.includes('95% bootstrap')")
    assert trace_points(browser, "gr-zeta")[0] == len(zeta_columns(summary.columns))
    bars = wait_for(browser, """
        const t = document.querySelector('#gr-zeta .js-plotly-plot').data[0];
        return t.error_y && t.error_y.visible !== false && Array.from(t.error_y.array._inputArray || t.error_y.array);""")
    assert len(bars) == len(zeta_columns(summary.columns)) and max(bars) > 0  # zeta(q)'s bootstrap bars
    assert trace_points(browser, "gr-bouts")[0] > 3
    row = summary[summary.group == g].iloc[0]
    if np.isfinite(row.nu):
        assert any(n.startswith("fit: ν") for n in trace_names(browser, "gr-bouts"))
        assert trace_points(browser, "gr-scan")[0] >= 1
    shot(browser, "group", tmp_path)
    assert severe_console_errors(browser) == [] and bad_axes(browser) == []


def test_group_page_shows_the_running_lyapunov_estimate(browser, store, tmp_path):
    """tiny-b kept lambda(t): the group page draws the median over its three replicas at every kept time,
    the band, and each replica's lambda at the end, which is the stored trajectories' lyapunov."""
    ref = ref_of(store, "tiny-b")
    rows = store.read_table(*parse_run_ref(ref), "lyapunov_time")
    final = store.read_table(*parse_run_ref(ref), "trajectories")
    browser.get(browser.base + f"/group?run={ref}&group=1")
    names = wait_for(browser, "const el = document.querySelector('#gr-lyapunov .js-plotly-plot');"
                              "return el && el.data && el.data.length >= 4 && el.data.map(t => t.name)")
    assert names[1] == "median λ(t)" and names[-1].startswith("each trajectory at t = ")
    points = trace_points(browser, "gr-lyapunov")
    assert points[1] == (rows.group == 1).sum() and points[-1] == (final.group == 1).sum() == 3
    ys = browser.execute_script("const d = document.querySelector('#gr-lyapunov .js-plotly-plot').data;"
                                "return Array.from(d[d.length - 1].y._inputArray || d[d.length - 1].y)")
    np.testing.assert_allclose(sorted(ys), sorted(final[final.group == 1].lyapunov))
    shot(browser, "group_lyapunov", tmp_path, full_page=True)
    browser.get(browser.base + f"/group?run={ref_of(store, 'tiny')}&group=1")  # a run that did not keep it
    wait_for(browser, "return document.querySelector('#gr-lyapunov').textContent.includes('set running = true')")


def test_groups_brushed_on_alpha_energy_are_ringed_on_nu_alpha_and_the_phase_map(browser, store, tmp_path):
    """Linked brushing: a box selection of groups on alpha(E) rings the same groups on nu vs alpha (at
    their (alpha, nu)) and on the phase map (at their cells); the button clears the brush."""
    ref = ref_of(store, "tiny-b")
    summary = store.read_table(*parse_run_ref(ref), "summary")
    browser.get(browser.base + f"/alpha-energy?runs={ref}")
    assert trace_points(browser, "alpha-graph")[0] == 2
    select_points(browser, "alpha-graph", [0, 1])
    wait_for(browser, f"const el = document.getElementById('ae-brushed'); return el && el.innerText.startsWith("
                      f"'2 groups brushed in {ref}')")
    browser.find_element("id", "nav-levy").click()
    fitted = summary.dropna(subset=["nu", "alpha"])
    ring = wait_for(browser, "const el = document.querySelector('#levy-graph .js-plotly-plot');"
                             "const t = el && el.data && el.data.find(t => (t.name || '').startsWith('brushed'));"
                             "return t && [Array.from(t.x._inputArray || t.x), Array.from(t.y._inputArray || t.y)]")
    assert len(fitted) >= 1
    np.testing.assert_allclose(sorted(ring[0]), sorted(fitted.alpha))
    np.testing.assert_allclose(sorted(ring[1]), sorted(fitted.nu))
    grid = ref_of(store, "tiny-map")  # a run with a 2-D grid: brush two of its groups, see their cells ringed
    cells = store.read_table(*parse_run_ref(grid), "summary").set_index("group")
    browser.get(browser.base + f"/alpha-energy?runs={grid}")
    trace_points(browser, "alpha-graph")
    groups = browser.execute_script("const t = document.querySelector('#alpha-graph .js-plotly-plot').data[0];"
                                    "return (t.customdata._inputArray || t.customdata).slice(0, 2).map(c => c[0])")
    select_points(browser, "alpha-graph", [0, 1])
    wait_for(browser, "const el = document.getElementById('ae-brushed'); return el && el.innerText.startsWith('2 groups')")
    browser.get(browser.base + f"/phase-map?runs={grid}")  # a fresh load: the brush is kept for the session
    ring = wait_for(browser, "const el = document.querySelector('#pm-graph .js-plotly-plot');"
                             "const t = el && el.data && el.data.find(t => (t.name || '').startsWith('brushed'));"
                             "return t && [el.layout.xaxis.title.text, Array.from(t.x._inputArray || t.x),"
                             "Array.from(t.y._inputArray || t.y)]")
    assert ring[0] == figures.label("energy_target")  # the map's default axes: the grid's energy and phase
    expected = cells.loc[[int(g) for g in groups]]
    assert sorted(zip(ring[1], ring[2])) == sorted(zip(expected.energy_target, expected.phase_difference))
    assert "2 groups brushed on α(E) are ringed" in browser.find_element("id", "pm-message").text
    shot(browser, "phase_map_brushed", tmp_path)
    browser.find_element("id", "nav-alpha_energy").click()
    wait_for(browser, "return document.getElementById('ae-brush-clear')").click()
    wait_for(browser, "return document.getElementById('ae-brush-message').innerText.startsWith('Box or lasso')")
    browser.find_element("id", "nav-phase_map").click()
    wait_for(browser, "const el = document.querySelector('#pm-graph .js-plotly-plot');"
                      "return el && el.data && !el.data.some(t => (t.name || '').startsWith('brushed'))")  # the rings are gone
    assert severe_console_errors(browser) == [] and bad_axes(browser) == []


def test_run_selector_changes_what_is_plotted(browser, store):
    select_only(browser, "tiny")  # the ticks shown are the session's selection; select_only sets them
    browser.find_element("id", "nav-alpha_energy").click()
    points = trace_points(browser, "alpha-graph")
    assert points[0] == 3 and any(n.startswith("tiny/") for n in trace_names(browser, "alpha-graph"))
    assert severe_console_errors(browser) == [] and bad_axes(browser) == []


def test_atlas_page_shows_the_shell_classes_the_coloured_section_and_the_section_map(browser, store, tmp_path):
    """/atlas: stacked class fractions at the three energies (summing to one), a violin per energy, alpha
    against lambda for every sample, the alpha-coloured section of the chosen energy, the 4 x 4 section
    map; a point of alpha against lambda opens its group."""
    browser.get(browser.base + "/atlas")
    wait_for(browser, "return document.getElementById('at-message').innerText.includes('60 samples at 3 energies')")
    assert all(n == 3 for n in trace_points(browser, "at-fractions"))
    total = browser.execute_script("""
        const d = document.querySelector('#at-fractions .js-plotly-plot').data;
        return [0, 1, 2].map(i => d.reduce((s, t) => s + Array.from(t.y._inputArray || t.y)[i], 0));""")
    np.testing.assert_allclose(total, 1.0)
    assert len(trace_points(browser, "at-violin")) == 3
    assert trace_points(browser, "at-lyapunov") == [60]
    assert wait_for(browser, """
        const el = document.querySelector('#at-section .js-plotly-plot');
        return el && el.data && el.data[0].z && el.layout.title.text.includes('samples with crossings');""")
    shape = wait_for(browser, """
        const el = document.querySelector('#at-map .js-plotly-plot');
        if (!el || !el.data || !el.data.length || !el.data[0].z) return null;
        const z = el.data[0].z;
        return z.shape ? String(z.shape).split(',').map(Number) : [z.length, z[0].length];""")
    assert shape == [4, 4]
    shot(browser, "atlas", tmp_path, full_page=True)
    click_until(browser, lambda: click_point(browser, "at-lyapunov", 3),
                "return window.location.pathname === '/group' && window.location.search.includes('tiny-atlas')")
    assert trace_points(browser, "gr-msd")[0] > 5
    assert severe_console_errors(browser) == [] and bad_axes(browser) == []


def test_path_traversal_in_the_url_is_refused(browser):
    browser.get(browser.base + "/trajectory?run=../../etc/passwd&group=0")
    wait_for(browser, "return document.getElementById('tr-message') && "
                      "document.getElementById('tr-message').innerText.includes('refused')")
    browser.get(browser.base + "/trajectory?run=tiny%2F..%2F..%2Fetc&group=0")
    wait_for(browser, "return document.getElementById('tr-message').innerText.includes('refused')")


def test_damaged_runs_show_a_message_not_an_error(browser, store):
    """A run whose manifest is not JSON is listed as damaged with the reason; a page asked for a run whose
    summary is damaged says so in its message (no server error, no console error)."""
    browser.get(browser.base + "/")
    wait_for(browser, "return document.body.innerText.includes('damaged run(s)')")
    assert wait_for(browser, "return document.body.innerText.includes('not a JSON object')")
    cat = store.catalogue()
    run = cat[cat.study == "dmg-table"].run_id.iloc[0]
    browser.get(browser.base + f"/group?run=dmg-table/{run}&group=0")
    wait_for(browser, "return document.getElementById('gr-message') && "
                      "document.getElementById('gr-message').innerText.includes('summary.parquet is damaged')")
    assert severe_console_errors(browser) == [] and bad_axes(browser) == []


def _copy_run(store, study, new):
    """A copy of a run of ``study`` under the study name ``new`` (its manifest renamed to match)."""
    src = store.run_dir(*parse_run_ref(ref_of(store, study)))
    dst = store.root / new / src.name
    shutil.copytree(src, dst)
    m = store.manifest(study, src.name)
    store.write_manifest(dst, m.model_copy(update={"study_name": new}))
    return dst


def test_damaged_tables_and_bad_addresses_get_a_message(browser, store):
    """What gave HTTP 500s: a damaged msd table on the group page, a summary replaced by a directory or by
    another table, group=abc, a group the run does not have (it showed group 0), the phase map with the
    same column on both axes, and an address naming one run thousands of times (11 s).  Each gets a message."""
    from dashboard import app as app_mod, state

    phase_map = page("phase_map")

    runs = {name: _copy_run(store, "tiny", name) for name in ("bad-msd", "dir-summary", "other-summary")}
    (runs["bad-msd"] / "msd.parquet").write_bytes(b"PAR1 not a parquet file")
    (runs["dir-summary"] / "summary.parquet").unlink()
    (runs["dir-summary"] / "summary.parquet").mkdir()
    shutil.copy(runs["other-summary"] / "bouts.parquet", runs["other-summary"] / "summary.parquet")
    ref = {name: f"{name}/{path.name}" for name, path in runs.items()}
    message = "return document.getElementById('{0}') && document.getElementById('{0}').innerText"
    try:
        browser.get(browser.base + f"/group?run={ref['bad-msd']}&group=0")
        wait_for(browser, "return document.getElementById('gr-msd').innerText.includes('msd.parquet is damaged')")
        for name, text in (("dir-summary", "not a file"), ("other-summary", "another table")):
            browser.get(browser.base + f"/alpha-energy?runs={ref[name]}")
            wait_for(browser, f"{message.format('ae-message')}.includes('{text}')")
        tiny = ref_of(store, "tiny")
        browser.get(browser.base + f"/group?run={tiny}&group=abc")
        wait_for(browser, f"{message.format('gr-message')}.includes('group must be a whole number')")
        browser.get(browser.base + f"/group?run={tiny}&group=99")
        wait_for(browser, f"{message.format('gr-message')}.includes('has no group 99')")
        assert browser.execute_script("return document.getElementById('gr-fit').innerText") == ""  # not group 0
        t = time.time()
        browser.get(browser.base + "/alpha-energy?runs=" + ",".join([tiny] * 2000))  # 56 kB: within the server's URI limit
        wait_for(browser, f"{message.format('ae-message')}.includes('runs: {tiny};')")
        assert time.time() - t < 10 and trace_points(browser, "alpha-graph") == [3, 1]  # one run, drawn once (and the SI example)
        assert app_mod.runs_from_search("?runs=" + ",".join([tiny] * 5000)) == [tiny]
        state.set_store(store.root)
        old, state.unchanged_on_poll = state.unchanged_on_poll, lambda refs, drawn=None: False
        try:
            fig, text = phase_map.update("energy_target", "energy_target", "alpha", [ref_of(store, "tiny-map")], None, [], 0)
        finally:
            state.unchanged_on_poll = old
        assert "two different axes" in text and "two different axes" in fig.layout.annotations[0].text
    finally:
        for path in runs.values():
            shutil.rmtree(path.parent)
    assert severe_console_errors(browser) == [] and bad_axes(browser) == []


def test_a_view_that_fails_says_so_in_the_banner(browser, store, monkeypatch):
    """Any callback that raises (here a figure function made to fail) shows why in the banner at the
    top instead of an HTTP 500 and a view that silently stays as it was; the next page clears it."""
    def broken(*args, **kwargs):
        raise RuntimeError("injected failure")

    monkeypatch.setattr(figures, "alpha_energy_figure", broken)
    browser.get(browser.base + f"/alpha-energy?runs={ref_of(store, 'tiny')}")
    wait_for(browser, "return document.getElementById('view-error').innerText.includes('injected failure')")
    monkeypatch.undo()
    browser.find_element("id", "nav-levy").click()
    wait_for(browser, "return document.getElementById('view-error').innerText === ''")


def test_failed_run_is_reported_plainly(browser, store):
    cat = store.catalogue()
    broken = cat[cat.study == "broken"].iloc[0]
    browser.get(browser.base + f"/trajectory?run=broken/{broken.run_id}")
    wait_for(browser, "return document.getElementById('tr-message').innerText.includes('kept no theta series')")
    browser.get(browser.base + "/")
    wait_for(browser, "return document.body.innerText.includes('failed')")


def page(name):
    """A page module as the running app registered it (Dash imports pages as ``pages.NAME``; importing
    ``dashboard.pages.NAME`` again would register its path twice and fail every later request)."""
    import sys

    return sys.modules[f"pages.{name}"]


def ref_of(store, study):
    cat = store.catalogue()
    return f"{study}/{cat[cat.study == study].run_id.iloc[0]}"


def test_an_address_restores_a_selection_and_follows_it(browser, store):
    """/alpha-energy?runs=REF plots that run (not the default), the Runs page shows it ticked, and the
    address of every page names the selection, so a view can be bookmarked."""
    ref = ref_of(store, "tiny")
    browser.get(browser.base + f"/alpha-energy?runs={ref}")
    wait_for(browser, f"return document.getElementById('ae-message').innerText.includes('runs: {ref}')")
    assert trace_points(browser, "alpha-graph")[0] == 3  # tiny's three energies, not tiny-b's two
    assert any(n.startswith("tiny/") for n in trace_names(browser, "alpha-graph"))
    browser.find_element("id", "nav-runs").click()
    ticked = wait_for(browser, """
        const rows = Array.from(document.querySelectorAll('#runs-table tbody tr')).slice(1)
            .filter(r => r.querySelector('input') && r.querySelector('input').checked);
        return rows.length && rows.map(r => r.innerText.split(/\\s+/).filter(Boolean).slice(0, 2).join('/'));""")
    assert ticked == [ref]
    wait_for(browser, f"return decodeURIComponent(window.location.search).includes('runs={ref}')")
    browser.get(browser.base + "/alpha-energy?runs=../../etc,tiny%2F..")  # nothing but run references is taken
    wait_for(browser, "return document.getElementById('ae-message').innerText.includes('runs: tiny-b/')")
    assert severe_console_errors(browser) == [] and bad_axes(browser) == []


def test_a_zoom_survives_two_polls_of_a_running_run(browser, store):
    """A run still writing is redrawn by the poll when its tables change; the energy range a user zoomed
    to (a mouse drag on alpha(E)) must stay on alpha(E) and on D(E), which shares the axis, through the
    redraw with the new numbers and the poll after it.  Each step waits for the state it asserts."""
    from selenium.webdriver.common.action_chains import ActionChains

    src = store.run_dir(*parse_run_ref(ref_of(store, "tiny-map")))
    live = store.root / "tiny-live" / "20000101-000000-000000"  # sorts first: no page's default changes
    shutil.copytree(src, live)
    m = store.manifest("tiny-map", src.name)
    store.write_manifest(live, m.model_copy(update={"study_name": "tiny-live", "run_id": live.name, "status": "running"}))
    plot = "document.querySelector('#%s .js-plotly-plot')"
    ranges = f"return [{plot % 'alpha-graph'}.layout.xaxis.range, {plot % 'd-graph'}.layout.xaxis.range]"
    try:
        browser.get(browser.base + f"/alpha-energy?runs=tiny-live/{live.name}")
        wait_for(browser, "return document.getElementById('ae-message').innerText.includes('runs: tiny-live/')")
        assert browser.execute_script(f"return {plot % 'd-graph'}.data.length") > 0  # D has points to zoom
        before = browser.execute_script(ranges)[0]

        def drag():  # a box zoom over a fifth of the energy axis
            area = browser.find_element("css selector", "#alpha-graph .nsewdrag")
            w = area.size["width"]
            ActionChains(browser).move_to_element_with_offset(area, -w // 4, 0).click_and_hold() \
                .move_by_offset(w // 5, 0).release().perform()

        # a drag that lands while a poll replots the running run is lost: drag again until the axis zoomed
        click_until(browser, drag, f"const r = {plot % 'alpha-graph'}.layout.xaxis.range; return r[1] - r[0] < "
                                   f"0.5 * ({before[1]} - {before[0]})")
        zoom = wait_for(browser, f"const r = {ranges[7:]}; return Math.abs(r[0][0] - r[1][0]) < 1e-9 && r;")[0]
        total = f"{plot % 'alpha-graph'}.data.filter(t => t.customdata).flatMap(t => Array.from(t.y._inputArray || t.y)).reduce((a, b) => a + b, 0)"
        browser.execute_script(f"window.firstSum = {total};")
        summary = store.read_table("tiny-live", live.name, "summary")
        store.write_table(live, "summary", summary.assign(alpha=summary.alpha + 0.25))  # the run wrote more
        wait_for(browser, f"return Math.abs({total} - window.firstSum - {0.25 * summary.alpha.notna().sum()}) < 1e-6 "
                          f"&& (window.redrawn = {plot % 'alpha-graph'}.data[0]);")
        wait_for(browser, f"return {plot % 'alpha-graph'}.data[0] !== window.redrawn")  # and the next poll
        a, d = browser.execute_script(ranges)
        np.testing.assert_allclose(a, zoom)
        np.testing.assert_allclose(d, zoom)  # alpha and D share the energy axis
    finally:
        shutil.rmtree(live.parent)
    assert severe_console_errors(browser) == [] and bad_axes(browser) == []


def test_a_page_that_showed_a_running_run_draws_it_once_it_completes(browser, store):
    """alpha(E) opened while a run writes (no summary yet) draws the run's tables when it completes,
    without a reload: the poll that sees the run complete still redraws (it used to stop, and the page
    stayed on "No summary table").  Each step waits for the state it asserts."""
    src = store.run_dir(*parse_run_ref(ref_of(store, "tiny-map")))
    live = store.root / "tiny-done" / "20000101-000000-000001"  # sorts first: no page's default changes
    shutil.copytree(src, live)
    summary = store.read_table("tiny-map", src.name, "summary")
    (live / "summary.parquet").unlink()
    m = store.manifest("tiny-map", src.name).model_copy(update={"study_name": "tiny-done", "run_id": live.name})
    store.write_manifest(live, m.model_copy(update={"status": "running", "finished": None}))
    ref = f"tiny-done/{live.name}"
    try:
        browser.get(browser.base + f"/alpha-energy?runs={ref}")
        wait_for(browser, "return document.getElementById('ae-message').innerText.includes('No summary table')")
        store.write_table(live, "summary", summary)
        store.write_manifest(live, m.model_copy(update={"status": "complete",
                                                         "finished": time.strftime("%Y-%m-%dT%H:%M:%S")}))
        wait_for(browser, f"return document.getElementById('ae-message').innerText.includes('runs: {ref}')")
        assert sum(trace_points(browser, "alpha-graph")[:-1]) == summary.alpha.notna().sum()  # every group (last: the SI example)
    finally:
        shutil.rmtree(live.parent)
    assert severe_console_errors(browser) == [] and bad_axes(browser) == []


def test_a_run_is_settled_some_polls_after_it_completes(store):
    """The poll stops redrawing a run only FINAL_REDRAW_S after it completed (by its manifest's time)."""
    from dashboard import state
    from dashboard.data import finished_ago

    data = Data(store.root)
    ref = ref_of(store, "tiny")
    path = store.run_dir(*parse_run_ref(ref))
    m = store.manifest(*parse_run_ref(ref))
    try:
        store.write_manifest(path, m.model_copy(update={"finished": time.strftime("%Y-%m-%dT%H:%M:%S",
                                                                                time.localtime(time.time() - 3600))}))
        assert data.settled([ref], state.FINAL_REDRAW_S)  # an hour ago: the poll may stop
        store.write_manifest(path, m.model_copy(update={"finished": time.strftime("%Y-%m-%dT%H:%M:%S")}))
        assert not data.settled([ref], state.FINAL_REDRAW_S)  # just completed: keep drawing
        store.write_manifest(path, m.model_copy(update={"status": "running"}))
        assert not data.settled([ref], state.FINAL_REDRAW_S)
    finally:
        store.write_manifest(path, m)
    assert finished_ago(None) == float("inf") and 0 <= finished_ago(time.strftime("%Y-%m-%dT%H:%M:%S")) < 5


def test_a_csv_download_is_the_stored_table(browser, store, tmp_path):
    """The alpha(E) page's CSV holds the stored summary's rows and columns, value for value."""
    browser.execute_cdp_cmd("Page.setDownloadBehavior", {"behavior": "allow", "downloadPath": str(tmp_path)})
    ref = ref_of(store, "tiny")
    browser.get(browser.base + f"/alpha-energy?runs={ref}")
    wait_for(browser, f"return document.getElementById('ae-message').innerText.includes('runs: {ref}')")
    browser.find_element("id", "ae-csv-button").click()
    name = f"threebody_alpha_energy_{ref.replace('/', '_')}.csv"
    end = time.time() + 20
    while not (tmp_path / name).exists() and time.time() < end:
        time.sleep(0.2)
    got = pd.read_csv(tmp_path / name)
    stored = store.read_table(*parse_run_ref(ref), "summary")
    COLUMNS = page("alpha_energy").COLUMNS

    cols = [c for c in COLUMNS if c in stored]
    assert set(cols) <= set(got.columns) and len(got) == len(stored) and set(got.run) == {ref}
    pd.testing.assert_frame_equal(got[cols], stored[cols], check_dtype=False, rtol=0, atol=0)
    # and the camera button saves an SVG named after the figure and the run
    config = browser.execute_script("return document.querySelector('#alpha-graph .js-plotly-plot')._context"
                                    ".toImageButtonOptions")
    assert config["format"] == "svg" and config["filename"] == name[:-4]
    browser.find_element("css selector", "#image-format input[value=png]").click()  # PNG instead, on every page
    wait_for(browser, "return document.querySelector('#alpha-graph .js-plotly-plot')._context"
                      ".toImageButtonOptions.format === 'png'")
    browser.find_element("id", "nav-levy").click()
    wait_for(browser, "const el = document.querySelector('#levy-graph .js-plotly-plot'); "
                      "return el && el._context.toImageButtonOptions.format === 'png'")


def exported_svg(driver, graph_id, folder, name, timeout=30):
    """Click the camera button of a graph (in SVG, the default) and return the text of the saved file."""
    import xml.dom.minidom

    driver.execute_cdp_cmd("Page.setDownloadBehavior", {"behavior": "allow", "downloadPath": str(folder)})
    driver.find_element("css selector", "#image-format input[value=svg]").click()  # another test may have chosen PNG
    wait_for(driver, f"const o = document.querySelector('#{graph_id} .js-plotly-plot')._context.toImageButtonOptions;"
                     f"return window.threebodyVectorExport && o.format === 'svg' && o.filename === {name!r}")
    driver.execute_script(f"document.querySelector('#{graph_id} .modebar-btn[data-title=\"Download plot\"]').click()")
    path = folder / f"{name}.svg"
    end = time.time() + timeout
    while not (path.exists() and path.stat().st_size) and time.time() < end:
        time.sleep(0.2)
    text = path.read_text()
    xml.dom.minidom.parseString(text)  # a well-formed SVG document
    return text


def test_svg_exports_are_vector_where_the_page_draws_webgl(browser, store, tmp_path):
    """alpha(E) draws its groups with WebGL (scattergl): the exported SVG has no raster <image>, and one
    vector marker per group; on the Poincare page the density heatmap is the only image (a heatmap is a
    raster in any format) and the WebGL trajectories are vector."""
    ref = ref_of(store, "tiny")
    browser.get(browser.base + f"/alpha-energy?runs={ref}")
    n = trace_points(browser, "alpha-graph")[0]
    assert browser.execute_script("return document.querySelector('#alpha-graph .js-plotly-plot').data[0].type") == \
        "scattergl"  # the case the vector export exists for
    svg = exported_svg(browser, "alpha-graph", tmp_path, f"threebody_alpha_energy_{ref.replace('/', '_')}")
    assert "<image" not in svg and svg.count('class="point') >= n
    browser.get(browser.base + f"/levy?runs={ref}")  # SVG traces with hovers and clicks export their points too
    n = trace_points(browser, "levy-graph")[0]
    svg = exported_svg(browser, "levy-graph", tmp_path, f"threebody_nu_alpha_{ref.replace('/', '_')}")
    assert "<image" not in svg and svg.count('class="point') >= n
    select_only(browser, "tiny-map")
    browser.find_element("id", "nav-poincare").click()
    crossings = sum(trace_points(browser, "pc-graph")[1:])
    name = wait_for(browser, "return document.querySelector('#pc-graph .js-plotly-plot')._context"
                             ".toImageButtonOptions.filename")
    svg = exported_svg(browser, "pc-graph", tmp_path, name)
    assert svg.count("<image") == 1 and svg.count('class="point') >= crossings
    assert severe_console_errors(browser) == [] and bad_axes(browser) == []


def test_integration_page_shows_the_energy_error_the_drifts_and_the_excluded_trajectories(browser, store, tmp_path):
    """The coarse run (dt = 0.5): one point per group on each plot with the exclusion thresholds, the
    excluded trajectories listed with their reason and counted as the trajectories table counts them;
    the run and its half-dt rerun side by side, labelled by their time steps, the half step's error
    about half (symplectic Euler is first order); a point opens its group."""
    from engine import quality

    ref = ref_of(store, "tiny-coarse")
    trajectories = store.read_table(*parse_run_ref(ref), "trajectories")
    n_bad = int((trajectories.status != 0).sum())
    assert n_bad > 0
    browser.get(browser.base + f"/integration?runs={ref}")
    said = wait_for(browser, "const el = document.getElementById('iq-excluded-count'); return el && el.innerText")
    assert said.startswith(f"{n_bad} of {len(trajectories)} trajectories excluded") and "INACCURATE_ENERGY" in said
    rows = wait_for(browser, "return document.querySelectorAll('#iq-excluded tbody tr').length - 1")
    assert rows == min(n_bad, 12)  # the first page of the table
    assert "time step is too large" in browser.find_element("id", "iq-excluded").text
    n_groups = trajectories.group.nunique()
    positive = (quality.per_group(trajectories).energy_error_rel_max > 0).sum()
    assert sum(trace_points(browser, "iq-energy")) == positive == n_groups
    assert browser.execute_script("return document.querySelector('#iq-energy .js-plotly-plot').layout.shapes"
                                  ".map(s => s.y0)") == [0.1]
    assert wait_for(browser, "return document.querySelectorAll('#iq-groups tbody tr').length - 1") == n_groups
    shot(browser, "integration", tmp_path, full_page=True)
    a, b = ref_of(store, "tiny"), ref_of(store, "tiny-dt")
    browser.get(browser.base + f"/integration?runs={a},{b}")
    names = wait_for(browser, "const el = document.querySelector('#iq-energy .js-plotly-plot');"
                              "return el && el.data && el.data.length === 2 && el.data.map(t => t.name)")
    assert "euler dt=0.01 f64" in names[0] and "half dt (euler dt=0.005 f64)" in names[1]
    ys = browser.execute_script("return document.querySelector('#iq-energy .js-plotly-plot').data"
                                ".map(t => Array.from(t.y._inputArray || t.y))")
    ratio = np.array(ys[1]) / np.array(ys[0])
    assert np.all((ratio > 0.35) & (ratio < 0.65)), ratio
    click_until(browser, lambda: click_point(browser, "iq-energy", 0),
                "return window.location.pathname === '/group' && window.location.search.includes('group=')")
    assert severe_console_errors(browser) == [] and bad_axes(browser) == []


def test_poincare_panels_compare_the_runs_and_show_the_turning_points(browser, store, tmp_path):
    """The SI's six-panel Poincare figure on the six-energy sections run; the comparison of a run with
    its half-dt rerun (same groups) and the refusal to compare different groups; the group page's
    turning points over theta(t) with a link to the trajectory."""
    select_only(browser, "tiny-map")
    browser.find_element("id", "nav-poincare").click()
    sums = wait_for(browser, """
        const el = document.querySelector('#pc-panels .js-plotly-plot');
        if (!el || !el.data || el.data.length < 6) return null;
        const sum = a => typeof a === 'number' ? a : Array.from(a).reduce((s, b) => s + sum(b), 0);
        return el.data.map(t => sum(t.z._inputArray || t.z));""")
    assert len(sums) == 6 and all(x > 0 for x in sums)
    titles = browser.execute_script("return document.querySelector('#pc-panels .js-plotly-plot').layout.annotations"
                                    ".map(a => a.text)")
    assert titles == [f"E = {e:g}" for e in (0.2, 0.45, 0.7, 0.95, 1.2, 1.45)]
    shot(browser, "poincare_panels", tmp_path, full_page=True)
    a, b = ref_of(store, "tiny"), ref_of(store, "tiny-dt")
    browser.get(browser.base + "/compare")  # the default pair: a run and its variant of the same groups
    verdict = wait_for(browser, "const v = document.getElementById('cmp-verdict'); return v && v.innerText")
    assert verdict.startswith(f"a = {a}, b = {b}: ") and "of 3 groups agree" in verdict
    assert sum(trace_points(browser, "cmp-graph")) == 3
    rows = wait_for(browser, "const t = document.getElementById('cmp-diff'); return t && "
                             "Array.from(t.querySelectorAll('tbody tr')).map(r => r.innerText.split('\\t'))")
    assert rows == [["integrate.dt", "0.01", "0.005"], ["study.name", "tiny", "tiny-dt"]]  # what the runs differ in
    shot(browser, "compare", tmp_path)
    browser.get(browser.base + f"/compare?a={a}&b={b}&statistic=nu")  # nu instead
    wait_for(browser, "const v = document.getElementById('cmp-verdict'); return v && v.innerText.includes('d nu')")
    assert "Δν" in browser.execute_script("return document.querySelector('#cmp-graph .js-plotly-plot').layout.yaxis.title.text")
    click_until(browser, lambda: click_point(browser, "cmp-graph", 0),
                f"return window.location.pathname === '/group' && window.location.search.includes('{b}')")
    browser.get(browser.base + f"/compare?a={a}&b={ref_of(store, 'tiny')}")  # a run against itself
    wait_for(browser, "return document.body.innerText.includes('choose two different runs')")
    browser.get(browser.base + f"/compare?a={a}&b={ref_of(store, 'tiny-b')}")
    wait_for(browser, "return document.getElementById('cmp-message').innerText.includes('not of the same groups')")
    browser.get(browser.base + f"/group?run={a}&group=0")
    names = wait_for(browser, """
        const el = document.querySelector('#gr-turns .js-plotly-plot');
        return el && el.data && el.data.length == 2 && el.data.map(t => t.name);""")
    assert names[0].startswith("θ₁") and names[1].startswith("turning points")
    assert trace_points(browser, "gr-turns")[0] > 100
    browser.find_element("id", "gr-trajectory-link").click()
    wait_for(browser, "return window.location.pathname === '/trajectory'")
    assert trace_points(browser, "tr-theta")[0] > 100
    assert severe_console_errors(browser) == [] and bad_axes(browser) == []


def test_labels_on_log_axes_sit_at_their_line():
    """Plotly reads an annotation's x on a log axis as log10 of the value (a shape's as the value), so a
    line's label must be given log10(x): otherwise it sits at 10^x and the axis stretches to 10^200 (the
    nu(t_min) scan with t_min ~ 300)."""
    import math

    bouts = pd.DataFrame({"t_lo": [50.0, 100.0, 300.0], "nu_above": [1.2, 1.4, 1.5], "nu_above_err": 0.05,
                          "n_above": [900, 500, 100], "ks_above": [0.05, 0.04, 0.06]})
    scan = figures.nu_scan_figure(bouts, pd.Series({"nu_t_min": 300.0, "nu_gof_p": 0.4}))
    assert [a.x for a in scan.layout.annotations] == [math.log10(300.0)] and scan.layout.shapes[0].x0 == 300.0
    t = np.arange(0, 4000.0, 0.5)
    spectrum = figures.spectrum_figure(pd.DataFrame({"trajectory": 0, "time": t, "theta": np.sin(1.2 * t)}))
    assert spectrum.layout.annotations[0].x == math.log10(figures.OMEGA_DEGENERATE)
    table = pd.DataFrame({"lyapunov": [1e-4, 0.1], "alpha": [2.0, 1.0], "shell_energy": 0.5, "group": [0, 1]})
    assert figures.alpha_lyapunov_figure(table, bound=1e-3).layout.annotations[0].x == -3.0
    msd = pd.DataFrame({"estimator": "segments", "lag": [10.0, 100.0, 1000.0], "msd": [1.0, 10.0, 100.0]})
    fit = figures.msd_fit_figure(msd, pd.Series({"alpha": 1.0, "K_alpha": 0.05}), (20.0, 500.0))
    assert [a.x for a in fit.layout.annotations] == [math.log10(20.0)]


def test_empty_figures_say_why():
    """A figure without data names the reason that holds: a study without bouts, a group whose theta1
    never reversed, a run with bouts but no fitted tail, a map value the run lacks (not "needs a 2-D grid")."""
    def message(fig):
        return fig.layout.annotations[0].text

    assert "add [observe.bouts]" in message(figures.bouts_figure(pd.DataFrame(), None))
    never = pd.DataFrame({"group": 0, "t_lo": [10.0, 20.0], "t_hi": [20.0, np.inf], "count": 0})
    assert "never reversed" in message(figures.bouts_figure(never, None))
    grid = pd.DataFrame({"group": [0, 1], "energy": [0.5, 0.6], "psi1": [1.0, 2.0], "alpha": [1.5, 1.4]})
    assert "add [observe.bouts]" in message(figures.nu_alpha_figure(grid))
    assert "fewer than 50 bouts" in message(figures.nu_alpha_figure(grid.assign(nu=np.nan)))
    assert "2-D grid" not in message(figures.phase_map_figure(grid, "energy", "psi1", "nu"))
    assert "add [observe.bouts]" in message(figures.phase_map_figure(grid, "energy", "psi1", "nu"))
    assert "2-D grid" in message(figures.phase_map_figure(grid, "energy", "J1_over_J2", "alpha"))


def test_nu_against_alpha_has_a_trace_per_run_and_family_and_the_whole_prediction():
    rows = pd.DataFrame({"group": range(4), "energy": [0.4, 0.5, 0.6, 0.65], "alpha": [1.8, 1.6, 1.4, 1.3],
                         "nu": [1.2, 1.4, 1.6, 2.5], "nu_gof_p": [0.5, 0.02, 0.3, 0.9], "n_bouts_tail": [90, 400, 60, 70],
                         "phase_difference": [np.pi / 8, np.pi / 8, np.pi / 4, np.pi / 4], "run": "a/x"})
    fig = figures.nu_alpha_figure(pd.concat([rows, rows.assign(run="b/y")]))
    names = [t.name for t in fig.data]
    assert names[:4] == ["a/x, Δφ = π/8", "a/x, Δφ = π/4", "b/y, Δφ = π/8", "b/y, Δφ = π/4"]
    assert list(fig.data[0].marker.symbol) == ["circle", "circle-open"]  # p = 0.02: ruled out, hollow
    assert "tail bouts, fit p" in fig.data[0].hovertemplate and list(fig.data[0].customdata[:, 2]) == [90, 400]
    line = fig.data[-1]
    assert list(line.x) == [2, 2, 1, 1] and list(line.y)[:3] == [0.5, 1, 2]  # 2 below nu = 1, 3 - nu, then 1
    assert sum(bool(t.marker.showscale) for t in fig.data[:-1]) == 1  # one colour bar for the energy
