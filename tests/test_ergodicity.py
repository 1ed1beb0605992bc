"""The ergodicity observable (engine.observables.ergodicity): the kernel code fed synthetic series with
known answers through engine.replay -- Brownian motion (EB = 4 D / (3 T), ratio 1, Gaussian
propagator), a line of one speed (EB = 0) -- every column against a direct NumPy computation, and a
real run through the store."""
import numpy as np
import pytest

from engine import propagator, runner
from engine import study as study_mod
from engine.analysis import FitConfig
from engine.groups import Groups
from engine.observables import ErgodicityConfig, ObserveConfig
from engine.replay import replay
from engine.store import Store

SAMPLE_DT = 1.0


def _readout(theta, cfg=ErgodicityConfig(p=8, levels=9, window=(20.0, 200.0)), n_boot=200):  # stride 1 = one sample
    observers, acc, result = replay(ObserveConfig(msd=None, ergodicity=cfg), theta, SAMPLE_DT)
    readout = observers.readout("ergodicity", acc, result)
    groups = Groups(np.zeros(theta.shape[0], int), np.ones(theta.shape[0], bool))
    summary = readout.group_summary(groups, FitConfig(n_boot=n_boot), {})
    return readout, readout.group_rows(groups, slice(None)), summary


def _tamsd(theta, lag, spacing):
    """The decimated TAMSD of each row: origins every ``spacing`` samples, as the kernel takes them."""
    k = theta.shape[1] - 1
    origins = np.arange(0, k - lag + 1)
    origins = origins[(origins + lag) % spacing == 0]
    return ((theta[:, origins + lag] - theta[:, origins]) ** 2).mean(axis=1)


def test_every_column_is_the_direct_computation():
    rng = np.random.default_rng(1)
    theta = np.cumsum(rng.standard_normal((40, 3001)) * 0.3, axis=1)
    theta[:, 0] = 0.0
    readout, rows, _ = _readout(theta)
    cfg = ErgodicityConfig(p=8, levels=9)
    levels = dict(cfg.grid().lag_table())
    for lag in (1, 5, 8, 12, 40, 96, 640, 1024):
        row = rows[rows.lag == lag].iloc[0]
        ta = _tamsd(theta, lag, 1 << levels[lag])
        np.testing.assert_allclose(readout.tamsd[:, list(readout.lags).index(lag)], ta, rtol=1e-12)
        x2 = (theta[:, lag] - theta[:, 0]) ** 2
        np.testing.assert_allclose([row["tamsd"], row["eamsd"], row["ratio"], row["eb"], row["kurtosis"]],
                                   [ta.mean(), x2.mean(), ta.mean() / x2.mean(), (ta**2).mean() / ta.mean()**2 - 1,
                                    (x2**2).mean() / x2.mean()**2], rtol=1e-10)
    assert rows.lag.max() == 2048  # the grid's longest lag (8 x 2^8), within the run of 3000 samples
    theta[3] = np.nan  # one non-finite trajectory: the others keep their exponents
    assert np.isnan(_readout(theta)[0].alpha_ta[3]) and np.isfinite(np.delete(_readout(theta)[0].alpha_ta, 3)).all()


def test_a_stride_sees_the_decimated_series():
    """With stride 4 the grid sees every fourth sample: the same numbers as stride 1 on theta[:, ::4], at
    lags four times as long."""
    rng = np.random.default_rng(4)
    theta = np.cumsum(rng.standard_normal((24, 2001)), axis=1)
    theta[:, 0] = 0.0
    strided, rows, _ = _readout(theta, ErgodicityConfig(stride=4.0, p=8, levels=6, window=(40.0, 400.0)))
    plain, plain_rows, _ = _readout(theta[:, ::4], ErgodicityConfig(p=8, levels=6, window=(10.0, 100.0)))
    np.testing.assert_allclose(strided.lags, 4 * plain.lags)
    np.testing.assert_allclose(strided.tamsd, plain.tamsd, rtol=1e-12)
    np.testing.assert_allclose(strided.disp, plain.disp, rtol=1e-12)


def test_brownian_motion_has_the_known_eb_and_is_ergodic():
    """1000 Brownian trajectories of T = 10000 samples: EB(D) within 15% of 4 D / (3 T) for 20 <= D <= T / 50
    (its sampling error from 1000 trajectories is ~ sqrt(2/1000) ~ 5%; the discrete-time correction is
    O(1 / D^2) and the decimated origins' excess a few per cent), the TAMSD/EAMSD ratio's interval holds
    1 at 90% of the lags, the kurtosis is 3 within 0.6 (about 4 of its standard errors sqrt(24 / n)) and
    the trajectories' exponents centre on 1."""
    rng = np.random.default_rng(2)
    theta = np.zeros((1000, 10001))
    theta[:, 1:] = np.cumsum(rng.standard_normal((1000, 10000)), axis=1)
    _, rows, summary = _readout(theta, ErgodicityConfig(p=8, levels=8, window=(20.0, 200.0)))
    short = rows[(rows.lag >= 20) & (rows.lag <= 200)]
    np.testing.assert_allclose(short.eb, 4 * short.lag / (3 * 10000), rtol=0.15)
    assert ((rows.ratio_lo <= 1) & (rows.ratio_hi >= 1)).mean() >= 0.9
    assert np.abs(rows["kurtosis"] - 3).max() < 0.6
    assert summary["alpha_ta"][0] == pytest.approx(1.0, abs=0.02)
    assert summary["alpha_ta_q16"][0] < 1 < summary["alpha_ta_q84"][0]


def test_a_line_of_one_speed_has_no_ergodicity_breaking():
    """theta = theta0 +- v t: every trajectory's TAMSD is v^2 D^2, so EB = 0 and the ratio is 1 exactly (to
    round-off), and alpha_ta = 2."""
    rng = np.random.default_rng(3)
    t = np.arange(4001) * SAMPLE_DT
    theta = rng.uniform(-3, 3, (16, 1)) + rng.choice([-0.2, 0.2], (16, 1)) * t
    _, rows, summary = _readout(theta)
    assert np.abs(rows.eb).max() < 1e-9 and np.abs(rows.ratio - 1).max() < 1e-9
    np.testing.assert_allclose(rows.tamsd, 0.04 * rows.lag**2, rtol=1e-9)
    assert summary["alpha_ta"][0] == pytest.approx(2.0, abs=1e-9)
    assert summary["eb_window"][0] == pytest.approx(0.0, abs=1e-9)


def test_a_run_stores_the_ergodicity_table(tmp_path):
    text = ('[study]\nname = "ergo"\n[initial]\nfamily = "microcanonical"\nenergy = [1.2]\nstates_per_energy = 2\n'
            'replicas = 6\n[integrate]\ndt = 0.01\nduration = 2000.0\n[observe.msd]\nsegment = 500.0\n'
            '[observe.ergodicity]\nwindow = [10.0, 200.0]\n')
    store = Store(tmp_path / "store")
    path = runner.run(study_mod.parse(study_mod.tomllib.loads(text)), store, progress=False)
    table = store.read_table("ergo", path.name, "ergodicity")
    summary = store.read_table("ergo", path.name, "summary")
    assert set(table.group) == {0, 1} and (table.n == 6).all() and 1000.0 < table.lag.max() <= 2000.0
    assert {"alpha_ta", "eb_window", "ta_ea_ratio_lo"} <= set(summary.columns)
    assert np.isfinite(summary.eb_window).all() and (summary.eb_window_lo <= summary.eb_window).all()


def test_the_increment_histograms_are_the_direct_ones_and_brownian_is_gaussian():
    """The kernel's histograms of theta(k) - theta(k - L) (origins every 2^h points at the lag's level,
    asinh(u / u0) bins) equal numpy's on the same increments (but for increments on a bin edge, which an
    ulp of the f32 log can move to the neighbour: at most 1e-5 of them); for Brownian motion of unit
    steps the increments at L = 40 are Gaussian of variance 40: 68.3% of them within one standard
    deviation (within 1%: the bins' edges are interpolated linearly)."""
    rng = np.random.default_rng(5)
    theta = np.zeros((64, 8001))
    theta[:, 1:] = np.cumsum(rng.standard_normal((64, 8000)), axis=1)
    cfg = ErgodicityConfig(p=8, levels=8, window=(20.0, 200.0), propagator_lags=(5.0, 40.0, 640.0), bins=64,
                           speeds=(1e-3, 5.0))
    readout, _, _ = _readout(theta, cfg)
    groups = Groups(np.zeros(theta.shape[0], int), np.ones(theta.shape[0], bool))
    rows = readout.extra_rows("propagator", groups, slice(None))
    assert sorted(rows.lag.unique()) == [5.0, 40.0, 640.0]
    levels = dict(cfg.grid().lag_table())
    u0, half = 1e-3, np.arcsinh(5.0 / 1e-3)
    for lag in (5, 40, 640):
        spacing = 1 << levels[lag]
        ends = np.arange(lag, 8001)
        ends = ends[ends % spacing == 0]
        inc = (theta[:, ends] - theta[:, ends - lag]).ravel()
        z = (inc / (lag * u0)).astype(np.float32)  # the kernel takes the asinh in f32
        a = np.sign(z) * np.log(np.abs(z) + np.sqrt(z * z + np.float32(1)))
        bins = np.floor((a + half) * (64 / (2 * half))).clip(-1, 64).astype(int) + 1
        direct = np.bincount(bins, minlength=66)
        mine = rows[rows.lag == lag]
        moved = np.abs(mine["count"].to_numpy() - direct[1:-1]).sum() / 2  # an increment on an edge, by an f32 ulp
        assert moved <= max(1, 1e-5 * inc.size) and mine["count"].sum() + mine.n_outside.iloc[0] == inc.size
    at = rows[rows.lag == 40]
    assert propagator.width(at, 0.6827) == pytest.approx(np.sqrt(40.0), rel=0.02)  # one sd holds 68.27%
    assert (at.density * (at.dtheta_hi - at.dtheta_lo)).sum() == pytest.approx(1.0, abs=1e-9)
    gamma, _ = propagator.width_exponent(rows)
    assert gamma == pytest.approx(0.5, abs=0.02)  # the diffusive collapse, t^(1/2)
    assert np.isnan(propagator.side_peak(at)[0])  # a Gaussian has no fronts


NU = 1.5
"""The synthetic Levy walk's tail: P(tau > x) = x^-nu for x >= 1 (Pareto, mean bout nu / (nu - 1) = 3)."""
WALK_LAGS = (10.0, 32.0, 96.0, 320.0, 1024.0)


def renewal_levy_walks(n: int, k: int, stationary: bool, seed: int) -> np.ndarray:
    """n one-speed (v = 1) renewal Levy walks at t = 0..k: bouts of Pareto durations (tail NU) alternating in
    sign, from a renewal at t = 0 (the ordinary start) or, ``stationary``, with the first bout the forward
    recurrence time (density P(tau > x) / <tau>: the equilibrium start)."""
    rng = np.random.default_rng(seed)
    mean = NU / (NU - 1)
    tau = rng.random((n, int(3 * k / mean) + 200)) ** (-1 / NU)
    if stationary:
        tau[:, 0] = np.where(rng.random(n) < 1 / mean, rng.random(n), rng.random(n) ** (-1 / (NU - 1)))
    ends = np.cumsum(tau, axis=1)
    assert (ends[:, -1] > k).all()
    sign = np.where(np.arange(tau.shape[1]) % 2 == 0, 1.0, -1.0) * rng.choice([-1.0, 1.0], (n, 1))
    start = np.cumsum(sign * tau, axis=1) - sign * tau
    t = np.arange(k + 1.0)
    theta = np.empty((n, k + 1))
    for i in range(n):
        j = np.searchsorted(ends[i], t, side="right")
        theta[i] = start[i, j] + sign[i, j] * (t - (ends[i, j] - tau[i, j]))
    return theta


@pytest.fixture(scope="module")
def levy_walks():
    """The ergodicity readout of 1000 walks of T = 10^4 from each start, and the stationary walks'
    propagator rows."""
    cfg = ErgodicityConfig(p=8, levels=10, window=(32.0, 1024.0), propagator_lags=WALK_LAGS, bins=384,
                           ages=(5000.0,))
    groups = Groups(np.zeros(1000, int), np.ones(1000, bool))
    out = {}
    for stationary in (True, False):
        theta = renewal_levy_walks(1000, 10_000, stationary, seed=7)
        readout, rows, _ = _readout(theta, cfg)
        ageing = readout.extra_rows("ageing", groups, slice(None)).set_index("lag")
        lag = 96
        direct = ((theta[:, 5000 + lag] - theta[:, 5000]) ** 2).mean()
        assert ageing.eamsd[lag] == pytest.approx(direct, rel=1e-12) and ageing.age.unique().tolist() == [5000.0]
        assert ageing.index.max() <= 5000
        out[stationary] = rows.set_index("lag"), readout.extra_rows("propagator", groups, slice(None)), ageing
    return out


def test_a_renewal_levy_walk_has_its_known_fronts_and_collapse(levy_walks):
    """The one-speed walk never moves faster than v = 1, so no increment lies past the bin of |u| = 1; that
    bin holds the front, the increments of no renewal in the lag, a share Phi(D) / <tau> = D^-(nu - 1) / nu
    for the stationary walk (within 10% at every lag: measured 1.00-1.07 of it over two seeds; 384 bins,
    3.5% wide in speed, so that the nearly-full bouts that share the front's bin add under 1%); the fronts are side peaks at |u| = 1 at every lag; the median |dtheta| grows like D^(1/nu)
    (the Levy-stable centre) within 0.05 over 32 <= D <= 1024 (measured on the raw increments: 0.681-0.691
    over four seeds, against 1/nu = 0.667: finite-lag corrections; the bins add under 0.01)."""
    _, rows, _ = levy_walks[True]
    for lag, at in rows.groupby("lag"):
        front = ((at.u_lo < 1) & (at.u_hi >= 1)) | ((at.u_lo <= -1) & (at.u_hi > -1))
        assert at["count"][at.u_lo >= 1].sum() == 0 and at["count"][at.u_hi < -1].sum() == 0
        assert at.n_outside.iloc[0] == 0
        speed, _ = propagator.side_peak(at)
        assert at.u_lo[front].iloc[-1] <= speed <= at.u_hi[front].iloc[-1]
        share = at["count"][front].sum() / at["count"].sum()
        assert share / (lag ** -(NU - 1) / NU) == pytest.approx(1.0, abs=0.1), lag
    gamma, widths = propagator.width_exponent(rows, lags=WALK_LAGS[1:])
    assert gamma == pytest.approx(1 / NU, abs=0.05) and widths.size == 4


def test_a_renewal_levy_walk_shows_ultraweak_ergodicity_breaking_from_a_renewal_start(levy_walks):
    """<TAMSD> / EAMSD: 1 from the equilibrium start (time and ensemble averages agree in the mean), and
    1 / (nu - 1) = 2 from a renewal at t = 0 (the ultraweak ergodicity breaking of Godec & Metzler, PRL 110,
    020603 (2013); derived in docs/statistics.md): the EAMSD from a renewal is (nu - 1) times the stationary
    one at t >> <tau>, which the TAMSD of a long run approaches.  Within 15% over 10 <= D <= 96 (1000 walks
    scatter by under 8% from seed to seed; the finite-lag corrections, of relative order D^(nu - 2), by
    5-8% here)."""
    for stationary, expected in ((True, 1.0), (False, 1 / (NU - 1))):
        rows, _, _ = levy_walks[stationary]
        ratio = rows.ratio[(rows.index >= 10) & (rows.index <= 96)]
        assert ratio.mean() == pytest.approx(expected, rel=0.15), stationary
        assert (ratio / expected).between(0.75, 1.3).all(), stationary


def test_a_renewal_levy_walk_ages_and_an_equilibrium_one_does_not(levy_walks):
    """The ensemble MSD from t_a = 5000 (half the run, 1700 mean bouts after the renewal start): from the
    renewal start it has grown to the TAMSD (the walk has relaxed towards equilibrium: TAMSD / EAMSD(t_a)
    within 15% of 1 over 10 <= D <= 96, against 2 from t = 0); from the equilibrium start it is the MSD from
    0 (within 15%: no ageing).  The age left in the renewal walk, (D / t_a)^(nu - 1) ~ 0.1 at D = 96, is
    inside the tolerance."""
    for stationary in (True, False):
        _, _, ageing = levy_walks[stationary]
        short = ageing[(ageing.index >= 10) & (ageing.index <= 96)]
        assert (short.tamsd / short.eamsd).mean() == pytest.approx(1.0, rel=0.15), stationary
    _, _, stationary = levy_walks[True]
    short = stationary[(stationary.index >= 10) & (stationary.index <= 96)]
    assert (short.eamsd / short.eamsd_0).mean() == pytest.approx(1.0, rel=0.15)
