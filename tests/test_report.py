"""The reproduction report: each claim's estimator on synthetic data with a known answer, the study files,
and the report written from real runs in a store."""
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from reproduction import claims as C
from engine import runner, study as study_mod
from engine.store import Manifest, Store

STUDIES = Path(__file__).parent.parent / "studies"


# ----------------------------------------------------------------------------- synthetic: alpha(E) and D(E)

def synthetic_summary(alpha_of_e, d_of_e=lambda e: 0.32 * e, n_per_energy=4, seed=0):
    """Summary rows as the estimators write them: D only where |alpha - 1| <= 0.1."""
    rng = np.random.default_rng(seed)
    e = np.repeat(np.linspace(0.05, 1.5, 30), n_per_energy)
    alpha = np.array([alpha_of_e(x) for x in e]) + 0.01 * rng.standard_normal(e.size)
    d = np.where(np.abs(alpha - 1) <= 0.1, d_of_e(e) * (1 + 0.02 * rng.standard_normal(e.size)), np.nan)
    return pd.DataFrame({"group": np.arange(e.size), "energy": e, "alpha": alpha, "alpha_lo": alpha - 0.05,
                         "alpha_hi": alpha + 0.05, "alpha_sys": 0.01, "rms_turn": 10.0, "D": d, "D_lo": d * 0.96,
                         "D_hi": d * 1.04})


def paper_profile(e):
    return 1.95 if e < 0.35 else (1.5 if e < 0.7 else 1.0)


def test_regimes_agree_on_the_paper_profile_and_disagree_otherwise():
    good = C.regime_claims(synthetic_summary(paper_profile))
    assert [c.verdict for c in good] == [C.AGREES] * 5
    flat = C.regime_claims(synthetic_summary(lambda e: 1.5))
    assert flat[0].verdict == C.DISAGREES and flat[2].verdict == C.DISAGREES  # not ~2 below, not ~1 above


def test_non_rotating_orbits_are_their_own_class():
    """Librating orbits (alpha ~ 0.1, never half a turn) added at every energy below 0.7 neither pull the
    ballistic median down nor move the onsets; they are counted apart.  The same alpha with a large
    rms turning angle is rotation, and does pull the onset."""
    summary = synthetic_summary(paper_profile)
    still = summary[summary.energy < 0.7].assign(alpha=0.1, alpha_lo=0.05, alpha_hi=0.15, rms_turn=0.5, D=np.nan)
    claims = C.regime_claims(pd.concat([summary, still, still], ignore_index=True))
    assert [c.verdict for c in claims] == [C.AGREES] * 5
    assert f"{2 * (still.energy < 0.35).sum()} non-rotating apart" in claims[0].ours
    turning = pd.concat([summary, still.assign(rms_turn=50.0), still.assign(rms_turn=50.0)], ignore_index=True)
    assert C.boundary_claims(turning)[0].verdict == C.DISAGREES


def test_boundaries_are_read_where_the_median_crosses():
    summary = synthetic_summary(lambda e: 1.95 if e < 0.55 else (1.5 if e < 1.0 else 1.0))
    low, high = C.boundary_claims(summary)
    spacing = 1.45 / 29
    assert float(re.search(r"E = ([\d.]+)", low.ours).group(1)) == pytest.approx(0.55, abs=spacing)
    assert low.verdict == C.DISAGREES and high.verdict == C.DISAGREES  # 0.55 and 1.0 are > 0.1 off


def test_d_slope_recovers_a_known_slope_and_shows_its_range_dependence():
    claim = C.d_slope_claim(synthetic_summary(paper_profile))
    assert claim.verdict == C.AGREES and "0.9-1.5:" in claim.ours and "1.1-1.5:" in claim.ours
    steeper = C.d_slope_claim(synthetic_summary(paper_profile, d_of_e=lambda e: 0.5 * e))
    slope = float(re.search(r"slope ([\d.]+)", steeper.ours).group(1))
    assert steeper.verdict == C.DISAGREES and slope == pytest.approx(0.5, abs=0.02)
    # a curved D(E): the slope depends on the range, and the range systematic says so
    curved = C.d_slope_claim(synthetic_summary(paper_profile, d_of_e=lambda e: 0.3 * (e - 0.5) ** 2))
    assert float(re.search(r"range systematic ([\d.]+)", curved.ours).group(1)) > 0.05


def test_line_slope_is_exact_on_a_line():
    x = np.linspace(0, 1, 10)
    slope, lo, hi = C.line_slope(x, 0.2 + 0.32 * x)
    assert slope == pytest.approx(0.32, abs=1e-12) and lo == pytest.approx(0.32) and hi == pytest.approx(0.32)


# ----------------------------------------------------------------------------- synthetic: spectra, Levy, low energy

def test_spectrum_claims_find_the_peak_and_the_brownian_slope():
    """A quasi-periodic theta at sqrt(3/2) (E = 0.02) and a random walk plus that oscillation (E = 0.62):
    the peak and the omega^-2 slope are found; shifting the frequency 20% is caught."""
    rng = np.random.default_rng(1)
    t = np.arange(1, 200_001) * 0.5
    periodic = 0.002 * t + 0.3 * np.sin(np.sqrt(1.5) * t)
    walk = np.cumsum(0.05 * rng.standard_normal(t.size)) + 0.3 * np.sin(np.sqrt(1.5) * t)
    series = pd.concat([pd.DataFrame({"trajectory": 0, "energy": 0.02, "time": t, "theta": periodic}),
                        pd.DataFrame({"trajectory": 1, "energy": 0.62, "time": t, "theta": walk})])
    assert [c.verdict for c in C.spectrum_claims(series)] == [C.AGREES] * 3
    shifted = series.assign(theta=np.where(series.energy == 0.02, 0.3 * np.sin(1.2 * np.sqrt(1.5) * series.time),
                                           series.theta))
    assert C.spectrum_claims(shifted)[0].verdict == C.DISAGREES


def test_levy_claim_on_the_papers_picture_and_on_an_exact_relation():
    """The paper's picture: alpha = 3 - nu near E = 0.4, departing as E (and nu) grow: both claims agree.
    A relation that gets better with energy does not depart, so the second claim disagrees."""
    e = np.linspace(0.4, 0.66, 20)
    nu = 1.1 + 0.8 * (e - 0.4)
    summary = pd.DataFrame({"energy": e, "nu": nu, "alpha": 3 - nu - 1.0 * (e - 0.4)})
    near, trend = C.levy_claim(summary)
    assert near.verdict == C.AGREES and trend.verdict == C.AGREES
    converging = summary.assign(alpha=3 - nu - 0.5 * (0.66 - e))
    assert C.levy_claim(converging)[1].verdict == C.DISAGREES
    assert C.levy_claim(summary.assign(alpha=1.5))[0].verdict == C.DISAGREES
    # tails whose power law is ruled out (goodness-of-fit p < 0.1) do not enter the relation
    ruled_out = summary.assign(nu_gof_p=np.where(summary.energy < 0.5, 0.01, 0.5), nu_t_min=50.0)
    near = C.levy_claim(ruled_out)[0]
    assert near.verdict == C.NO_DATA and f"{int((summary.energy < 0.5).sum())} ruled out" in near.ours


def test_msd_example_uses_the_window_systematic_and_the_levy_zeta_shape():
    row = {"alpha": 1.80, "alpha_lo": 1.79, "alpha_hi": 1.81, "alpha_shorter": 1.76, "alpha_longer": 1.86,
           "alpha_sys": 0.05, "alpha_ci_collapsed": False, "nu": 1.25,
           "zeta_slope_low": 0.80, "zeta_slope_high": 0.98, "zeta_q_c": 1.4}
    alpha, shape = C.msd_example_claims(pd.DataFrame([row]))
    assert alpha.verdict == C.AGREES and shape.verdict == C.AGREES  # 1.85 within 1.79-0.05 .. 1.81+0.05
    alpha, _ = C.msd_example_claims(pd.DataFrame([{**row, "alpha_sys": 0.0}]))
    assert alpha.verdict == C.DISAGREES
    _, straight = C.msd_example_claims(pd.DataFrame([{**row, "zeta_slope_low": 0.95}]))
    assert straight.verdict == C.DISAGREES  # no kink
    _, wrong_nu = C.msd_example_claims(pd.DataFrame([{**row, "nu": 1.9}]))
    assert wrong_nu.verdict == C.DISAGREES  # low-q slope 0.8 is not 1/1.9


def constvel_inputs(relative_error=0.0):
    rows, traj = [], []
    for g, (ratio, psi) in enumerate([(r, p) for r in (0.5, 1.0, 2.0) for p in np.arange(12) * np.pi / 6]):
        a1, a2 = 0.1, 0.1 * ratio
        rows.append({"group": g, "amplitude_1": a1, "amplitude_2": a2, "phase_1": psi, "phase_2": 0.0,
                     "amplitude_ratio": ratio})
        rate = C.CONSTVEL * a1 * a2 * (np.sin(psi) + relative_error)
        traj += [{"group": g, "replica": r, "theta_final": rate * 1000.0, "status": 0} for r in range(2)]
    return pd.DataFrame(rows), pd.DataFrame(traj)


def test_constvel_claim_measures_the_error_on_the_rate_scale():
    summary, traj = constvel_inputs()
    table = C.constvel_table(summary, traj, 1000.0)
    assert np.abs(table.error).max() < 1e-12 and C.constvel_claim(table).verdict == C.AGREES
    off = C.constvel_table(*constvel_inputs(relative_error=0.1), 1000.0)
    assert C.constvel_claim(off).verdict == C.DISAGREES and off.error.abs().max() == pytest.approx(0.1)


def test_fixed_point_and_section_order_claims():
    summary, _ = constvel_inputs()
    summary = pd.concat([summary, pd.DataFrame([{"group": 99, "amplitude_1": 0.1, "amplitude_2": 0.1 * math.sqrt(3),
                                                 "phase_1": np.pi, "phase_2": 0.0, "amplitude_ratio": math.sqrt(3)},
                                                {"group": 98, "amplitude_1": 0.1, "amplitude_2": 0.01,
                                                 "phase_1": np.pi, "phase_2": 0.0, "amplitude_ratio": 0.1}])])
    g = dict(zip(zip(summary.amplitude_ratio.round(3), np.round(summary.phase_1, 6)), summary.group))
    rng = np.random.default_rng(0)
    pts = []
    for (ratio, psi), j in (((1.0, np.pi / 2), 0.5), ((1.0, 3 * np.pi / 2), 0.5), ((1.732, np.pi), 0.25),
                            ((0.1, np.pi), 0.99)):
        n = 50
        pts.append(pd.DataFrame({"group": g[(ratio, round(psi, 6))], "trajectory": g[(ratio, round(psi, 6))],
                                 "J1_over_J2": j + 0.005 * rng.standard_normal(n),
                                 "psi1": psi + 0.02 * rng.standard_normal(n) if ratio != 0.1 else rng.uniform(0, 6, n),
                                 "energy": 0.001}))
    poincare = pd.concat(pts)
    assert [c.verdict for c in C.fixed_point_claims(summary, poincare)] == [C.AGREES] * 4
    moved = poincare.assign(J1_over_J2=poincare.J1_over_J2 - 0.1)
    assert C.fixed_point_claims(summary, moved)[0].verdict == C.DISAGREES
    # sections: the low-energy trajectories keep one sense; at E = 1 they wander over both halves
    chaotic = pd.DataFrame({"trajectory": 1000 + np.repeat(np.arange(10), 20), "energy": 1.0,
                            "psi1": rng.uniform(0, 2 * np.pi, 200), "J1_over_J2": 0.5})
    rotating = poincare[poincare.group.isin([g[(1.0, round(np.pi / 2, 6))], g[(1.0, round(3 * np.pi / 2, 6))]])]
    assert C.section_order_claim(pd.concat([rotating, chaotic])).verdict == C.AGREES
    assert C.section_order_claim(chaotic.assign(energy=0.001)).verdict == C.DISAGREES


def test_robustness_claim_needs_overlapping_intervals_or_a_tiny_difference():
    def M(**settings):
        return Manifest(study_name="s", run_id="20260101-000000-000000", **settings)

    base = pd.DataFrame({"group": [0, 1], "alpha": [1.9, 1.0], "alpha_lo": [1.85, 0.95], "alpha_hi": [1.95, 1.05]})
    ref = ("s/ref", M(integrator="euler", dt=0.01, precision="f64"), base)
    same = ("s/v", M(integrator="verlet", dt=0.01, precision="f64"), base.assign(alpha=base.alpha + 0.04))
    off = ("s/w", M(integrator="euler", dt=0.005, precision="f64"), base + [0, 0.3, 0.3, 0.3])
    assert C.robustness_claim([ref, same]).verdict == C.AGREES
    assert C.robustness_claim([ref, same, off]).verdict == C.DISAGREES
    assert C.robustness_claim([same]).verdict == C.NO_DATA
    # a regular orbit: replicas identical, zero-width intervals; 0.01 apart is agreement, 0.05 is not
    point = pd.DataFrame({"group": [0], "alpha": [1.96], "alpha_lo": [1.96], "alpha_hi": [1.96]})
    ref_point = ("s/r", M(integrator="euler", dt=0.01, precision="f64"), point)
    for shift, verdict in ((0.01, C.AGREES), (0.05, C.DISAGREES)):
        variant = ("s/f", M(integrator="euler", dt=0.01, precision="f32"), point + [0, shift, shift, shift])
        assert C.robustness_claim([ref_point, variant]).verdict == verdict


# ----------------------------------------------------------------------------- the study files

PAPER = sorted(p.stem for p in STUDIES.glob("paper_*.toml") if not p.stem.endswith("_full"))


def test_every_shipped_study_is_valid():
    files = sorted(STUDIES.glob("*.toml"))
    assert len(files) >= 20
    for f in files:
        st = study_mod.load(f)
        assert st.study.name == f.stem, f"{f}: study name should match the file name"


@pytest.mark.parametrize("name", PAPER)
def test_paper_studies_come_in_two_sizes(name):
    """The *_full twin runs the same initial conditions and observers at the paper's size."""
    cpu, full = study_mod.load(STUDIES / f"{name}.toml"), study_mod.load(STUDIES / f"{name}_full.toml")
    assert full.integrate.duration > cpu.integrate.duration
    assert full.integrate.dt == cpu.integrate.dt == 0.01
    assert full.initial.family == cpu.initial.family and full.initial.grid == cpu.initial.grid
    if cpu.initial.family != "energy_shell":
        assert full.groups().equals(cpu.groups())
    assert full.initial.replicas >= cpu.initial.replicas


def test_set_overrides_reach_the_study_and_bad_ones_fail_with_one_line():
    st = study_mod.load(STUDIES / "paper_robustness.toml", ["integrate.dt=0.005", "integrate.integrator=verlet",
                                                            "observe.msd.segment=2500"])
    assert (st.integrate.dt, st.integrate.integrator, st.observe.msd.segment) == (0.005, "verlet", 2500.0)
    for bad, text in (("integrate.dtt=1", "[integrate] dtt: unknown key"), ("integrate", "SECTION.KEY=VALUE"),
                      ("integrate.dt=-1", "[integrate] dt")):
        with pytest.raises(study_mod.StudyError, match=re.escape(text)):
            study_mod.load(STUDIES / "paper_robustness.toml", [bad])


# ----------------------------------------------------------------------------- the report from real runs

LOW_ENERGY = {
    "study": {"name": "paper_low_energy"},
    "initial": {"family": "shape_modes", "amplitudes": [0.1, 0.1, 0.02], "phases": [0, 0, 0], "replicas": 1,
                "grid": [{"parameter": "amplitude_ratio", "values": [0.1, 1.0, math.sqrt(3)]},
                         {"parameter": "phase_difference", "values": [math.pi / 2, math.pi, 3 * math.pi / 2]}]},
    "integrate": {"dt": 0.01, "duration": 2000.0},
    "observe": {"msd": {"segment": 500.0, "window": [10.0, 100.0]}, "poincare": {"surface": "w3"}},
    "run": {"n_boot": 20},
}


@pytest.fixture(scope="module")
def report_store(tmp_path_factory):
    """A store with a real (short) paper_low_energy run and two paper_robustness-style runs (dt 0.01, 0.005)."""
    root = tmp_path_factory.mktemp("report")
    store = Store(root / "store")
    runner.run(study_mod.parse(LOW_ENERGY), store, progress=False)
    robust = {"study": {"name": "paper_robustness"},
              "initial": {"energy": [0.2, 1.3], "replicas": 4, "seed": 3},
              "integrate": {"dt": 0.01, "duration": 4000.0},
              "observe": {"msd": {"segment": 1000.0, "window": [10.0, 200.0]}}, "run": {"n_boot": 50}}
    runner.run(study_mod.parse(robust), store, progress=False)
    robust["integrate"]["dt"] = 0.005  # a runtime parameter: the same compiled kernel
    runner.run(study_mod.parse(robust), store, progress=False)
    return store


def test_report_from_real_runs(report_store, tmp_path):
    """Real runs: eq. constVel and the fixed points agree at A = 0.1 (T = 2000), the robustness claim
    compares the two time steps, the studies that were not run are listed as 'no data'; the HTML is
    self-contained and the Markdown block replaces only the marked part of a file."""
    from reproduction import report

    runs = report.select_runs(report_store)
    assert set(runs) == {"paper_low_energy", "paper_robustness"} and len(runs["paper_robustness"]) == 2
    rep = report.build(runs)
    by_topic = {}
    for c in rep.claims:
        by_topic.setdefault(c.topic, []).append(c)
    assert by_topic["low energy"][0].verdict == C.AGREES, by_topic["low energy"][0].ours
    assert [c.verdict for c in by_topic["sections"][:3]] == [C.AGREES] * 3, [c.ours for c in by_topic["sections"]]
    assert by_topic["robustness"][0].verdict in (C.AGREES, C.DISAGREES) and "dt=0.005" in by_topic["robustness"][0].ours
    assert all(c.verdict == C.NO_DATA for t in ("regimes", "MSD example", "Levy walk", "spectra") for c in by_topic[t])

    page = report.to_html(rep)
    assert "<script src=" not in page and "plotly" in page.lower() and page.count("class=\"plotly-graph-div\"") >= 2
    doc = tmp_path / "REPRO.md"
    doc.write_text(f"# Title\n\nkept text\n\n{report.BEGIN}\nold table\n{report.END}\n\nafter\n")
    report.write_markdown(rep, doc)
    text = doc.read_text()
    assert "kept text" in text and "after" in text and "old table" not in text
    assert text.count("| low energy |") == 1 and "**agrees**" in text


def test_report_command(report_store, tmp_path):
    out = tmp_path / "r.html"
    cmd = [sys.executable, "-m", "engine.cli", "report", "--store", str(report_store.root), "--out", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert out.stat().st_size > 1_000_000  # plotly.js inlined
    assert "| low energy |" in done.stdout and done.stdout.strip().endswith(str(out))
    bad = subprocess.run(cmd[:-2] + ["nosuchstudy"], capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "no completed run of 'nosuchstudy'" in bad.stderr and "Traceback" not in bad.stderr


# ----------------------------------------------------------------------------- the remaining claims (beat, moments, sections, nu)

def beating_series(energy, split, weaker=0.5, dt=0.5, T=40_000.0, trajectory=0):
    """theta whose velocity is two lines at sqrt(3/2) -+ split/2 (one line when split is 0)."""
    t = np.arange(0, T, dt)
    w0 = math.sqrt(1.5)
    vel = np.cos((w0 - split / 2) * t) + (weaker * np.cos((w0 + split / 2) * t + 1.0) if split else 0.0)
    theta = np.concatenate([[0.0], np.cumsum(vel) * dt])[:-1]
    return pd.DataFrame({"trajectory": trajectory, "time": t, "theta": theta, "energy": energy})


def test_beat_claim_needs_two_lines_and_their_beat():
    """Two lines 0.08 apart beat with period 2 pi / 0.08: agrees; one line at E = 0.28: disagrees."""
    low = beating_series(0.02, 0.0, trajectory=1)
    two = pd.concat([low, beating_series(0.28, 0.08)])
    claim = C.beat_claim(two)
    assert claim.verdict == C.AGREES and re.search(r"envelope period 78\.\d+ against 2 pi / splitting = 78\.\d", claim.ours)
    assert C.beat_claim(pd.concat([low, beating_series(0.28, 0.0)])).verdict == C.DISAGREES
    assert C.beat_claim(pd.concat([low, beating_series(0.28, 0.08, weaker=0.05)])).verdict == C.DISAGREES  # too weak
    assert C.beat_claim(low).verdict == C.NO_DATA


def test_diffusive_moments_claim_reads_the_bilinear_slopes():
    rows = pd.DataFrame({"energy_target": [0.9] * 3 + [1.3] * 3, "alpha": [1.0, 1.02, 0.97, 1.0, 1.05, 0.99]})
    rows["energy"] = rows.energy_target
    anomalous = rows.assign(zeta_slope_low=0.5, zeta_slope_high=0.8, zeta_q_c=2.5, zeta_6=3.9)
    assert C.diffusive_moments_claim(anomalous).verdict == C.AGREES
    walk = anomalous.assign(zeta_slope_high=0.52, zeta_6=3.05)  # zeta = q/2: an uncorrelated walk
    assert C.diffusive_moments_claim(walk).verdict == C.DISAGREES
    ballistic = anomalous.assign(alpha=1.5)  # no diffusive group
    assert C.diffusive_moments_claim(ballistic).verdict == C.DISAGREES
    assert C.diffusive_moments_claim(pd.DataFrame()).verdict == C.NO_DATA


def test_section_feature_claims_count_sticking_release_and_trapping(rng):
    def crossings(energy, traj, x, psi):
        return pd.DataFrame({"energy": energy, "trajectory": traj, "J1_over_J2": x, "psi1": psi})

    n = 200
    sea = lambda e, k: crossings(e, k, rng.random(n), 2 * np.pi * rng.random(n))  # noqa: E731
    stuck = crossings(0.0075, 99, 0.05 * rng.random(n), 2 * np.pi * rng.random(n))
    trapped = crossings(0.5605, 98, 0.25 + 0.05 * rng.standard_normal(n), np.pi + 0.2 * rng.standard_normal(n))
    points = pd.concat([sea(0.0075, 0), stuck, sea(0.2193, 1), sea(0.2193, 2), sea(0.5605, 3), trapped])
    verdicts = [c.verdict for c in C.section_feature_claims(points)]
    assert verdicts == [C.AGREES, C.AGREES, C.AGREES]
    released = points[points.trajectory != 99]
    assert [c.verdict for c in C.section_feature_claims(released)][0] == C.DISAGREES  # nothing sticks at 0.0075
    sticky = pd.concat([points, stuck.assign(energy=0.2193)])
    assert [c.verdict for c in C.section_feature_claims(sticky)][1] == C.DISAGREES  # still trapped at 0.2193
    assert [c.verdict for c in C.section_feature_claims(points[points.trajectory != 98])][2] == C.DISAGREES


def test_nu_robustness_claim_compares_the_tails():
    from engine.store import Manifest

    def M(**settings):
        return Manifest(study_name="s", run_id="20260101-000000-000000", **settings)

    base = pd.DataFrame({"group": [0, 1, 2, 3], "energy": [0.2, 0.5, 0.9, 1.3], "nu": [1.4, 1.6, 1.9, 2.5],
                         "nu_lo": [1.3, 1.5, 1.8, 2.3], "nu_hi": [1.5, 1.7, 2.0, 2.7], "n_bouts_tail": [60, 80, 200, 400]})
    ref = ("s/ref", M(integrator="euler", dt=0.01, precision="f64"), base)
    same = ("s/v", M(integrator="verlet", dt=0.01, precision="f64"), base.assign(nu=base.nu + 0.05))
    off = ("s/w", M(integrator="euler", dt=0.005, precision="f64"),
           base.assign(nu=base.nu + 0.5, nu_lo=base.nu_lo + 0.5, nu_hi=base.nu_hi + 0.5))
    assert C.nu_robustness_claim([ref, same]).verdict == C.AGREES
    assert C.nu_robustness_claim([ref, same, off]).verdict == C.DISAGREES
    few = base.assign(n_bouts_tail=[60, 10, 10, 10])  # one group with a tail: fewer than 3 compared
    assert C.nu_robustness_claim([("s/r", ref[1], few), same]).verdict == C.DISAGREES
    assert C.nu_robustness_claim([same]).verdict == C.NO_DATA


def test_unequal_mass_claim_needs_the_control_to_turn_and_the_others_not():
    from engine.store import Manifest

    def run(masses, rate):
        m = Manifest(study_name="s", run_id="20260101-000000-000000", duration=4e4,
                     study={"model": {"masses": masses}})
        summary = pd.DataFrame({"group": [0, 1], "energy": 0.01, "phase_1": 0.0, "phase_2": [0.5, 4.7]})
        traj = pd.DataFrame({"group": [0, 0, 1, 1], "theta_final": np.repeat(np.array(rate) * 4e4, 2)})
        return (f"s/{masses[2]}", m, summary, traj)

    control = run([1.0, 1.0, 1.0], [3.8e-4, -7.6e-4])
    assert C.unequal_mass_claim([control, run([1.0, 1.0, 1.5], [1e-6, -2e-6])]).verdict == C.AGREES
    assert C.unequal_mass_claim([control, run([1.0, 1.0, 1.5], [1e-4, -2e-4])]).verdict == C.DISAGREES  # still turns
    still = run([1.0, 1.0, 1.0], [1e-6, 1e-6])  # a control that does not turn proves nothing
    assert C.unequal_mass_claim([still, run([1.0, 1.0, 1.5], [1e-7, 1e-7])]).verdict == C.DISAGREES
    assert C.unequal_mass_claim([control]).verdict == C.NO_DATA


def test_segment_claim_compares_every_d_with_5000():
    from engine.store import Manifest

    def run(d, shift=0.0):
        m = Manifest(study_name="s", run_id="20260101-000000-000000", study={"observe": {"msd": {"segment": d}}})
        s = pd.DataFrame({"group": [0, 1], "energy": [0.2, 1.3], "alpha": [2.0, 1.0], "alpha_lo": [1.99, 0.95],
                          "alpha_hi": [2.0, 1.05], "alpha_sys": 0.01})
        return (f"s/{d}", m, s.assign(alpha=s.alpha + shift, alpha_lo=s.alpha_lo + shift, alpha_hi=s.alpha_hi + shift))

    assert C.segment_claim([run(5000.0), run(1000.0, 0.01), run(25000.0, -0.015)]).verdict == C.AGREES
    assert C.segment_claim([run(5000.0), run(1000.0, 0.2)]).verdict == C.DISAGREES
    assert C.segment_claim([run(1000.0)]).verdict == C.NO_DATA


def test_random_island_claims_find_an_island_and_measure_the_spread(rng):
    n = 200
    table = pd.DataFrame({"shell_energy": np.repeat([0.5, 0.7], n), "alpha": np.r_[1.6 + 0.05 * rng.standard_normal(n),
                                                                                    1.1 + 0.05 * rng.standard_normal(n)],
                          "regime": "Levy-like", "resolved": False, "regular": False})
    island = table.index[-1]
    table.loc[island, ["alpha", "regime", "resolved", "regular"]] = [1.99, "ballistic", True, True]
    found, spread = C.random_island_claims(table)
    assert found.verdict == C.AGREES and "1 of 200" in found.ours and spread.verdict == C.AGREES
    wide = table.assign(alpha=np.r_[1.6 + 0.3 * rng.standard_normal(n), table.alpha[n:]])  # E = 0.5 spread out
    assert C.random_island_claims(wide)[1].verdict == C.DISAGREES
    assert C.random_island_claims(table.assign(resolved=False))[0].verdict == C.DISAGREES
    assert [c.verdict for c in C.random_island_claims(pd.DataFrame())] == [C.NO_DATA, C.NO_DATA]


def test_reflection_claims_count_collinear_crossings():
    summary = pd.DataFrame({"energy": [0.6, 0.7, 1.0, 1.5], "n_trajectories": 10})
    def pts(e, n):
        return pd.DataFrame({"energy": e, "trajectory": np.arange(n) % 10})
    points = pd.concat([pts(0.7, 4), pts(1.0, 500), pts(1.5, 5000)])  # upward crossings: half the reflections
    grows, rare = C.reflection_claims(points, summary, 1e5)
    assert grows.verdict == C.AGREES and rare.verdict == C.AGREES
    rates = C.reflection_rates(points, summary, 1e5)
    np.testing.assert_allclose(rates.rate, [0.0, 8e-6, 1e-3, 1e-2])
    np.testing.assert_allclose(rates.share_reflecting, [0.0, 0.4, 1.0, 1.0])
    assert C.reflection_claims(pd.concat([points, pts(0.6, 1)]), summary, 1e5)[0].verdict == C.DISAGREES
    assert C.reflection_claims(pd.concat([points, pts(0.7, 100)]), summary, 1e5)[1].verdict == C.DISAGREES


def test_high_energy_claims_look_for_the_integrable_limit():
    energies = np.repeat([1.5, 10.0, 1e4], 6)
    traj = pd.DataFrame({"energy": energies, "lyapunov": np.repeat([0.3, 0.1, 0.003], 6),
                         "status": np.r_[np.zeros(12, int), [2, 2, 0, 0, 0, 0]]})
    summary = pd.DataFrame({"energy": energies, "alpha": np.r_[np.ones(12), [np.nan, np.nan, 2, 2, 2, 2]]})
    lam, alpha = C.high_energy_claims(summary, traj)
    assert lam.verdict == C.AGREES and "lambda ~ E^-0.5" in lam.ours  # 0.1 -> 0.003 over 1e3 in E
    assert alpha.verdict == C.NO_DATA and "4 fitted, 2 excluded" in alpha.ours  # fewer than MIN_FITTED
    more = pd.concat([summary, pd.DataFrame({"energy": [1e4], "alpha": [2.0]})])
    assert C.high_energy_claims(more, traj)[1].verdict == C.AGREES
    assert C.high_energy_claims(summary, traj.assign(lyapunov=0.3))[0].verdict == C.DISAGREES
    bouts = summary.assign(n_bouts=np.repeat([100, 10, 1], 6), n_trajectories=1)  # per 1e3: 0.1 ... 0.001
    ours = C.high_energy_claims(bouts, traj, duration=1e3)[1].ours
    assert "reverses 0.1, 0.01, 0.001 times per unit time, ~ E^-0.33 for E >= 10" in ours
    np.testing.assert_allclose(C.reversal_rates(bouts, 1e3), [0.1, 0.01, 0.001])
    assert [c.verdict for c in C.high_energy_claims(pd.DataFrame(), traj)] == [C.NO_DATA, C.NO_DATA]


def _M(**settings):
    from engine.store import Manifest

    return Manifest(study_name="s", run_id="20260101-000000-000000", **settings)


def _kept_series(w: float, speed: float, replicas: int = 4) -> pd.DataFrame:
    """Kept series of two groups: a random walk plus an oscillation at w (a velocity peak and a low-frequency
    slope of -2), and bouts of 100 time units at +-speed (1% slower from replica to replica)."""
    t, frames = np.arange(0, 20_000.0, 0.5), []
    for r in range(replicas):
        walk = np.cumsum(np.random.default_rng(r).standard_normal(t.size)) * 0.05 + 0.3 * np.sin(w * t)
        bouts = speed * (1 - 0.01 * r) * 50 * (2 / np.pi) * np.arcsin(np.sin(2 * np.pi * t / 200))
        for g, theta in enumerate((walk, bouts)):
            frames.append(pd.DataFrame({"group": g, "trajectory": 2 * r + g, "replica": r, "time": t, "theta": theta,
                                        "energy": 0.5 + g}))
    return pd.concat(frames, ignore_index=True)


def test_feature_robustness_claims_compare_replica_means():
    def run(name, w, speed, replicas=4, **settings):
        return name, _M(**settings), C.replica_features(_kept_series(w, speed, replicas), 10.0)

    ref = run("s/ref", 1.2247, 0.3, integrator="euler", dt=0.01, precision="f64")
    same = run("s/v", 1.23, 0.305, integrator="verlet", dt=0.01, precision="f64")
    off = run("s/w", 1.4, 0.3, integrator="euler", dt=0.005, precision="f64")
    fast = run("s/f", 1.2247, 0.4, integrator="yoshida4", dt=0.01, precision="f64")
    features = ref[2]
    assert list(features.n) == [4, 4] and features.peak[0] == pytest.approx(1.2247, rel=0.01)
    assert features.speed_lo[1] < features.speed[1] < features.speed_hi[1]  # the replicas' 1% steps: an interval
    assert [c.verdict for c in C.feature_robustness_claims([ref, same])] == [C.AGREES, C.AGREES]
    assert C.feature_robustness_claims([ref, same, off])[0].verdict == C.DISAGREES  # a 14% peak shift
    assert C.feature_robustness_claims([ref, fast])[1].verdict == C.DISAGREES  # 33% faster bouts
    one = run("s/v", 1.23, 0.3, replicas=1, integrator="verlet", dt=0.01, precision="f64")
    assert [c.verdict for c in C.feature_robustness_claims([ref, one])] == [C.NO_DATA, C.NO_DATA]
    assert [c.verdict for c in C.feature_robustness_claims([same])] == [C.NO_DATA, C.NO_DATA]


def test_strobed_alpha_matches_on_a_walk_and_the_hold_is_causal(rng):
    from engine.analysis import held_where, series_alpha

    np.testing.assert_array_equal(held_where(np.arange(6.0), np.array([0, 1, 0, 0, 1, 0], bool)),
                                  [np.nan, 1, 1, 1, 4, 4])
    walk = np.cumsum(rng.standard_normal(200_000)) * 0.1  # alpha = 1
    assert series_alpha(walk, 0.5, (250.0, 2500.0)) == pytest.approx(1.0, abs=0.1)
    flips = np.repeat(rng.random(2000) < 0.5, 100)  # reflected half of the time, in stretches of 50 time units
    assert series_alpha(held_where(walk, ~flips)[np.isfinite(held_where(walk, ~flips))], 0.5, (250.0, 2500.0)) == \
        pytest.approx(1.0, abs=0.1)
    table = pd.DataFrame({"energy": [1.0, 1.5], "alpha": [1.0, 0.98], "alpha_strobed": [1.02, 0.95],
                          "unreflected": [0.6, 0.55]})
    assert C.strobe_claim(table).verdict == C.AGREES
    assert C.strobe_claim(table.assign(alpha_strobed=[1.3, 0.95])).verdict == C.DISAGREES
    assert C.strobe_claim(table.assign(unreflected=1.0)).verdict == C.DISAGREES  # nothing reflected: no test
    assert C.strobe_claim(pd.DataFrame()).verdict == C.NO_DATA


def test_bout_speeds_are_read_between_turning_points():
    t = np.arange(0, 20_000.0, 0.5)
    tri = pd.DataFrame({"group": 0, "time": t, "theta": 0.3 * 50 * (2 / np.pi) *
                        np.arcsin(np.sin(2 * np.pi * t / 200))})  # bouts of 100 at +-0.3
    speeds = C.bout_speeds(tri, 10.0)
    # turning points are resolved at the window (10 of a 100-long bout): the speed reads low by up to 10%
    assert len(speeds) > 150 and np.median(speeds) == pytest.approx(0.3 * 0.95, rel=0.05)
