"""On-the-fly statistics: synthetic processes with known exponents through the kernel observers, the
in-kernel accumulators against NumPy on a stored series, Lyapunov exponents and the paper's regimes;
the observables seam (one module per observable, no Taichi in the analysis layer)."""
import math

import numpy as np
import pandas as pd
import pytest

from engine import Ensemble, Parameters, analysis, initial, measure, observables as ob, tails
from engine.observables.bouts import bout_bin, turning_points
from engine.replay import replay
from engine.groups import Groups

DT_S = 0.1  # sample interval of the synthetic series


def levy_walk(rng, n, k, nu, t0, speed=1.0, alternate=False):
    """theta at samples 0..k of n Levy walks: bouts of constant velocity +-speed with Pareto(nu, t0)
    durations (P(T > x) = (x / t0)^-nu); random directions, or alternating ones (every bout a reversal)."""
    total = k * DT_S
    t = np.arange(k + 1) * DT_S
    out = np.empty((n, k + 1))
    for i in range(n):
        d = t0 * rng.uniform(size=int(2 * total * (nu - 1) / (nu * t0)) + 100) ** (-1 / nu)
        while d.sum() < total:
            d = np.concatenate([d, t0 * rng.uniform(size=d.size) ** (-1 / nu)])
        ends = np.cumsum(d)
        m = int(np.searchsorted(ends, total)) + 1
        d, ends = d[:m], ends[:m]
        signs = np.where(np.arange(m) % 2 == 0, 1.0, -1.0) * rng.choice([-1.0, 1.0]) if alternate \
            else rng.choice([-1.0, 1.0], m)
        idx = np.searchsorted(ends, t, side="right").clip(max=m - 1)
        pos_at_start = np.concatenate([[0.0], np.cumsum(signs * speed * d)[:-1]])
        out[i] = pos_at_start[idx] + signs[idx] * speed * (t - (ends - d)[idx])
    return out


def fit_of(cfg, theta, window=None):
    obs, acc, res = replay(cfg, theta, DT_S)
    m = obs.readout("msd", acc, res).m
    j = list(m.moments).index(2.0)
    return m, analysis.fit_msd(m.lags, m.sums[:, :, j], m.counts, window or cfg.msd.fit_window, n_boot=300)


def summary_of(cfg, *batches):
    """The one-group summary row of synthetic series (batches of trajectories of one length, replayed
    one batch at a time to bound memory) through the observers, with the defaults of the fits (the
    KS-chosen nu cutoff, its goodness of fit)."""
    parts = [replay(cfg, theta, DT_S) for theta in batches]
    obs, res = parts[0][0], parts[0][2]
    acc = np.concatenate([acc for _, acc, _ in parts])
    n = acc.shape[0]
    groups, summary = Groups(np.zeros(n, int), np.ones(n, bool)), {}
    for r in obs.readouts(acc, res):
        summary.update(r.group_summary(groups, analysis.FitConfig(n_boot=200), summary))
    return pd.Series({k: v[0] for k, v in summary.items()})


def test_ballistic_gives_alpha_two_and_2K_equal_v_squared():
    """SI: sigma^2 = 2 D t^alpha with alpha = 2 gives 2 D = v^2 for steady rotation; that coefficient is
    the generalised K_alpha (rad^2/t^alpha), and D (a diffusion coefficient) is not reported.  An exact
    power law has no window systematic."""
    v = 0.37
    theta = v * np.arange(20_001)[None, :] * DT_S * np.ones((3, 1)) + np.array([[0.1], [2.0], [-1.0]])
    _, f = fit_of(ob.ObserveConfig(msd=ob.MSDConfig(segment=500.0)), theta)
    assert f.alpha == pytest.approx(2.0, abs=1e-9)
    assert 2 * f.K == pytest.approx(v**2, rel=1e-9)
    assert f.alpha_sys == pytest.approx(0.0, abs=1e-9) and f.alpha_ci_collapsed
    assert np.isnan(f.D) and not f.diffusive


def test_gaussian_random_walk_gives_alpha_one_and_its_D(rng):
    """Brownian motion with D = 0.05: alpha = 1 within its interval and D = MSD / (2 t) within 5%."""
    sigma = 0.1  # per sample: MSD = sigma^2 t / DT_S, so D = 0.05
    theta = np.concatenate([np.zeros((32, 1)), np.cumsum(sigma * rng.standard_normal((32, 100_000)), axis=1)], axis=1)
    _, f = fit_of(ob.ObserveConfig(msd=ob.MSDConfig(segment=200.0)), theta)  # 16000 segments: window [10, 100]
    assert f.alpha_lo <= 1.0 <= f.alpha_hi and abs(f.alpha - 1) < 0.05 and f.diffusive
    assert f.D == pytest.approx(sigma**2 / DT_S / 2, rel=0.05)
    assert f.D_lo <= sigma**2 / DT_S / 2 <= f.D_hi
    assert f.alpha_sys < 0.05


def test_the_default_window_moves_with_the_segment():
    assert ob.MSDConfig().fit_window == (250.0, 2500.0)
    assert ob.MSDConfig(segment=1000.0).fit_window == (50.0, 500.0)
    assert ob.MSDConfig(segment=1000.0, window=(10.0, 20.0)).fit_window == (10.0, 20.0)
    assert analysis.systematic_windows((250.0, 2500.0)) == ((100.0, 1000.0), (500.0, 5000.0))
    obs, acc, res = replay(ob.ObserveConfig(msd=ob.MSDConfig(segment=200.0)), np.zeros((1, 2001)), DT_S)
    r = obs.readout("msd", acc, res)
    assert r.window == (10.0, 100.0) and r.m.lags.max() == pytest.approx(200.0 - DT_S)


LEVY = ob.ObserveConfig(msd=ob.MSDConfig(segment=500.0), bouts=ob.BoutsConfig(window=0.1))
"""Levy walks of t0 = 0.1 (one sample): the default window [25, 250] spans 250-2500 t0, 40 segments per walk."""


def test_levy_walk_exponents_recovered(rng):
    """Levy walks (ballistic bouts, Pareto durations, every bout a reversal) with known nu: the
    KS-chosen binned MLE recovers nu within 0.1, alpha (default window) is within 0.05 of 3 - nu, and
    zeta(q) has the Levy-walk shape (Rebenshtok et al. 2014): slope 1/nu below q = nu, 1 above.  (Near
    nu = 1 and nu = 2 the approach to 3 - nu is slow, corrections ~ t^-(nu-1) and t^-(2-nu): at 2500 t0,
    nu = 1.3 gives alpha 1.65-1.66 and nu = 1.7 gives 1.39, so alpha = 3 - nu is tested at nu = 1.5,
    and nu alone near the edges below.)  512 walks: the 95% interval of alpha is +-0.03 (four seeds:
    1.488-1.520)."""
    nu = 1.5
    s = summary_of(LEVY, *[levy_walk(rng, 128, 200_000, nu=nu, t0=0.1, alternate=True) for _ in range(4)])
    assert s.nu == pytest.approx(nu, abs=0.1)
    assert s.alpha == pytest.approx(3 - nu, abs=0.05)
    assert s.zeta_slope_high == pytest.approx(1.0, abs=0.1)
    assert s.zeta_slope_low == pytest.approx(1 / nu, abs=0.1)
    assert s.zeta_q_c == pytest.approx(nu, abs=0.5)


@pytest.mark.parametrize("nu", [1.2, 1.8])
def test_levy_walk_tail_exponent_near_the_edges(rng, nu):
    """nu within 0.1 near both ends of the Levy-walk range, from the KS-chosen cutoff."""
    s = summary_of(LEVY, levy_walk(rng, 64, 200_000, nu=nu, t0=0.1, alternate=True))
    assert s.nu == pytest.approx(nu, abs=0.1) and s.n_bouts_tail >= 1000


def test_nu_cutoff_chosen_above_a_non_power_law_body(rng):
    """Bouts uniform below 20 and Pareto(nu = 1.5) above: the least-KS cutoff lands near 20, nu within
    0.1, the power law fits (p > 0.05), and the scan in the bouts table shows nu drifting below the
    cutoff."""
    from engine.observables.bouts import bout_bin, bout_bin_edges

    edges = bout_bin_edges(64)
    lengths = np.concatenate([20 * rng.uniform(size=5000) ** (-1 / 1.5), rng.uniform(1, 20, 5000)])
    counts = np.bincount([min(bout_bin(int(x)), 63) for x in lengths], minlength=64).astype(float)
    scan = tails.scan_nu_rows(edges, counts[None])
    f = scan.chosen()
    assert 14 <= f.t_min[0] <= 40 and f.nu[0] == pytest.approx(1.5, abs=0.1)
    assert tails.gof_rows(edges, counts[None], scan, 100)[0] > 0.05
    assert scan.nu[0, 4] < 1.2  # the cutoff at 4: the flat body drags nu down


def test_lognormal_bouts_lose_the_likelihood_ratio_and_drift_in_the_scan(rng):
    """Bout lengths log-normal (median e^4 ~ 55, sigma = 1): above the median and above 3 medians the
    likelihood ratio favours the log-normal decisively (R < 0, p < 1e-4), and nu(t_min) of the scan rises
    by more than 0.5 between them (a curved tail, not a power law).  The KS choice itself retreats to the
    last ~100 bouts (Clauset et al.: a small tail of anything looks like a power law), which is why the
    scan and the ratio are stored beside it."""
    from engine.observables.bouts import bout_bin, bout_bin_edges

    edges = bout_bin_edges(64)
    lengths = np.exp(rng.normal(4.0, 1.0, 20_000))
    counts = np.bincount([min(bout_bin(int(x)), 63) for x in lengths if x >= 1], minlength=64).astype(float)[None]
    for t_min in (55.0, 160.0):
        R, p = tails.lognormal_lr_rows(edges, counts, tails.fit_nu_rows(edges, counts, t_min))
        assert R[0] < 0 and p[0] < 1e-4, (t_min, R, p)
    scan = tails.scan_nu_rows(edges, counts)
    at = np.searchsorted(scan.t_min, [55.0, 160.0])
    assert scan.nu[0, at[1]] - scan.nu[0, at[0]] > 0.5
    assert scan.chosen().n_tail[0] < 0.01 * counts.sum()


def test_bout_tail_exponent_recovered(rng):
    nu_true, t0 = 1.5, 50.0
    theta = levy_walk(rng, 16, 400_000, nu=nu_true, t0=t0, alternate=True)
    cfg = ob.ObserveConfig(msd=None, bouts=ob.BoutsConfig(window=1.0))
    obs, acc, res = replay(cfg, theta, DT_S)
    b = obs.readout("bouts", acc, res)
    fit = tails.fit_nu(b.edges, b.hist.sum(axis=0), t_min=t0)
    assert fit.n_tail > 300
    assert abs(fit.nu - nu_true) < 3 * fit.nu_err + 0.05, fit
    assert fit.levy_alpha == pytest.approx(3 - fit.nu)


def numpy_moments_segments(theta, segment, lags, twice):
    k = theta.shape[1] - 1
    out = np.zeros((theta.shape[0], len(lags), len(twice)))
    for j, lag in enumerate(lags):
        origins = np.arange(0, k - lag + 1, segment)
        d = np.abs(theta[:, origins + lag] - theta[:, origins])
        for iq, n in enumerate(twice):
            out[:, j, iq] = np.sum(d ** (n / 2), axis=1)
    return out


def numpy_moments_multitau(theta, table, twice):
    k = theta.shape[1] - 1
    out = np.zeros((theta.shape[0], len(table), len(twice)))
    for j, (lag, level) in enumerate(table):
        times = np.arange(lag, k + 1)
        times = times[times % (1 << level) == 0]
        d = np.abs(theta[:, times] - theta[:, times - lag])
        for iq, n in enumerate(twice):
            out[:, j, iq] = np.sum(d ** (n / 2), axis=1)
    return out


def numpy_bouts(theta, window, n_bins):
    from engine.observables.bouts import bout_bin

    hist = np.zeros((theta.shape[0], n_bins))
    first = np.zeros(theta.shape[0])
    for i, th in enumerate(theta):
        blocks = (th.size - 1) // window
        means = th[1: 1 + blocks * window].reshape(blocks, window).mean(axis=1)
        sign, run = 0.0, 0
        for vel in np.diff(means):
            new = 1.0 if vel > 0 else (-1.0 if vel < 0 else sign)
            if sign == 0:
                sign, run = new, 1
            elif new == sign:
                run += 1
            else:
                if first[i] == 0:
                    first[i] = run
                else:
                    hist[i, min(bout_bin(run), n_bins - 1)] += 1
                sign, run = new, 1
    return hist, first


def test_in_kernel_accumulators_equal_numpy_on_the_stored_series():
    prm = Parameters()
    q, v, _, _ = initial.energy_shell(prm, 0.6, 5, seed=11)
    cfg = ob.ObserveConfig(msd=ob.MSDConfig(segment=50.0, n_lags=12), multitau=ob.MultiTauConfig(p=8, levels=6,
                           moments=(1.0, 2.0)), bouts=ob.BoutsConfig(window=1.0), series=ob.SeriesConfig(stride=0.1, capacity=700))
    ens = Ensemble(prm, q, v, dt=0.01, observe=cfg)
    obs = ens.observers
    for _ in range(3):
        ens.advance(10_000)  # three slices; the series buffer is drained in between
    r12 = q[:, 0] - q[:, 1]
    stored = ens.points("series")
    theta = np.concatenate([np.arctan2(r12[:, 1], r12[:, 0])[:, None], stored[:, :, 0]], axis=1)
    assert theta.shape == (5, 3001)
    np.testing.assert_allclose(theta[:, -1], ens.result().theta, rtol=0, atol=0)
    np.testing.assert_array_equal(stored[:, -1, 1:], ens.result().q.reshape(5, 6))  # positions at the last sample
    acc, res = ens.accumulators(), ens.result()
    seg, msd, mt, bouts = obs.readout("msd", acc, res).m, obs["msd"], obs["multitau"], obs["bouts"]
    np.testing.assert_allclose(seg.sums, numpy_moments_segments(theta, msd.segment, msd.lags, msd.twice),
                               rtol=1e-12, atol=1e-12)
    expected_counts = [len(range(0, 3000 - lag + 1, 500)) for lag in msd.lags]
    np.testing.assert_array_equal(seg.counts, expected_counts)
    mt_sums = acc[:, mt.offset + mt.levels * mt.p:][:, : mt.n_lags * 2]
    np.testing.assert_allclose(mt_sums.reshape(5, -1, 2), numpy_moments_multitau(theta, obs.config.multitau.lag_table(), mt.twice),
                               rtol=1e-12, atol=1e-12)
    hist, first = numpy_bouts(theta, bouts.window, bouts.n_bins)
    b = obs.readout("bouts", acc, res)
    np.testing.assert_array_equal(b.hist, hist)
    np.testing.assert_allclose(b.first, first * bouts.window * 0.1)
    assert hist.sum() > 10  # the check below has bouts to compare
    for i in range(5):  # the turning points drawn over theta(t) (paper Fig. 3a) are the kernel's bout ends
        turns = turning_points(theta[i], bouts.window)
        assert len(turns) == hist[i].sum() + (first[i] > 0)
        lengths = np.diff(turns) // bouts.window
        np.testing.assert_array_equal(np.bincount([min(bout_bin(int(n)), bouts.n_bins - 1) for n in lengths],
                                                  minlength=bouts.n_bins), b.hist[i])


def test_segment_and_multitau_estimators_agree():
    """Same run, same lags, two estimators of the MSD.  At a regular energy (E = 0.2) they agree to 4% at
    lags 100..400, where the ballistic part dominates; at short lags the non-overlapping segments (20
    origins per trajectory, replicas of a regular orbit nearly identical) sample the oscillation phase
    at few origins and differ by up to ~50%, which is the point of the overlapping estimator; in the diffusive regime (E = 1.3) their alphas agree within the bootstrap intervals."""
    from engine.kernels.observers import MultiTauMoments, SegmentMoments

    prm = Parameters()
    for energy, check in ((0.2, "tight"), (1.3, "interval")):
        q, v, _ = initial.rescale_to_energy(prm, "normal_modes", [[1.3, 1.3, 1.3]], [[0, np.pi / 8, 0]], [energy])
        q, v, g, r = initial.replicas(prm, q, v, 8)
        multitau = MultiTauMoments(16, 10, (4,))
        lags = sorted(lag for lag, _ in ob.MultiTauConfig(p=16, levels=10).lag_table() if lag < 5000)  # the same lags for both
        config = ob.ObserveConfig(msd=ob.MSDConfig(segment=1000.0), multitau=ob.MultiTauConfig(p=16, levels=10))
        segments = SegmentMoments(10_000, lags, tuple(round(2 * q) for q in ob.DEFAULT_MOMENTS))
        obs = ob.Observers(config, {"msd": segments, "multitau": multitau}, 0.1)  # custom lags: kernel parts by hand
        ens = Ensemble(prm, q, v, dt=0.01, observe=obs)
        ens.advance(2_000_000)
        acc, res = ens.accumulators(), ens.result()
        seg, mt = obs.readout("msd", acc, res).m, obs.readout("multitau", acc, res).m
        at = (seg.lags >= 100) & (seg.lags <= 400)
        np.testing.assert_allclose(seg.lags, mt.lags[: seg.lags.size])
        a, b = seg.mean()[at, 3], mt.mean()[: seg.lags.size][at, 0]
        fs = analysis.fit_msd(seg.lags, seg.sums[:, :, 3], seg.counts, (10, 400))
        fm = analysis.fit_msd(mt.lags, mt.sums[:, :, 0], mt.counts, (10, 400))
        if check == "tight":
            np.testing.assert_allclose(a, b, rtol=0.04)
        else:
            assert fs.alpha_hi >= fm.alpha_lo and fm.alpha_hi >= fs.alpha_lo  # the intervals overlap
        # the overlapping origins give a tighter interval for the same steps
        assert (fm.alpha_hi - fm.alpha_lo) <= (fs.alpha_hi - fs.alpha_lo) + 1e-12


def regime_tables(energies, duration, observe_cfg, replicas=8):
    prm = Parameters()
    q, v, _ = initial.rescale_to_energy(prm, "normal_modes", [[1.3, 1.3, 1.3]] * len(energies),
                                        [[0, np.pi / 8, 0]] * len(energies), energies)
    q, v, g, r = initial.replicas(prm, q, v, replicas)
    return measure(q, v, group=g, replica=r, dt=0.01, duration=duration, observe=observe_cfg)


def test_paper_regimes_short_run():
    """SI Fig. alpha(E): alpha ~ 2 at E = 0.2, alpha ~ 1 at E = 1.3 (4e4 time units, 8 replicas)."""
    tables = regime_tables([0.2, 1.3], 40_000.0, ob.ObserveConfig(msd=ob.MSDConfig(segment=2000.0, window=(20.0, 400.0))))
    low, high = tables.summary.iloc[0], tables.summary.iloc[1]
    assert low.alpha > 1.85
    assert 0.75 < high.alpha < 1.25 and high.alpha_lo < 1.0 < high.alpha_hi + 0.1
    # symplectic Euler at dt = 0.01: a bounded O(dt) energy error, under 2% of E
    traj = tables.trajectories
    assert (traj.energy_error_max < 0.02 * traj.energy).all()


def test_a_regular_slowly_rotating_orbit_is_ballistic_with_the_defaults():
    """E = 0.1 on the (0, pi/8, 0) ray is a regular orbit that turns slowly; with the default window
    [d/20, d/2] of d = 5000 its oscillations have averaged out and alpha >= 1.95 (the old [10, 500]
    window gave 1.84-1.88)."""
    s = regime_tables([0.1], 50_000.0, ob.ObserveConfig(), replicas=2).summary.iloc[0]
    assert s.alpha >= 1.95 and s.alpha_sys < 0.05


def test_lyapunov_regular_and_chaotic():
    """E = 0.02 is regular: the finite-time exponent decays like log(t)/t (< 0.01 at t = 2000);
    E = 1.3 is chaotic: clearly positive."""
    tables = regime_tables([0.02, 1.3], 2000.0, ob.ObserveConfig(msd=None, lyapunov=ob.LyapunovConfig()), replicas=2)
    lam = tables.summary.lyapunov.to_numpy()
    assert abs(lam[0]) < 0.01
    assert lam[1] > 0.1


def test_running_lyapunov_converges_for_chaos_and_falls_for_a_regular_orbit(tmp_path):
    """lyapunov.running keeps lambda(t) = sum(t) / t at four times per decade.  E = 1.2 (chaotic): it
    settles, lambda(1000) within 5% of lambda at the end (2000), and the spread of the finite-time
    exponents over the replicas narrows from t = 100 to the end; E = 0.05 (regular): the deviation grows
    linearly, so lambda(t) falls like ln(t)/t, by more than 3x over the decade 100 -> 1000 (ln t / t
    gives 6.7; measured 4.7).  The last row is the run's end, whose mean is the summary's lyapunov; the
    table is only written when asked for (the default keeps the columns and tables of every earlier run)."""
    from engine import runner, study as study_mod
    from engine.observables.lyapunov import RUNNING_COUNTS
    from engine.store import Store

    store = Store(tmp_path)
    raw = {"study": {"name": "lyap"}, "initial": {"energy": [0.05, 1.2], "replicas": 4, "seed": 3},
           "integrate": {"dt": 0.01, "duration": 2000.0},
           "observe": {"msd": {"segment": 200.0}, "lyapunov": {"running": True}}, "run": {"n_boot": 20}}
    runner.run(study_mod.parse(raw), store, progress=False)
    run_id = store.catalogue().run_id.iloc[0]
    table, summary = store.read_table("lyap", run_id, "lyapunov_time"), store.read_table("lyap", run_id, "summary")
    expected = [float(n) for n in RUNNING_COUNTS if n < 2000] + [2000.0]  # renorm = 1: count n at t = n
    for g, rows in table.groupby("group"):
        assert rows.time.tolist() == expected and (rows.n == 4).all()
        assert rows.lyapunov_mean.iloc[-1] == pytest.approx(summary.lyapunov[g], rel=1e-12)
    at = lambda g, t: table[(table.group == g) & (table.time == t)].iloc[0]  # noqa: E731
    assert at(1, 1000.0).lyapunov_median == pytest.approx(at(1, 2000.0).lyapunov_median, rel=0.05)
    assert at(1, 2000.0).lyapunov_median > 0.1
    spread = lambda g, t: at(g, t).lyapunov_hi - at(g, t).lyapunov_lo  # noqa: E731
    assert spread(1, 2000.0) < spread(1, 100.0)
    assert at(0, 100.0).lyapunov_median > 3 * at(0, 1000.0).lyapunov_median > 0
    raw["observe"]["lyapunov"] = {}
    raw["study"]["name"] = "plain"
    runner.run(study_mod.parse(raw), store, progress=False)
    cat = store.catalogue()
    assert "lyapunov_time" not in cat[cat.study == "plain"].tables.iloc[0]


def test_angular_velocity_spectrum_peaks_at_the_degenerate_frequency():
    prm = Parameters()
    q, v, _ = initial.rescale_to_energy(prm, "normal_modes", [[1.0, 1.0, 1.0]], [[0, np.pi / 8, 0]], [0.02])
    cfg = ob.ObserveConfig(msd=None, series=ob.SeriesConfig(stride=0.1, capacity=5000))
    ens = Ensemble(prm, q, v, dt=0.01, observe=cfg)
    ens.advance(200_000)
    omega, p_theta, p_vel = analysis.spectra(ens.points("series")[0, :, 0], 0.1)
    assert omega[np.argmax(p_vel[1:]) + 1] == pytest.approx(math.sqrt(1.5), abs=0.03)


def test_memory_per_trajectory_at_the_defaults():
    assert ob.ObserveConfig().build(0.1, Parameters()).bytes_per_trajectory() < 4096


@pytest.mark.parametrize("moments", [(0.3,), (2.0, 2.0), (-1.0,)])
def test_bad_moments(moments):
    with pytest.raises(ValueError, match="moments"):
        ob.MSDConfig(segment=100.0, moments=moments)
