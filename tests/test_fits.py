"""The fits vectorised over groups against a plain per-group loop written from the definitions
(np.polyfit per group, scipy's bounded minimiser for nu at every cutoff of the KS scan, the breakpoint
scan one group at a time), on a
few hundred groups of real accumulators: the same numbers to round-off (nu to the loop's optimiser
tolerance), groups without good trajectories included."""
import numpy as np
import pytest
from scipy import optimize

from engine import analysis, observables as ob, tails
from engine.groups import Groups
from engine.replay import replay
from engine.results import EnsembleResult
from engine.tables import group_tables

DT_S = 0.1
N_GROUPS, REPLICAS = 200, 3


def loop_loglog(t, values):
    good = np.isfinite(values) & (values > 0)
    if good.sum() < 2:
        return np.nan, np.nan
    slope, intercept = np.polyfit(np.log(t[good]), np.log(values[good]), 1)
    return slope, np.exp(intercept) / 2


def loop_fit_msd(lags, sums, counts, window, n_boot, seed):
    """alpha, K on the window, alpha on the shorter and longer windows, D = mean MSD/(2t) where
    |alpha - 1| <= 0.1, and bootstrap percentiles, one group at a time."""
    have = counts > 0
    mask = (lags >= window[0]) & (lags <= window[1]) & have
    t, s, c = lags[mask], sums[:, mask], counts[mask]
    n = s.shape[0]
    alpha, K = loop_loglog(t, s.mean(axis=0) / c)
    out = dict(alpha=alpha, K_alpha=K)
    for name, f in (("alpha_shorter", 0.4), ("alpha_longer", 2.0)):
        m = (lags >= f * window[0]) & (lags <= f * window[1]) & have
        out[name] = loop_loglog(lags[m], sums[:, m].mean(axis=0) / counts[m])[0]
    spread = [out["alpha"], out["alpha_shorter"], out["alpha_longer"]]
    out["alpha_sys"] = (np.nanmax(spread) - np.nanmin(spread)) / 2
    diffusive = abs(alpha - 1) <= 0.1
    out["D"] = np.mean(s.mean(axis=0) / c / (2 * t)) if diffusive else np.nan
    if n >= 2 and n_boot > 0:
        rng = np.random.default_rng(seed)
        boots = []
        for _ in range(n_boot):
            msd = s[rng.integers(0, n, n)].mean(axis=0) / c
            boots.append((*loop_loglog(t, msd), np.mean(msd / (2 * t))))
        boots = np.array(boots)
        out["alpha_lo"], out["alpha_hi"] = np.nanpercentile(boots[:, 0], [2.5, 97.5])
        out["K_alpha_lo"], out["K_alpha_hi"] = np.nanpercentile(boots[:, 1], [2.5, 97.5])
        out["D_lo"], out["D_hi"] = np.nanpercentile(boots[:, 2], [2.5, 97.5]) if diffusive else (np.nan, np.nan)
    return out


def loop_bilinear(q, z, n_breaks=401):
    best = (np.inf, None)
    for qc in np.linspace(q.min(), q.max(), n_breaks):
        b1, b2 = np.minimum(q, qc), np.maximum(q - qc, 0.0)
        coef, *_ = np.linalg.lstsq(np.column_stack([b1, b2]), z, rcond=None)
        rms = np.sqrt(np.mean((b1 * coef[0] + b2 * coef[1] - z) ** 2))
        if rms < best[0] - 1e-12:
            best = (rms, (coef[0], coef[1], qc))
    return best[1]


def loop_nu(edges, counts, first_bin, min_tail=50):
    """nu at the cutoff of least KS distance, scanning every bin from first_bin that leaves min_tail
    bouts above it; scipy's bounded minimiser per cutoff."""
    lo, hi = edges[:-1], edges[1:].copy()
    hi[-1] = np.inf
    best = (np.inf, np.nan)
    for k in range(first_bin, lo.size):
        n, a, b = counts[k:], lo[k:], hi[k:]
        if n.sum() < min_tail or (n > 0).sum() < 2:
            continue
        t0 = a[0]

        def nll(nu):
            p = (a / t0) ** -nu - np.where(np.isinf(b), 0.0, (b / t0) ** -nu)
            return -np.sum(n[n > 0] * np.log(np.maximum(p[n > 0], 1e-300)))

        nu = optimize.minimize_scalar(nll, bounds=(0.05, 10.0), method="bounded", options={"xatol": 1e-10}).x
        observed = 1 - np.cumsum(n) / n.sum()
        ks = np.max(np.abs(observed[:-1] - (b[:-1] / t0) ** -nu))
        if ks < best[0]:
            best = (ks, nu)
    return best[1]


def levy_walks(nus, k: int, rng) -> np.ndarray:
    """One renewal walk at unit speed per tail exponent in ``nus`` (Pareto flights of scale 0.5, signs
    alternating), sampled every DT_S for k samples."""
    t = np.arange(k + 1) * DT_S
    theta = np.empty((len(nus), k + 1))
    for i, nu in enumerate(nus):
        durations = 0.5 * rng.uniform(size=400) ** (-1 / nu)
        ends = np.cumsum(durations)
        signs = np.where(np.arange(durations.size) % 2 == 0, 1.0, -1.0)
        idx = np.searchsorted(ends, t, side="right").clip(max=durations.size - 1)
        start = np.concatenate([[0.0], np.cumsum(signs * durations)[:-1]])
        theta[i] = start[idx] + signs[idx] * (t - (ends - durations)[idx])
    return theta


@pytest.fixture(scope="module")
def accumulators():
    """Replicas of Levy walks with a different tail exponent per group, replayed through the kernel's
    msd, multitau and bouts observers; group 7's trajectories are all flagged, and one of group 3's."""
    nus = 1.2 + 0.6 * (np.arange(N_GROUPS * REPLICAS) // REPLICAS) / N_GROUPS
    theta = levy_walks(nus, 4000, np.random.default_rng(3))
    cfg = ob.ObserveConfig(msd=ob.MSDConfig(segment=100.0, window=(1.0, 40.0)),
                           multitau=ob.MultiTauConfig(p=8, levels=6, moments=(1.0, 2.0)), bouts=ob.BoutsConfig(window=0.5))
    observers, acc, res = replay(cfg, theta, DT_S)
    status = np.zeros(theta.shape[0], np.int32)
    status[7 * REPLICAS: 8 * REPLICAS] = 1
    status[3 * REPLICAS] = 2
    group = np.repeat(np.arange(N_GROUPS), REPLICAS)
    return observers, acc, replayed_result(theta, res, status), group


def replayed_result(theta: np.ndarray, res, status: np.ndarray) -> EnsembleResult:
    """The EnsembleResult of replayed walks (no positions: only theta, the times and the status flags)."""
    n = theta.shape[0]
    return EnsembleResult(q=np.zeros((n, 3, 2)), v=np.zeros((n, 3, 2)), theta=theta[:, -1], energy0=np.zeros(n),
                          energy_error_max=np.zeros(n), angular_momentum_max=np.zeros(n),
                          linear_momentum_max=np.zeros(n), status=status, time=res.time, steps=10 * res.samples,
                          samples=res.samples)


def test_vectorised_tables_equal_a_per_group_loop(accumulators):
    observers, acc, res, group = accumulators
    fit = analysis.FitConfig(n_boot=30, seed=4)
    tables = group_tables(res, acc, observers, group, np.tile(np.arange(REPLICAS), N_GROUPS), np.ones(group.size), fit=fit)
    summary = tables.summary.set_index("group")
    seg = observers.readout("msd", acc, res).m
    bouts = observers.readout("bouts", acc, res)
    window = observers.config.msd.fit_window
    ok = res.status == 0
    assert np.isnan(summary.loc[7, "alpha"]) and summary.loc[7, "n_excluded"] == REPLICAS
    assert summary.loc[3, "n_excluded"] == 1
    checked = 0
    for g in range(N_GROUPS):
        members = (group == g) & ok
        if not members.any():
            continue
        ref = loop_fit_msd(seg.lags, seg.sums[members][:, :, 3], seg.counts, window, fit.n_boot, fit.seed)
        for col, value in ref.items():
            assert summary.loc[g, col] == pytest.approx(value, rel=1e-10, abs=1e-12, nan_ok=True), (g, col)
        mean = seg.sums[members].sum(axis=0) / (seg.counts[:, None] * members.sum())
        mask = (seg.lags >= window[0]) & (seg.lags <= window[1])
        z = np.array([loop_loglog(seg.lags[mask], mean[mask, j])[0] for j in range(len(seg.moments))])
        np.testing.assert_allclose(summary.loc[g, [f"zeta_{q:g}" for q in seg.moments]].to_numpy(float), z, rtol=1e-10)
        rng = np.random.default_rng(fit.seed)  # zeta(q)'s interval: the same resamples as alpha's
        n = int(members.sum())
        boots = [[loop_loglog(seg.lags[mask], (seg.sums[members][pick].sum(axis=0) / (seg.counts[:, None] * n))[mask, j])[0]
                  for j in range(len(seg.moments))] for pick in (rng.integers(0, n, n) for _ in range(fit.n_boot))]
        for end, pct in (("_lo", 2.5), ("_hi", 97.5)):
            np.testing.assert_allclose(summary.loc[g, [f"zeta_{q:g}{end}" for q in seg.moments]].to_numpy(float),
                                       np.nanpercentile(boots, pct, axis=0), rtol=1e-10)
        s1, s2, qc = loop_bilinear(seg.moments, z)
        assert (summary.loc[g, "zeta_slope_low"], summary.loc[g, "zeta_slope_high"], summary.loc[g, "zeta_q_c"]) == \
            pytest.approx((s1, s2, qc), rel=1e-8, abs=1e-10)
        hist = bouts.hist[members].sum(axis=0)
        nu = loop_nu(bouts.edges, hist, bouts.first_bin)
        assert summary.loc[g, "nu"] == pytest.approx(nu, rel=1e-7, nan_ok=True), g
        assert np.isnan(nu) or 0 <= summary.loc[g, "nu_gof_p"] <= 1
        assert summary.loc[g, "n_bouts"] == hist.sum()
        rows = tables.msd[(tables.msd.group == g) & (tables.msd.estimator == "segments")]
        np.testing.assert_allclose(rows.msd.to_numpy(), mean[:, 3], rtol=1e-13)
        per_trajectory = seg.sums[members][:, :, 3] / seg.counts
        np.testing.assert_allclose(rows.msd_se.to_numpy(), per_trajectory.std(axis=0, ddof=1) / np.sqrt(n), rtol=1e-12)
        checked += 1
    assert checked == N_GROUPS - 1
    assert np.isfinite(summary.nu).sum() > N_GROUPS / 2  # the tail fits are exercised, not skipped
    # the msd table interleaves the two estimators group by group, as the loop wrote it
    first = tables.msd.drop_duplicates("group", keep="first")
    assert (first.estimator == "segments").all() and first.group.is_monotonic_increasing


def test_groups_sums_and_blocks():
    group = np.array([5, 2, 5, 2, 9, 5])
    ok = np.array([True, True, False, True, False, True])
    g = Groups(group, ok)
    assert g.ids.tolist() == [2, 5, 9] and g.size.tolist() == [2, 3, 1] and g.n_ok.tolist() == [2, 2, 0]
    values = np.arange(6.0)
    assert g.sum(values).tolist() == [1 + 3, 0 + 5, 0]
    assert np.isnan(g.mean(values)[2]) and g.mean(values)[0] == 2.0
    assert g.mean_all(values).tolist() == [2.0, (0 + 2 + 5) / 3, 4.0]
    (where, members), = list(g.blocks())
    assert where.tolist() == [0, 1] and members.tolist() == [[1, 3], [0, 5]]


def test_a_mean_over_one_trajectory_per_group_is_the_value():
    """mean_all where each group is one trajectory in order (a map's cells) hands back the values
    themselves, equal to the bincount of the general path; a permutation of the same groups, or a group of
    two, takes the general path and is still right."""
    values = np.random.default_rng(3).random(7)
    one_each = Groups(np.arange(7), np.ones(7, bool))
    assert np.shares_memory(one_each.mean_all(values), values)
    np.testing.assert_array_equal(one_each.mean_all(values), np.bincount(np.arange(7), weights=values) / 1)
    permuted = np.array([1, 0, 2, 3, 4, 6, 5])  # the last inverse is 6 = g - 1, yet not in order
    shuffled = Groups(permuted, np.ones(7, bool))
    np.testing.assert_array_equal(shuffled.mean_all(values), values[np.argsort(permuted)])
    assert not np.shares_memory(shuffled.mean_all(values), values)
    pair = Groups(np.array([0, 1, 1, 2, 3, 4, 5]), np.ones(7, bool))
    assert pair.mean_all(values)[1] == (values[1] + values[2]) / 2


def test_the_summary_takes_the_parameters_by_group_without_a_copy(accumulators):
    """The initial-condition parameters join the summary by group id as a left merge would (a column the
    summary has, energy, kept as the summary's; a group missing from them NaN), and where their rows are
    the groups in order the summary's columns are theirs, not copies (a map's 1e6 rows: no second copy),
    until the summary is written to."""
    import pandas as pd

    observers, acc, res, group = accumulators
    replica, energy = np.tile(np.arange(REPLICAS), N_GROUPS), np.linspace(0.1, 0.2, group.size)
    params = pd.DataFrame({"phase_difference": np.linspace(0, 3, N_GROUPS), "energy": np.full(N_GROUPS, 9.0),
                           "branch_changed": np.arange(N_GROUPS) % 2 == 0})
    params.index.name = "group"
    plain = group_tables(res, acc, observers, group, replica, energy).summary
    joined = group_tables(res, acc, observers, group, replica, energy, params).summary
    merged = plain.merge(params.drop(columns=["energy"]), left_on="group", right_index=True, how="left")
    pd.testing.assert_frame_equal(joined, merged)
    from engine.tables import GroupStatistics

    stats = GroupStatistics(res, acc, observers, group, replica, energy, params)
    assert np.shares_memory(stats.summary["phase_difference"].to_numpy(), params["phase_difference"].to_numpy())
    assert stats.summary.index.name is None
    stats.summary.loc[0, "phase_difference"] = 99.0  # a write copies the column: the parameters keep theirs
    assert params["phase_difference"].iloc[0] == 0.0
    partial = params.iloc[1:]  # group 0 has no parameters: NaN there, as the merge gives
    got = group_tables(res, acc, observers, group, replica, energy, partial).summary
    pd.testing.assert_frame_equal(got, plain.merge(partial.drop(columns=["energy"]), left_on="group", right_index=True,
                                                   how="left"))
    assert np.isnan(got["phase_difference"].iloc[0])


def test_nu_of_an_exact_power_law_histogram():
    """Counts proportional to the bin probabilities of nu = 1.4: the MLE returns 1.4 to round-off."""
    edges = 2.0 ** (np.arange(41) / 4)
    p = edges[:-1] ** -1.4 - np.append(edges[1:-1] ** -1.4, 0.0)
    f = tails.fit_nu(edges, 1e6 * p / p.sum(), t_min=1.0)
    assert f.nu == pytest.approx(1.4, abs=1e-10)
    assert 0 < f.nu_err < 0.01


def test_zeta_intervals_cover_brownian_motions_exponents():
    """Brownian motion has S_q(t) = E|B(t)|^q proportional to t^(q/2), so zeta(q) = q/2 exactly.  For 300
    groups of 20 independent paths (10 segments each, sampled exactly at the lags), the 95% bootstrap
    interval of zeta(q) contains q/2 in at least 80% of the groups for every q, and its width shrinks
    with more trajectories.  The percentile bootstrap of a 20-trajectory mean under-covers (its spread
    is the plug-in one, short by sqrt((n - 1) / n), and the tails of |B|^q are skewed): 88-91% measured
    here, so 0.80 is 5 binomial standard errors (0.018 at 300 groups) below what it does."""
    rng = np.random.default_rng(11)
    lags = np.geomspace(1.0, 100.0, 12)
    q = np.array([0.5, 1.0, 2.0, 4.0])
    groups, n, segments = 300, 20, 10
    steps = rng.standard_normal((groups, n, segments, lags.size)) * np.sqrt(np.diff(lags, prepend=0.0))
    path = np.abs(np.cumsum(steps, axis=-1))
    sums = (path[..., None] ** q).sum(axis=2)  # (groups, n, lags, q)
    counts = np.full(lags.size, segments)
    lo, hi = analysis.zeta_intervals(lags, sums, counts, (1.0, 100.0), n_boot=200, seed=2)
    covered = ((lo <= q / 2) & (q / 2 <= hi)).mean(axis=0)
    assert (covered >= 0.80).all(), covered
    lo5, hi5 = analysis.zeta_intervals(lags, sums[:, :5], counts, (1.0, 100.0), n_boot=200, seed=2)
    assert np.median(hi5 - lo5) > 1.5 * np.median(hi - lo)
    one = analysis.zeta_intervals(lags, sums[:, :1], counts, (1.0, 100.0), n_boot=200, seed=2)
    assert np.isnan(one).all()  # one trajectory: nothing to resample


def test_unique_rows_is_numpys_row_unique():
    """engine.groups.unique_rows (hashing) returns what np.unique(axis=0, return_inverse=True) does: the
    same distinct rows in the same order and the same inverse, -0.0 counted as 0.0."""
    from engine.groups import unique_rows

    rng = np.random.default_rng(0)
    base = rng.normal(size=(300, 6)).round(1)  # rounding makes rows share leading columns
    base[::7, 2], base[3::11, 1] = -0.0, 0.0
    base[:, 4] = 0.5  # a constant column (skipped)
    values = base[rng.integers(0, base.shape[0], 20_000)]
    rows, inverse = unique_rows(values)
    expected, expected_inverse = np.unique(values, axis=0, return_inverse=True)
    assert np.array_equal(rows, expected) and np.array_equal(inverse, expected_inverse.reshape(-1))
    assert np.array_equal(rows[inverse], values)
    empty_rows, empty_inverse = unique_rows(np.empty((0, 6)))
    assert empty_rows.shape == (0, 6) and empty_inverse.size == 0
    one_rows, one_inverse = unique_rows(np.full((5, 3), 2.0))  # every column constant: one row
    assert one_rows.tolist() == [[2.0, 2.0, 2.0]] and one_inverse.tolist() == [0] * 5


def _tables_of(msd: "ob.MSDConfig", theta: np.ndarray, group: np.ndarray):
    observers, acc, res = replay(ob.ObserveConfig(msd=msd), theta, DT_S)
    n = theta.shape[0]
    return group_tables(replayed_result(theta, res, np.zeros(n, np.int32)), acc, observers, group, np.zeros(n, int),
                        np.ones(n), fit=analysis.FitConfig(n_boot=20))


def test_what_a_map_asks_of_the_msd_costs_less_and_keeps_alpha():
    """A map's request (moments = [2.0], rows = "msd") on the same walks as every default: alpha, its
    interval, the window systematic, K_alpha and D equal to round-off (the MSD is summed as |x| * |x|
    instead of sqrt(|x|)^4: 1e-12 relative at most), no fractional moments or bilinear fit in the summary,
    msd rows of the MSD and its error only; rows = "none" keeps no msd table; bilinear = false drops
    the two-line fit alone.  The new keys leave a default config's dump (its fingerprint) as it was."""
    theta = levy_walks([1.5] * 24, 3000, np.random.default_rng(8))
    group = np.repeat(np.arange(8), 3)
    base = dict(segment=100.0, window=(1.0, 40.0))
    full = _tables_of(ob.MSDConfig(**base), theta, group)
    lean = _tables_of(ob.MSDConfig(**base, moments=(2.0,), rows="msd"), theta, group)
    for col in ("alpha", "alpha_lo", "alpha_hi", "alpha_sys", "K_alpha", "D", "rms_turn"):
        np.testing.assert_allclose(lean.summary[col], full.summary[col], rtol=1e-12, atol=1e-15, err_msg=col)
    assert "zeta_slope_low" not in lean.summary and "zeta_0.5" not in lean.summary
    assert list(lean.msd.columns) == ["group", "estimator", "lag", "count", "msd", "msd_se"]
    np.testing.assert_allclose(lean.msd.msd, full.msd.msd, rtol=1e-12)
    np.testing.assert_allclose(lean.msd.msd_se, full.msd.msd_se, rtol=1e-9)
    assert "S_0.5" in full.msd and "zeta_slope_low" in full.summary
    none = _tables_of(ob.MSDConfig(**base, rows="none"), theta, group)
    assert len(none.msd) == 0 and np.array_equal(none.summary.alpha, full.summary.alpha)
    straight = _tables_of(ob.MSDConfig(**base, bilinear=False), theta, group)
    assert "zeta_slope_low" not in straight.summary and np.array_equal(straight.summary["zeta_4"], full.summary["zeta_4"])
    assert "rows" not in ob.MSDConfig().model_dump() and "bilinear" not in ob.MSDConfig().model_dump()
    assert ob.MSDConfig(rows="msd").model_dump()["rows"] == "msd"


def test_the_msd_rows_hold_each_column_in_its_own_memory():
    """The msd rows are built without copies (pd.DataFrame(copy=False)); where the MSD is also an S_q row
    (moments = [2.0], rows = "moments") the two columns are equal but separate, so an edit of one leaves
    the other alone."""
    theta = levy_walks([1.5] * 6, 2000, np.random.default_rng(3))
    rows = _tables_of(ob.MSDConfig(segment=100.0, window=(1.0, 40.0), moments=(2.0,)), theta, np.repeat(np.arange(2), 3)).msd
    s2, msd = rows["S_2"].to_numpy(), rows["msd"].to_numpy()
    assert np.array_equal(s2, msd) and not np.shares_memory(s2, msd)
    rows.loc[0, "msd"] = -1.0
    assert rows.loc[0, "S_2"] == s2[0] != -1.0


def test_a_summary_in_parts_is_the_whole_summary_to_the_bit(accumulators, monkeypatch, tmp_path):
    """A large run's summary is fitted part by part of SUMMARY_PART groups (engine.tables): at small blocks
    (slices of 16 groups, parts of 48, the last one short), every column of every part is the whole
    summary's to the bit, the bootstrap intervals and the groups without good trajectories included, with
    the parameters joined as views or reindexed, and the parts written to Parquet read back as the whole."""
    import pandas as pd

    from engine import groups as groups_mod, store as store_mod, tables as tables_mod
    from engine.tables import GroupStatistics

    assert tables_mod.SUMMARY_PART % groups_mod.GROUP_BLOCK == 0 and tables_mod.SUMMARY_PART == store_mod.ROW_GROUP_ROWS
    observers, acc, res, group = accumulators
    replica, energy = np.tile(np.arange(REPLICAS), N_GROUPS), np.linspace(0.1, 0.2, group.size)
    fit = analysis.FitConfig(n_boot=20, seed=9)
    params = pd.DataFrame({"phase_difference": np.linspace(0, 3, N_GROUPS), "branch_changed": np.arange(N_GROUPS) % 3 == 0})
    monkeypatch.setattr(groups_mod, "GROUP_BLOCK", 16)
    for given in (params, params.iloc[5:]):  # the columns themselves; reindexed (NaN for groups 0 .. 4)
        whole = GroupStatistics(res, acc, observers, group, replica, energy, given, fit)
        monkeypatch.setattr(tables_mod, "SUMMARY_PART", 48)
        stats = GroupStatistics(res, acc, observers, group, replica, energy, given, fit)
        parts = list(stats.summary_parts())
        monkeypatch.setattr(tables_mod, "SUMMARY_PART", 1 << 16)
        assert [len(p) for p in parts] == [48, 48, 48, 48, 8]
        assert len(list(whole.summary_parts())) == 1
        pd.testing.assert_frame_equal(pd.concat(parts, ignore_index=True), whole.summary, check_exact=True)
        assert stats.warnings == whole.warnings
    store_mod.atomic_write_parquet(tmp_path / "summary.parquet", iter(parts))
    pd.testing.assert_frame_equal(store_mod.read_parquet(tmp_path / "summary.parquet"), whole.summary, check_exact=True)


def test_a_summary_of_an_observable_that_needs_all_groups_is_computed_whole(monkeypatch):
    """An observable whose summary reads all groups at once (the swim's saturation warning names the
    run's worst group; the rotation rates' spread looks trajectories up by group) keeps the summary whole
    however many groups there are; one that keeps no summary of its own goes in parts."""
    from engine.observables.base import Readout, summary_in_parts
    from engine.observables.bouts import BoutsReadout
    from engine.observables.ergodicity import ErgodicityReadout
    from engine.observables.lyapunov import LyapunovReadout, RunningLyapunovReadout
    from engine.observables.moments import MomentsReadout
    from engine.observables.rotation import RotationReadout
    from engine.observables.swim import SwimReadout

    for kind in (MomentsReadout, BoutsReadout, LyapunovReadout, RunningLyapunovReadout):
        assert summary_in_parts(kind.__new__(kind)), kind
    for kind in (SwimReadout, RotationReadout, ErgodicityReadout):
        assert not summary_in_parts(kind.__new__(kind)), kind

    class RowsOnly(Readout):
        table = "msd"
    assert summary_in_parts(RowsOnly())


def test_zeta_2_of_one_trajectory_groups_is_alphas_fit_to_the_bit(monkeypatch):
    """A map asks for the MSD alone (moments = [2.0]); with one trajectory per group zeta(2) is not
    refitted but taken from alpha's fit of the same mean: the bits analysis.zeta gives.  Where a group
    has replicas, or the window holds lags without data (a segment longer than the run), zeta is fitted
    as before."""
    theta = levy_walks(np.full(300, 1.5), 4000, np.random.default_rng(8))
    fitted, zeta = [], analysis.zeta
    monkeypatch.setattr(analysis, "zeta", lambda *a: fitted.append(1) or zeta(*a))
    for segment, window, lags_without_data in ((100.0, (1.0, 40.0), False), (1000.0, (1.0, 900.0), True)):
        cfg = ob.ObserveConfig(msd=ob.MSDConfig(segment=segment, window=window, moments=(2.0,), rows="msd"))
        observers, acc, res = replay(cfg, theta, DT_S)
        res = replayed_result(theta, res, np.zeros(theta.shape[0], np.int32))
        readout = observers.readout("msd", acc, res)
        assert (readout.m.counts[readout.m.lags <= window[1]] == 0).any() == lags_without_data
        for group, refitted in ((np.arange(300), lags_without_data), (np.r_[np.arange(299), 298], True)):
            groups = Groups(group, np.ones(300, bool))
            fitted.clear()
            got = group_tables(res, acc, observers, group, np.zeros(300, int), np.ones(300)).summary["zeta_2"].to_numpy()
            assert bool(fitted) == refitted, (segment, len(groups))
            expected = zeta(readout.m.lags, readout.means(groups, slice(None)), readout.window)[:, 0]
            assert got.tobytes() == expected.tobytes(), (segment, len(groups))
