"""Write (or check) the stored reference outputs of tests/test_seam.py.

    python scripts/reference_outputs.py write   # after a change that is meant to move the numbers
    python scripts/reference_outputs.py check   # what the test does

Each case runs a small study (or the notebook API) and keeps every table it produces as Parquet under
tests/reference_outputs/<case>/, and ``machine.json`` the machine type that wrote them
(engine.machine.signature).  A refactoring must leave them:

* **bit-identical on the same machine type** (same architecture, vector level and NumPy SIMD target);
* elsewhere **equal to** :data:`RTOL` relative (:data:`P_ATOL` for p-values): the initial states are
  built without BLAS (engine.fixed_order) and the kernel rounds alike on x86-64 with AVX2 and AVX-512,
  so the trajectories are the same to the bit, and only the host's SIMD paths (NumPy's reductions,
  arctan2, exp; OpenBLAS in the bootstrap) move the last bits of the statistics: at most 3e-13
  relative, measured on an Intel Xeon (AVX-512) against an emulated AVX2 host (NumPy dispatch limited
  to X86_V3, OpenBLAS's Haswell kernels), and 3e-8 relative in the p-values computed from them;
* on a machine whose kernel rounds differently (its trajectories part by round-off, which the chaos
  amplifies to O(1) over these runs), **statistically equal**: the same groups, trajectories and
  initial energies to RTOL, and every alpha, K_alpha, D and nu within the sum of the two 95% intervals
  widened by their window systematics (:func:`compare_statistics`).
"""
from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
REFERENCE = ROOT / "tests" / "reference_outputs"
MACHINE_FILE = REFERENCE / "machine.json"
STUDIES = {"tiny": ROOT / "tests" / "studies" / "tiny.toml", "sections": ROOT / "tests" / "studies" / "sections.toml"}
TABLES = ("summary", "trajectories", "msd", "bouts", "series", "poincare")
CASES = ("tiny", "sections", "api")

RTOL = 1e-9
"""Relative tolerance across machine types: 3000x the largest round-off difference measured (3e-13)."""
ATOL = 1e-12
"""Absolute floor, for values that are themselves round-off: the drift maxima |L - L0| and |P - P0|
(1e-15 and below; their threshold is 1e-4) and angles near zero."""
P_ATOL = 1e-6
"""p-values (columns ending ``_p``) are erfc of a ratio of nearly cancelling sums: 3e-8 measured."""
STATISTICS = ("alpha", "K_alpha", "D", "nu")
"""Summary statistics with 95% intervals (``_lo``, ``_hi``), compared statistically where the kernel differs."""
HOST_COLUMNS = ("group", "energy", "energy_target", "replica", "n_trajectories")
"""Columns fixed before the kernel runs (initial conditions), compared to RTOL wherever the run was made."""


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
    tables = api_tables() if case == "api" else study_tables(case)
    return {name: df.reset_index(drop=True) for name, df in tables.items()}


def reference(case: str) -> dict[str, pd.DataFrame]:
    return {p.stem: pd.read_parquet(p) for p in sorted((REFERENCE / case).glob("*.parquet"))}


def recorded_signature() -> str | None:
    """The machine type the stored references were written on (None: not recorded)."""
    try:
        return json.loads(MACHINE_FILE.read_text())["signature"]
    except (OSError, ValueError, KeyError):
        return None


def _p_columns(df: pd.DataFrame) -> list[str]:
    return [c for c in df.columns if c.endswith("_p")]


def compare_close(tables: dict, ref: dict, case: str) -> None:
    """Every table equal to RTOL (ATOL), p-values to P_ATOL; AssertionError naming the first difference."""
    assert sorted(tables) == sorted(ref), f"{case}: tables {sorted(tables)} against {sorted(ref)}"
    for name, df in tables.items():
        p = _p_columns(df)
        pd.testing.assert_frame_equal(df.drop(columns=p), ref[name].drop(columns=p, errors="ignore"), check_exact=False,
                                      rtol=RTOL, atol=ATOL, obj=f"{case}/{name}")
        if p:
            pd.testing.assert_frame_equal(df[p], ref[name][p], check_exact=False, rtol=0, atol=P_ATOL,
                                          obj=f"{case}/{name} p-values")


def kernel_agrees(tables: dict, ref: dict) -> bool:
    """Whether the trajectories are the reference's (final theta1 to RTOL): the kernel rounds alike."""
    a, b = tables["trajectories"].theta_final.to_numpy(), ref["trajectories"].theta_final.to_numpy()
    return a.shape == b.shape and bool(np.allclose(a, b, rtol=RTOL, atol=ATOL))


def compare_statistics(tables: dict, ref: dict, case: str) -> None:
    """Where the kernel rounds differently: the same tables, groups and trajectories, the initial
    conditions to RTOL, and each statistic with an interval within the two intervals' sum (the 95%
    half-widths, widened by the window systematic where there is one)."""
    assert sorted(tables) == sorted(ref), f"{case}: tables {sorted(tables)} against {sorted(ref)}"
    for name in ("summary", "trajectories"):
        a, b = tables[name], ref[name]
        assert list(a.columns) == list(b.columns) and len(a) == len(b), f"{case}/{name}: columns or rows differ"
        host = [c for c in HOST_COLUMNS if c in a]
        pd.testing.assert_frame_equal(a[host], b[host], check_exact=False, rtol=RTOL, atol=ATOL, obj=f"{case}/{name}")
    a, b = tables["summary"], ref["summary"]
    for stat in (s for s in STATISTICS if f"{s}_lo" in a):
        sys_a = a.get(f"{stat}_sys", 0.0) if stat == "alpha" else 0.0
        sys_b = b.get(f"{stat}_sys", 0.0) if stat == "alpha" else 0.0
        width = (a[f"{stat}_hi"] - a[f"{stat}_lo"]) / 2 + (b[f"{stat}_hi"] - b[f"{stat}_lo"]) / 2 + sys_a + sys_b
        gap = (a[stat] - b[stat]).abs()
        bad = gap > width
        assert not bad.any(), (f"{case}/summary: {stat} of groups {list(a.group[bad])} differs by "
                               f"{list(gap[bad].round(4))}, beyond the intervals {list(width[bad].round(4))}")


def check(case: str, tables: dict) -> str:
    """Compare a case's tables with the stored references as the machine type allows; returns how
    ("exact", "tolerance" or "statistical")."""
    from engine import machine

    ref = reference(case)
    if recorded_signature() == machine.signature():
        assert sorted(tables) == sorted(ref), f"{case}: tables {sorted(tables)} against {sorted(ref)}"
        for name, df in tables.items():
            pd.testing.assert_frame_equal(df, ref[name], check_exact=True, obj=f"{case}/{name}")
        return "exact"
    if kernel_agrees(tables, ref):
        compare_close(tables, ref, case)
        return "tolerance"
    compare_statistics(tables, ref, case)
    return "statistical"


def write(case: str, tables: dict) -> None:
    from engine import machine

    folder = REFERENCE / case
    folder.mkdir(parents=True, exist_ok=True)
    for old in folder.glob("*.parquet"):
        old.unlink()
    for t, df in tables.items():
        df.to_parquet(folder / f"{t}.parquet", index=False)
    MACHINE_FILE.write_text(json.dumps({"signature": machine.signature(), "cpu": machine.description()}, indent=2) + "\n")


def main(argv) -> int:
    from engine import machine

    mode = argv[1] if len(argv) > 1 else "check"
    if mode not in ("write", "check"):
        print("usage: python scripts/reference_outputs.py [write|check]", file=sys.stderr)
        return 2
    print(f"this machine: {machine.signature()} ({machine.description()}); references: {recorded_signature()}")
    for case in CASES:
        tables = compute(case)
        if mode == "write":
            write(case, tables)
            print(f"{case}: wrote {', '.join(tables)}")
        else:
            print(f"{case}: equal ({check(case, tables)}: {', '.join(tables)})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
