"""The paper-size dataset of data/paper-size (its README says how it was made): complete runs at the
paper's settings (T = 1e7, dt = 0.01, semi-implicit Euler, 10 replicas per initial condition) of
paper_alpha_energy_full (30 energies from 0.05 to 1.5 x the four phase-difference families) and
paper_levy_full (14 energies x 4 families), stored without their checkpoints, that keep the
conservation laws over 1e9 steps and show the regimes."""
import json
import math
from pathlib import Path

import numpy as np

from engine.store import Store

DATA = Path(__file__).parent.parent / "data" / "paper-size"


def the_run(study: str = "paper_alpha_energy_full"):
    store = Store(DATA)
    (path,) = [p for p in store.run_dirs() if p.parent.name == study]
    return store, study, path.name


def test_the_run_is_complete_at_the_papers_settings():
    store, study, run_id = the_run()
    m = store.manifest(study, run_id)
    assert study == "paper_alpha_energy_full" and m.status == "complete"
    assert (m.duration, m.dt, m.integrator, m.precision) == (1e7, 0.01, "euler", "f64")
    summary = store.read_table(study, run_id, "summary")
    assert len(summary) == 120 and (summary.n_trajectories == 10).all()
    np.testing.assert_allclose(np.sort(summary.energy_target.unique()), np.linspace(0.05, 1.5, 30), rtol=1e-9)
    np.testing.assert_allclose(np.sort(summary.phase_difference.unique()), [math.pi / 8, math.pi / 4, 1.0, math.pi / 2])
    assert not m.overrides  # the study file as it is: all four families
    shipped = {p.name for p in (DATA / study / run_id).iterdir()}
    assert {"manifest.json", "study.toml", "summary.parquet", "msd.parquet", "bouts.parquet",
            "trajectories.parquet"} <= shipped
    assert not shipped & {"chunks", ".lock"}  # a finished run's scaffolding is not shipped
    assert json.loads((DATA / study / run_id / "manifest.json").read_text())["n_trajectories"] == 1200


def test_the_levy_run_is_complete_at_the_papers_settings():
    store, study, run_id = the_run("paper_levy_full")
    m = store.manifest(study, run_id)
    assert m.status == "complete" and (m.duration, m.dt, m.integrator, m.precision) == (1e7, 0.01, "euler", "f64")
    assert not m.overrides  # the study file as it is
    summary = store.read_table(study, run_id, "summary")
    assert len(summary) == 56 and (summary.n_trajectories == 10).all() and summary.nu.notna().sum() >= 40
    assert not {p.name for p in (DATA / study / run_id).iterdir()} & {"chunks", ".lock"}


def test_the_conservation_laws_hold_over_a_billion_steps():
    """Semi-implicit Euler conserves the angular and linear momentum of pairwise central forces exactly
    (round-off aside: a random walk of 1e9 steps of ~1e-16 stays far below 1e-9), and its energy error
    is bounded, O(dt), with no drift: the worst relative error over 1e7 stays at the few-percent level
    of the shortest runs at the highest energy (dt times the fastest frequency, about 0.02)."""
    store, study, run_id = the_run()
    t = store.read_table(study, run_id, "trajectories")
    assert len(t) == 1200 and (t.status == 0).all()
    assert t.angular_momentum_max.max() < 1e-9 and t.linear_momentum_max.max() < 1e-9
    assert t.energy_error_max.max() < 0.05


def test_the_regimes_show_at_the_papers_length():
    """Below E = 0.35 the orbits of every family are regular and turn at a constant rate (alpha = 2); from
    E = 1 on the walk is diffusive (alpha = 1): the ends of the paper's Fig. alpha&D, within the window
    systematic and the scatter of single initial conditions (0.1)."""
    store, study, run_id = the_run()
    s = store.read_table(study, run_id, "summary")
    assert (s[s.energy < 0.35].alpha > 1.9).all()
    assert abs(s[s.energy >= 1.0].alpha.median() - 1.0) < 0.1


def test_the_dashboard_shows_the_dataset():
    """alpha(E) of the four families (30 energies each) and a group page with the window the run was
    fitted on."""
    from chromium import bad_axes, dashboard_in_chromium, severe_console_errors, trace_points, wait_for

    _, study, run_id = the_run()
    ref = f"{study}/{run_id}"
    with dashboard_in_chromium(DATA) as browser:
        browser.get(browser.base + f"/alpha-energy?runs={ref}")
        # a fresh browser's first page (plotly.js parsed, the first callbacks) took over 30 s on the 2-core VM
        # while the other test worker ran a Dask cluster: wait for the drawing, however long it takes to come
        assert trace_points(browser, "alpha-graph", timeout=120)[:4] == [30] * 4  # then the SI example
        browser.get(browser.base + f"/group?run={ref}&group=0")
        text = wait_for(browser, "const t = document.getElementById('gr-fit').innerText; "
                                 "return t.includes('alpha = ') && t")
        assert "on [250, 2500]" in text
        assert severe_console_errors(browser) == [] and bad_axes(browser) == []
