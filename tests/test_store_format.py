"""The Parquet files of the store (engine.store.atomic_write_parquet): row groups of at most
ROW_GROUP_ROWS rows, dictionary encoding only where values repeat, the other floats byte-stream split,
statistics on the key columns only, and the data read back unchanged."""
import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from engine.store import ROW_GROUP_ROWS, atomic_write_parquet, dictionary_columns


def test_dictionary_only_on_columns_that_repeat(tmp_path):
    """An msd-like table in parts: the estimator (categorical), the lag (33 values) and the count are
    dictionary-encoded; the group ids (a few thousand per row group) and the msd floats (all distinct)
    are not, which is what makes the write fast (benchmarks/RESULTS.md); every value reads back."""
    rng = np.random.default_rng(1)
    n = 5000 * 33
    df = pd.DataFrame({"group": np.repeat(np.arange(5000), 33), "estimator": pd.Categorical(["segment"] * n),
                       "lag": np.tile(np.arange(1.0, 34.0), 5000), "count": np.tile(np.arange(33, 0, -1), 5000),
                       "msd": rng.random(n)})
    parts = [df.iloc[i:i + ROW_GROUP_ROWS] for i in range(0, n, ROW_GROUP_ROWS)]
    assert dictionary_columns(parts[0]) == ["estimator", "lag", "count"]
    atomic_write_parquet(tmp_path / "msd.parquet", parts)
    meta = pq.ParquetFile(tmp_path / "msd.parquet").metadata
    assert meta.num_row_groups == len(parts)
    encodings = {meta.schema.column(i).name: meta.row_group(0).column(i).encodings for i in range(meta.num_columns)}
    assert all("RLE_DICTIONARY" in encodings[c] for c in ("estimator", "lag", "count"))
    assert all("RLE_DICTIONARY" not in encodings[c] for c in ("group", "msd"))
    assert "BYTE_STREAM_SPLIT" in encodings["msd"]  # the float column, its bytes split by position
    stats = {meta.schema.column(i).name: meta.row_group(1).column(i).is_stats_set for i in range(meta.num_columns)}
    assert stats == {"group": True, "estimator": False, "lag": False, "count": False, "msd": False}
    one = pq.read_table(tmp_path / "msd.parquet", filters=[("group", "==", 4000)])  # what the dashboard reads
    assert one.num_rows == 33 and set(one.column("group").to_pylist()) == {4000}
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "msd.parquet"), df)


def test_the_dictionary_is_chosen_on_the_first_row_group():
    """The distinct values are counted in the first row group only (a dictionary is kept per row group,
    and counting a whole million-row part cost more than the write): a column that repeats there gets
    one whatever follows, and a column distinct there does not, whatever follows."""
    n = 4 * ROW_GROUP_ROWS
    first, rest = np.arange(ROW_GROUP_ROWS, dtype=float), np.arange(n - ROW_GROUP_ROWS, dtype=float)
    df = pd.DataFrame({"repeats_first": np.concatenate([np.zeros(ROW_GROUP_ROWS), rest]),
                       "distinct_first": np.concatenate([first, np.zeros(n - ROW_GROUP_ROWS)])})
    assert df["repeats_first"].nunique() > 0.01 * n and df["distinct_first"].nunique() > 0.01 * n
    assert dictionary_columns(df) == ["repeats_first"]


def test_the_ends_of_a_table_are_read_from_their_row_groups(tmp_path):
    """read_parquet_ends gives the first and last rows with their row numbers, reading only the row groups
    that hold them, also where the last row group is shorter than the rows asked for; a short table comes
    whole; an empty one empty; the row count is the table's."""
    from engine.store import read_parquet_ends

    n = 3 * ROW_GROUP_ROWS + 3  # the last row group holds 3 rows: the tail needs the one before it too
    df = pd.DataFrame({"group": np.arange(n), "alpha": np.linspace(0, 1, n), "other": np.ones(n)})
    atomic_write_parquet(tmp_path / "t.parquet", df)
    ends, rows = read_parquet_ends(tmp_path / "t.parquet", ["group", "alpha"], rows=5)
    assert rows == n and list(ends.columns) == ["group", "alpha"]
    expected = pd.concat([df.iloc[:5], df.iloc[-5:]])[["group", "alpha"]]
    pd.testing.assert_frame_equal(ends, expected, check_index_type=False)
    small = df.iloc[:7]
    atomic_write_parquet(tmp_path / "s.parquet", small)
    got, rows = read_parquet_ends(tmp_path / "s.parquet", rows=5)
    assert rows == 7
    pd.testing.assert_frame_equal(got, small, check_index_type=False)
    atomic_write_parquet(tmp_path / "e.parquet", df.iloc[:0])
    got, rows = read_parquet_ends(tmp_path / "e.parquet", rows=5)
    assert rows == 0 and got.empty and list(got.columns) == list(df.columns)
