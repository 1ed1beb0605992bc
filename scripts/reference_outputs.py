"""Write (or check) the stored reference outputs of tests/test_reference_outputs.py.

    python scripts/reference_outputs.py write   # after a change that is meant to move the numbers
    python scripts/reference_outputs.py check   # what the test does

Each case runs a small study (or the notebook API) and keeps every table it produces as Parquet under
tests/reference_outputs/<case>/.  A refactoring must leave them bit-identical on the same machine
(same CPU, arch and precision: the kernel is deterministic there, not across instruction sets).
"""
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "tests" / "reference_outputs"
STUDIES = {"tiny": ROOT / "tests" / "studies" / "tiny.toml", "sections": ROOT / "tests" / "studies" / "sections.toml"}
TABLES = ("summary", "trajectories", "msd", "bouts", "series", "poincare")


def study_tables(name: str) -> dict[str, pd.DataFrame]:
    from engine import runner, study
    from engine.store import Store

    with tempfile.TemporaryDirectory() as tmp:
        path = runner.run(study.load(STUDIES[name]), Store(tmp), progress=False)
        return {t: pd.read_parquet(path / f"{t}.parquet") for t in TABLES if (path / f"{t}.parquet").exists()}


def api_tables() -> dict[str, pd.DataFrame]:
    """The notebook path: engine.measure with every replayable observer and sections on."""
    from engine import FitConfig, Parameters, initial, measure, observables as ob

    prm = Parameters()
    q, v, _ = initial.rescale_to_energy(prm, "normal_modes", [[1.3, 1.3, 1.3]] * 2, [[0, np.pi / 8, 0]] * 2,
                                        [0.3, 0.9])
    q, v, group, replica = initial.replicas(prm, q, v, 3, perturbation=1e-8, seed=5)
    cfg = ob.ObserveConfig(msd=ob.MSDConfig(segment=200.0, window=(5.0, 80.0)), bouts=ob.BoutsConfig(),
                           lyapunov=ob.LyapunovConfig(), poincare=ob.PoincareConfig(),
                           series=ob.SeriesConfig(stride=2.0, capacity=32))
    tables = measure(q, v, group=group, replica=replica, dt=0.01, duration=1000.0, observe=cfg,
                     fit=FitConfig(n_boot=20))
    return {t: getattr(tables, t) for t in TABLES if len(getattr(tables, t))}


def compute(case: str) -> dict[str, pd.DataFrame]:
    return api_tables() if case == "api" else study_tables(case)


CASES = ("tiny", "sections", "api")


def main(argv) -> int:
    mode = argv[1] if len(argv) > 1 else "check"
    for case in CASES:
        tables = compute(case)
        folder = REFERENCE / case
        if mode == "write":
            folder.mkdir(parents=True, exist_ok=True)
            for old in folder.glob("*.parquet"):
                old.unlink()
            for t, df in tables.items():
                df.to_parquet(folder / f"{t}.parquet", index=False)
            print(f"{case}: wrote {', '.join(tables)}")
        else:
            for t, df in tables.items():
                pd.testing.assert_frame_equal(df.reset_index(drop=True), pd.read_parquet(folder / f"{t}.parquet"),
                                              check_exact=True)
            assert sorted(tables) == sorted(p.stem for p in folder.glob("*.parquet")), case
            print(f"{case}: identical ({', '.join(tables)})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
