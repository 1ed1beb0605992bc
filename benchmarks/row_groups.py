"""Row-group size of the store's Parquet tables against the dashboard's reads of one group.

``python -m benchmarks.row_groups``: a trajectories-like table of 10^6 rows (group, replica and eight
float columns), written with zstd as one row group per million rows and as row groups of
engine.store.ROW_GROUP_ROWS rows, then read as the group page reads it (engine.store.read_parquet
with a filter on ``group``: only row groups whose statistics can hold the group are decoded) and as
the map pages read it (two whole columns).  Best of 5 reads each, in one run.
"""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from engine.store import ROW_GROUP_ROWS, read_parquet


def best(fn, repeat=5) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main(n: int = 1_000_000) -> None:
    rng = np.random.default_rng(0)
    df = pd.DataFrame({"group": np.arange(n, dtype=np.int64), "replica": np.zeros(n, np.int64),
                       **{f"x{i}": rng.normal(size=n) for i in range(8)}})
    table = pa.Table.from_pandas(df, preserve_index=False)
    with tempfile.TemporaryDirectory() as tmp:
        for rows in (n, ROW_GROUP_ROWS):
            path = Path(tmp) / f"t{rows}" / "run" / "trajectories.parquet"
            path.parent.mkdir(parents=True)
            pq.write_table(table, path, compression="zstd", row_group_size=rows)
            one = best(lambda: read_parquet(path, filters=[("group", "==", n // 2)]))
            columns = best(lambda: read_parquet(path, columns=["group", "x0"]))
            print(f"row groups of {rows:>8} rows: {path.stat().st_size / 1e6:6.1f} MB, one group {one * 1e3:6.1f} ms, "
                  f"two whole columns {columns * 1e3:6.1f} ms")


if __name__ == "__main__":
    main()
