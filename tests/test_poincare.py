"""Poincare sections in Birkhoff coordinates and a small phase map (issue: sections and maps)."""
import math

import numpy as np
import pandas as pd
import pytest

from engine import Ensemble, Parameters, initial, observables as ob, runner, study as study_mod
from engine.observables.poincare import birkhoff, crossings_table
from engine.store import Store


def crossings(q, v, duration, dt=0.01, stride=10, integrator="verlet", **sec):
    prm = Parameters()
    ens = Ensemble(prm, q, v, dt=dt, integrator=integrator, sample_stride=stride,
                   observe=ob.ObserveConfig(msd=None, poincare=ob.PoincareConfig(**sec)))
    ens.advance(int(round(duration / dt)))
    return crossings_table(ens.points("poincare"), prm), ens


def test_birkhoff_of_a_pure_linear_mode():
    """dw = A cos(wt + phi), dp = -(A w / 4) sin(wt + phi): I = H / w and the angle is wt + phi."""
    om = math.sqrt(1.5)
    w = np.array([[0.01 * math.cos(0.3), 0.02 * math.cos(1.0), 2.0]])
    p = np.array([[-0.01 * om / 4 * math.sin(0.3), -0.02 * om / 4 * math.sin(1.0), 0.0]])
    b = birkhoff(w, p).iloc[0]
    assert b.J1 == pytest.approx(om * 0.01**2 / 8) and b.J2 == pytest.approx(om * (0.01**2 + 0.02**2) / 8)
    assert b.psi1 == pytest.approx(2 * math.pi + 0.3 - 1.0) and b.psi2 == pytest.approx(1.0)


def test_low_energy_crossings_stay_on_one_invariant_curve(paper):
    """E = 0.0075 (SI Fig. a, all regular): over t = 40 000 (~11 000 crossings, many circuits around the
    fixed point) the crossings of each of six shape-mode initial conditions (degenerate amplitude ratios
    0.4, 0.7, 1 and phase differences pi/2, pi/4, rescaled to E) stay on one invariant curve: every point of the second half
    lies within 0.01 of the points of the first half (the curves' measured half-width is <= 0.005; the
    projection of the section's 2-torus on (J1/J2, psi1) is a thin band), the J1/J2 range does not grow
    by more than 0.02, and psi1 never changes rotation sense.  (Random energy-shell states can start in
    the region where the SI notes that "the trajectory sticks to J1/J2 = 0"; they are avoided here.)
    The same criteria fail for every trajectory at E = 1.0 (all chaotic)."""
    from scipy.spatial import cKDTree

    def on_one_curve(g):
        pts = np.column_stack([g.J1_over_J2, g.psi1 / (2 * np.pi)])
        first, second = pts[: len(pts) // 2], pts[len(pts) // 2:]
        dist = cKDTree(first).query(second)[0]
        return dist.max() < 0.01 and np.ptp(pts[:, 0]) < np.ptp(first[:, 0]) + 0.02

    def one_sense(g):
        sense = g.psi1 < np.pi
        return sense.all() or (~sense).all()

    amps = [[1.0, r, 0.5] for r in (0.4, 0.7, 1.0) for _ in range(2)]
    phases = [[d, 0.0, 0.0] for _ in range(3) for d in (np.pi / 2, np.pi / 4)]
    q, v, _ = initial.rescale_to_energy(paper, "shape_modes", amps, phases, [0.0075] * 6)
    df, ens = crossings(q, v, 40_000.0)
    assert ens.dropped("poincare") == 0 and not df.reflected.any()
    for _, g in df.groupby("trajectory"):
        assert len(g) > 10_000 and one_sense(g) and on_one_curve(g)
    q, v, _, _ = initial.energy_shell(paper, 1.0, 6, seed=3)
    chaotic, _ = crossings(q, v, 40_000.0)
    assert not any(on_one_curve(g) or one_sense(g) for _, g in chaotic.groupby("trajectory"))


def test_steady_rotation_fixed_point(paper):
    """Equal degenerate actions at psi1 = pi/2 (J1/J2 = 0.5): the crossings stay near the fixed point and
    the triangle rotates at the constVel rate (1/16) sqrt(3/2) A^2 (within 2%)."""
    a = 0.1
    q, v = initial.shape_modes(paper, [[a, a, 0.02]], [[np.pi / 2, 0, 0]])
    df, ens = crossings(q, v, 4000.0)
    assert abs(df.J1_over_J2 - 0.5).max() < 0.03 and abs(df.psi1 - np.pi / 2).max() < 0.1
    rate = ens.result().theta[0] / ens.time
    assert rate == pytest.approx(np.sqrt(1.5) / 16 * a * a, rel=0.02)


def test_crossing_coordinates_do_not_depend_on_dt(paper):
    """Yoshida-4 at dt = 0.01 and 0.005, sampling every 10 steps (h = 0.1 and 0.05): the interpolated
    crossings over t <= 100 agree to 1e-6.  The Hermite interpolation error is ~h^4 max|q(4)| / 384, about
    3e-7 at h = 0.1; the integration error of Yoshida-4 shifts the phase by ~dt^4 t, ~5e-7 at t = 100."""
    q, v, _, _ = initial.energy_shell(paper, 0.2, 3, seed=5)  # regular: no exponential growth of differences
    a, _ = crossings(q, v, 100.0, dt=0.01, stride=10, integrator="yoshida4")
    b, _ = crossings(q, v, 100.0, dt=0.005, stride=10, integrator="yoshida4")
    assert len(a) == len(b) > 60
    for col in ("time", "w1", "w2", "p1", "p2", "p3", "J1_over_J2"):
        np.testing.assert_allclose(a[col], b[col], atol=1e-6, rtol=0)
    np.testing.assert_allclose(a.w3, 2.0, atol=1e-9)  # on the surface


def test_buffer_overflow_is_counted_and_kept_points_are_valid(paper):
    q, v, _, _ = initial.energy_shell(paper, 0.3, 8, seed=1)
    full, ens_full = crossings(q, v, 100.0)
    small, ens_small = crossings(q, v, 100.0, capacity=16, min_interval=100_000)  # launches far too long
    assert ens_full.dropped("poincare") == 0 and len(full) > 100
    assert ens_small.dropped("poincare") > 0
    assert len(small) + ens_small.dropped("poincare") == len(full)
    key = ["trajectory", "time"]
    merged = small.merge(full, on=key, suffixes=("", "_full"))
    assert len(merged) == len(small)  # every stored point is a true crossing
    np.testing.assert_allclose(merged.J1_over_J2, merged.J1_over_J2_full)
    capped, ens_capped = crossings(q, v, 100.0, max_points=50)
    assert len(capped) == 50 and ens_capped.dropped("poincare") == len(full) - 50


def test_small_phase_map(tmp_path):
    """A 4 x 50 map of (E, phase difference), 2 replicas per cell: alpha ~ 2 in the low-energy rows and
    alpha ~ 1 in the high-energy rows (medians over the cells of a row)."""
    raw = {"study": {"name": "map"},
           "initial": {"family": "normal_modes", "amplitudes": [1.3, 1.3, 1.3], "phases": [0, 0, 0], "replicas": 2,
                       "grid": [{"parameter": "energy", "values": [0.1, 0.2, 1.2, 1.4]},
                                {"parameter": "phase_difference", "start": 0.05, "stop": 3.0, "num": 50}]},
           "integrate": {"dt": 0.01, "duration": 20000.0},
           "observe": {"msd": {"segment": 1000.0, "window": [20.0, 200.0]}, "lyapunov": {}},
           "run": {"chunk_size": 512, "n_boot": 20}}
    path = runner.run(study_mod.parse(raw), Store(tmp_path), progress=False)
    summary = pd.read_parquet(path / "summary.parquet")
    assert len(summary) == 200 and {"energy_target", "phase_difference", "lyapunov"} <= set(summary.columns)
    rows = summary.groupby("energy_target").alpha.median()
    assert rows[0.1] > 1.8 and rows[0.2] > 1.8
    assert 0.7 < rows[1.2] < 1.3 and 0.7 < rows[1.4] < 1.3
    lam = summary.groupby("energy_target").lyapunov.median()
    assert lam[1.4] > 5 * lam[0.1]


def test_poincare_study_writes_the_table(tmp_path):
    raw = {"study": {"name": "sec"}, "initial": {"family": "energy_shell", "energy": [0.0075, 1.0], "states_per_energy": 3,
                                                "replicas": 1},
           "integrate": {"dt": 0.01, "duration": 500.0, "integrator": "verlet"},
           "observe": {"msd": {"segment": 100.0, "window": [5.0, 40.0]}, "poincare": {}}}
    path = runner.run(study_mod.parse(raw), Store(tmp_path), progress=False)
    pts = pd.read_parquet(path / "poincare.parquet")
    assert {"trajectory", "group", "energy", "time", "J1_over_J2", "psi1", "reflected"} <= set(pts.columns)
    assert sorted(pts.energy.round(4).unique()) == [0.0075, 1.0]
    assert pts.J1_over_J2.between(0, 1).all() and pts.psi1.between(0, 2 * np.pi).all()
