"""The row tables of a run fitted and written as its chunks finish (engine.finishing): the same tables
as the whole run's statistics at the end, in any order of finishing, and writers that leave a table
whole or not at all."""
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from engine import executors, finishing, groups as groups_mod, runner, study as study_mod, tables
from engine.groups import Groups
from engine.observables.moments import Moments, MomentsReadout
from engine.plan import plan
from engine.store import Store, StoreError

HERE = Path(__file__).parent
ROWS_AHEAD = HERE / "studies" / "rows_ahead.toml"
ROW_TABLES = ("ageing", "bouts", "ergodicity", "lyapunov_time", "msd", "propagator")


@pytest.fixture
def small_blocks(monkeypatch):
    """Parts of two groups, so that the study's 12 groups are handed over in several steps."""
    monkeypatch.setattr(finishing, "ROW_BLOCK", 2)
    monkeypatch.setattr(tables, "ROW_BLOCK", 2)


@pytest.fixture
def small_parts(monkeypatch):
    """Summary parts of 4 groups (slices of 2), so that the study's summary goes in three parts."""
    monkeypatch.setattr(groups_mod, "GROUP_BLOCK", 2)
    monkeypatch.setattr(tables, "SUMMARY_PART", 4)
    monkeypatch.setattr(finishing, "SUMMARY_PART", 4)


def without_ergodicity():
    """The study without the ergodicity observable, whose summary needs the whole run."""
    raw = tomllib.loads(ROWS_AHEAD.read_text())
    del raw["observe"]["ergodicity"]
    return study_mod.parse(raw, source=str(ROWS_AHEAD))


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The study run in process: its tables fitted from the whole run at the end (once for the module)."""
    store = Store(tmp_path_factory.mktemp("whole"))
    path = runner.run(study_mod.load(ROWS_AHEAD), store, progress=False)
    return store, path


def read(path: Path, name: str) -> pd.DataFrame:
    return pd.read_parquet(path / f"{name}.parquet")


def test_the_study_exercises_partial_groups(reference):
    """The premise of the tests below: groups straddle chunks, and some groups lose all their
    trajectories (the energy tolerance) while others keep all three."""
    store, path = reference
    summary = read(path, "summary")
    assert len(summary) == 12 and set(summary.n_excluded) == {0, 3}
    st = study_mod.load(ROWS_AHEAD)
    chunks = plan(st, str(ROWS_AHEAD)).chunks
    assert len(chunks) > 4 and any(np.unique(c.trajectories // 3).size > 1 for c in chunks)
    assert store.manifest("rows_ahead", path.name).groups_fitted_ahead is None  # in process: at the end


def test_chunks_finishing_in_any_order_give_the_whole_runs_rows(reference, small_blocks, tmp_path):
    """Chunks handed over last to first: no group is complete until the first chunk arrives, then every
    group's rows go at once; in order, the groups go as each chunk completes them, in whole parts of
    ROW_BLOCK groups.  Either way every row table is the whole run's to the bit."""
    _, ref_path = reference
    st = study_mod.load(ROWS_AHEAD)
    for order in ("reversed", "in order"):
        prep = plan(st, str(ROWS_AHEAD))
        run_key = f"test-finishing-{order}"
        target = st.integrate.n_steps
        states = {s.index: executors.advance_chunk(s, None, 0, target, run_key=run_key)[1] for s in prep.chunks}
        executors.release(run_key)
        out = tmp_path / order.replace(" ", "-")
        out.mkdir()
        ahead = finishing.RowsAhead(prep, runner._run_observers(st), runner._fit_config(st), Store(tmp_path), out)
        chunks = prep.chunks[::-1] if order == "reversed" else prep.chunks
        handed = []
        for spec in chunks:
            ahead.add(spec, states.pop(spec.index))
            handed.append(ahead.handed)
        ahead.close()
        if order == "reversed":
            assert handed[:-1] == [0] * (len(chunks) - 1) and handed[-1] == 12 and ahead.groups_ahead == 0
        else:
            assert handed == sorted(handed) and handed[-1] == 12 and 0 < ahead.groups_ahead < 12
            assert all(h % 2 == 0 for h in handed)  # whole parts of ROW_BLOCK groups until the last
        for name in ROW_TABLES:
            pd.testing.assert_frame_equal(read(out, name), read(ref_path, name), check_exact=True,
                                          obj=f"{order}: {name}")
        assert ahead.fit_s > 0 and ahead.store_s > 0


def test_a_dask_run_fits_rows_and_summary_while_chunks_integrate(small_blocks, small_parts, tmp_path, monkeypatch):
    """On a real local cluster the client fits and writes the rows and the summary's parts of the chunks
    that finished while the workers integrate the rest: the manifest counts the groups handed over before
    the last chunk finished, the summary comes from the parts fitted ahead, and every table is the
    in-process run's."""
    st = without_ergodicity()
    used = []
    parts = finishing.RowsAhead.summary_parts
    monkeypatch.setattr(finishing.RowsAhead, "summary_parts", lambda self, *a: used.append(a) or parts(self, *a))
    whole = runner.run(st, Store(tmp_path / "whole"), progress=False)
    store = Store(tmp_path / "dask")
    path = runner.run(st, store, workers=2, progress=False)
    manifest = store.manifest("rows_ahead", path.name)
    assert manifest.status == "complete" and 0 < manifest.groups_fitted_ahead < 12
    assert manifest.dask_traffic["final"] > 0 and used == [(False,)]  # some group kept no trajectory
    for name in ("summary", "msd", "bouts", "lyapunov_time", "trajectories"):
        pd.testing.assert_frame_equal(read(path, name), read(whole, name), check_exact=True, obj=name)
    assert not (path / "chunks").exists()


def test_a_large_runs_summary_is_fitted_in_parts_as_chunks_finish(small_blocks, small_parts, tmp_path):
    """Without the ergodicity observable (whose summary needs the whole run) and with parts of 4 groups
    (slices of 2), the summary's parts are fitted as their groups come in hand and given at the end in
    the whole run's dtypes: the first two parts hold a group that kept no trajectory, the third none, so
    its boolean flags and integer counts are cast to the floats the whole run has.  Written, they are
    the in-process run's summary to the bit."""
    st = without_ergodicity()
    whole = runner.run(st, Store(tmp_path / "whole"), progress=False)
    prep = plan(st, str(ROWS_AHEAD))
    run_key = "test-finishing-summary"
    states = {s.index: executors.advance_chunk(s, None, 0, st.integrate.n_steps, run_key=run_key)[1]
              for s in prep.chunks}
    executors.release(run_key)
    out = tmp_path / "ahead"
    out.mkdir()
    ahead = finishing.RowsAhead(prep, runner._run_observers(st), runner._fit_config(st), Store(tmp_path), out)
    summarised = []
    for spec in prep.chunks:
        ahead.add(spec, states.pop(spec.index))
        summarised.append(ahead.summarised)
    ahead.close()
    assert summarised[0] == 0 and summarised[-2] >= 4 and summarised[-1] == 12  # parts before the last chunk
    assert ahead.has_summary
    fitted = [job.result()[0] for job in ahead._summaries]
    assert [f.alpha_ci_collapsed.dtype for f in fitted] == [float, float, bool]
    Store(tmp_path).write_table(out, "summary", ahead.summary_parts(all_have_members=False))
    summary = read(out, "summary")
    lost = summary.n_excluded == summary.n_trajectories
    assert lost[:8].any() and not lost[8:].any() and summary.alpha_ci_collapsed.dtype == float
    pd.testing.assert_frame_equal(summary, read(whole, "summary"), check_exact=True)
    for name in ("msd", "bouts", "lyapunov_time"):
        pd.testing.assert_frame_equal(read(out, name), read(whole, name), check_exact=True, obj=name)


def parts(n_parts: int, rows: int = 3, offset: int = 0):
    return [pd.DataFrame({"group": np.arange(rows) + offset + rows * k, "lag": np.full(rows, 1.5)})
            for k in range(n_parts)]


def test_writers_grow_several_tables_at_once(tmp_path):
    writers = finishing.TableWriters(Store(tmp_path), tmp_path)
    msd, bouts = parts(5), parts(4, offset=100)
    for a, b in zip(msd, bouts):
        writers.put("msd", a)
        writers.put("bouts", b)
    writers.put("msd", msd[-1])
    writers.close()
    pd.testing.assert_frame_equal(read(tmp_path, "msd"), pd.concat(msd, ignore_index=True))
    pd.testing.assert_frame_equal(read(tmp_path, "bouts"), pd.concat(bouts, ignore_index=True))
    assert writers.busy > 0


def test_aborted_writers_leave_no_table_and_stop_the_fitting(tmp_path):
    writers = finishing.TableWriters(Store(tmp_path), tmp_path)
    for df in parts(3):
        writers.put("msd", df)
    writers.abort()
    assert not list(tmp_path.iterdir())  # neither the table nor its temporary file
    with pytest.raises(finishing._Aborted):
        writers.put("msd", parts(1)[0])


def test_a_writers_error_reaches_the_fitting(tmp_path):
    """A part the table cannot take (another schema) fails its writer; the next part given, or the close,
    raises that error, and no table is left."""
    writers = finishing.TableWriters(Store(tmp_path), tmp_path)
    writers.put("msd", parts(1)[0])
    writers.put("msd", pd.DataFrame({"other": ["x"]}))
    with pytest.raises(Exception) as raised:
        for df in parts(50):
            writers.put("msd", df)
        writers.close()
    assert not isinstance(raised.value, finishing._Aborted)
    assert not (tmp_path / "msd.parquet").exists()
    unknown = finishing.TableWriters(Store(tmp_path), tmp_path)
    with pytest.raises(StoreError, match="unknown table"):  # at the next part or at the close, as it happens
        for df in parts(50):
            unknown.put("no_such_table", df)
        unknown.close()


def test_msd_se_is_decided_by_the_run_not_by_the_groups_at_hand():
    """The msd table's standard error over replicas is a column of every run with replicas (NaN where a
    group kept fewer than two good trajectories), so that the rows of some of a run's groups have the
    columns the whole run's have: before, it was left out where no group at hand kept two."""
    lags, counts = np.array([1.0, 2.0, 4.0]), np.array([10, 9, 7])
    rng = np.random.default_rng(1)
    readout = MomentsReadout(Moments(lags, np.array([2.0]), rng.random((6, 3, 1)), counts), "segments", (1.0, 4.0),
                             bilinear=False, rows="msd")
    pairs = np.repeat(np.arange(3), 2)  # 3 groups of 2 replicas
    one_good = np.array([True, False] * 3)
    rows = readout.group_rows(Groups(pairs, one_good), slice(None))
    assert "msd_se" in rows and rows.msd_se.isna().all()  # a run with replicas: there, NaN for one good each
    both = readout.group_rows(Groups(pairs, np.ones(6, bool)), slice(None))
    assert both.msd_se.notna().all()
    some = np.array([0, 2, 4])  # one trajectory of each group, as a part of the run would see them
    alone = MomentsReadout(Moments(lags, np.array([2.0]), readout.m.sums[some], counts), "segments", (1.0, 4.0),
                           bilinear=False, rows="msd")
    assert "msd_se" in alone.group_rows(Groups(pairs[some], np.ones(3, bool), replicated=True), slice(None))
    assert "msd_se" not in alone.group_rows(Groups(pairs[some], np.ones(3, bool)), slice(None))  # a run without
