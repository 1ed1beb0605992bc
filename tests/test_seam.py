"""The observables seam: numbers unchanged by the refactoring (stored reference outputs), a series and
Poincare sections in one study, a new observable in one module, and an analysis layer without Taichi."""
import ast
import json
import importlib.util
import subprocess
import sys
from pathlib import Path
from typing import ClassVar

import numpy as np
import pandas as pd
import pytest

from engine import Parameters, initial, measure, observables as ob, results, runner, study as study_mod
from engine.results import DIAG_COLUMNS, Checkpoint, RunArrays, Status
from engine.store import Manifest, Store

ROOT = Path(__file__).resolve().parents[1]


def _reference_module():
    spec = importlib.util.spec_from_file_location("reference_outputs", ROOT / "scripts" / "reference_outputs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("case", ["tiny", "sections", "api"])
def test_reference_outputs_are_unchanged(case):
    """Every table of three small runs equals the stored references (tests/reference_outputs, written by
    scripts/reference_outputs.py): bit for bit on the machine type that wrote them, elsewhere as that
    script's docstring states.  A change meant to move the numbers rewrites them and says so in its commit."""
    from engine import machine

    ref = _reference_module()
    how = ref.check(case, ref.compute(case))
    if ref.recorded_signature() == machine.signature():
        assert how == "exact"


def _narrower_simd_environment() -> dict | None:
    """Environment variables that run NumPy one SIMD level narrower than this machine (and OpenBLAS on
    narrower kernels): another machine type on the host side; None where NumPy runs at its baseline."""
    import os

    from engine import machine

    top = machine.numpy_simd()
    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__
    except ImportError:
        from numpy.core._multiarray_umath import __cpu_dispatch__
    if top not in __cpu_dispatch__:
        return None
    blas = {"avx512": "Haswell", "avx2": "Sandybridge"}.get(machine.vector_level())
    return dict(os.environ, NPY_DISABLE_CPU_FEATURES=top, **({"OPENBLAS_CORETYPE": blas} if blas else {}))


def test_reference_outputs_hold_on_a_narrower_simd_width():
    """On a host whose NumPy dispatches one SIMD level lower (and whose OpenBLAS uses narrower kernels):
    the machine signature changes, the trajectories stay the same to the bit (initial states without
    BLAS, engine.fixed_order) and every table agrees with the references within the stated tolerance."""
    env = _narrower_simd_environment()
    if env is None:
        pytest.skip("NumPy runs at its baseline here: there is no narrower SIMD level to emulate")
    code = ("import sys; sys.path.insert(0, 'scripts'); import reference_outputs as r; from engine import machine; "
            "t = r.compute('api'); print(machine.signature(), r.check('api', t), "
            "r.kernel_agrees(t, r.reference('api')))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    signature, how, same_kernel = out.stdout.split()[-3:]
    assert signature != __import__("engine.machine", fromlist=["signature"]).signature()
    assert how in ("tolerance", "exact") and same_kernel == "True"


def test_the_reference_comparison_catches_a_moved_number():
    """The comparisons can fail: a statistic moved by 1e-6 fails the tolerance comparison; one moved by
    ten of its intervals fails the statistical one; an unchanged copy passes both."""
    ref = _reference_module()
    stored = ref.reference("api")
    same = {k: v.copy() for k, v in stored.items()}
    ref.compare_close(same, stored, "api")
    ref.compare_statistics(same, stored, "api")
    nudged = dict(same, summary=same["summary"].assign(alpha=same["summary"].alpha * (1 + 1e-6)))
    with pytest.raises(AssertionError):
        ref.compare_close(nudged, stored, "api")
    ref.compare_statistics(nudged, stored, "api")  # within the intervals
    s = same["summary"]
    moved = dict(same, summary=s.assign(alpha=s.alpha + 10 * (s.alpha_hi - s.alpha_lo + s.alpha_sys)))
    with pytest.raises(AssertionError, match="alpha of groups"):
        ref.compare_statistics(moved, stored, "api")


SERIES_AND_SECTIONS = {
    "study": {"name": "both"},
    "initial": {"family": "normal_modes", "energy": [0.3, 0.9], "replicas": 2, "seed": 4},
    "integrate": {"dt": 0.01, "duration": 300.0, "slice_steps": 10000},
    "observe": {"msd": {"segment": 50.0, "window": [2.0, 20.0]}, "poincare": {},
                "series": {"stride": 1.0, "groups": 2, "capacity": 64}},
    "run": {"chunk_size": 2, "n_boot": 10},
}


def test_series_and_poincare_sections_in_one_study(tmp_path):
    """The trajectories that keep a series (chunk 0) record their crossings too: the poincare table is
    the one of the same study without a series, row for row."""
    both = runner.run(study_mod.parse(SERIES_AND_SECTIONS), Store(tmp_path / "a"), progress=False)
    raw = {k: v for k, v in SERIES_AND_SECTIONS.items()}
    raw["observe"] = {k: v for k, v in SERIES_AND_SECTIONS["observe"].items() if k != "series"}
    alone = runner.run(study_mod.parse(raw), Store(tmp_path / "b"), progress=False)
    pts, ref = pd.read_parquet(both / "poincare.parquet"), pd.read_parquet(alone / "poincare.parquet")
    series = pd.read_parquet(both / "series.parquet")
    assert set(series.trajectory) == {0, 2}  # replica 0 of groups 0 and 1
    assert set(series.trajectory) <= set(pts.trajectory)
    assert len(pts) > 20 * 4  # every trajectory crosses dw3 = 0 every ~3.6 time units
    pd.testing.assert_frame_equal(pts, ref, check_exact=True)


# ----------------------------------------------------------------------------- a new observable, one module

class ThetaMeanConfig(ob.Observable):
    """A test observable: the time average of theta1 over the sample points, per trajectory and group."""

    name: ClassVar[str] = "theta_mean_test"

    def build(self, sample_dt, params):
        return _theta_sum_kernel()

    def readout(self, kernel, acc, result, sample_dt):
        return ThetaMeanReadout(acc[:, kernel.offset] / result.samples)


class ThetaMeanReadout(ob.Readout):
    def __init__(self, mean):
        self.mean = mean

    def trajectory_columns(self):
        return {"theta_mean": self.mean}

    def group_summary(self, groups, fit, summary):
        return {"theta_mean": groups.mean(self.mean)}


def _theta_sum_kernel():
    import taichi as ti

    from engine.kernels.observers import Observer

    @ti.data_oriented
    class ThetaSum(Observer):
        n_columns = 1
        key = ("theta_sum_test",)

        def initial_columns(self, start):
            return {}

        @ti.func
        def sample(self, acc: ti.template(), it, k, th: ti.template(), q: ti.template()):
            for l in range(self.lanes):
                acc[it, self.offset, l] += th[l]

    return ThetaSum()


def test_a_new_observable_is_one_module():
    """Registered by subclassing: columns laid out after the built-in observables, inlined in the kernel,
    read back into the trajectories and summary tables -- and equal to the mean of the strobed series."""
    assert ob.REGISTRY["theta_mean_test"] is ThetaMeanConfig
    prm = Parameters()
    q, v, _ = initial.rescale_to_energy(prm, "normal_modes", [[1.3, 1.3, 1.3]], [[0, np.pi / 8, 0]], [0.5])
    q, v, group, replica = initial.replicas(prm, q, v, 3)
    cfg = ob.ObserveConfig(msd=ob.MSDConfig(segment=20.0, window=(1.0, 5.0)), bouts=ob.BoutsConfig(),
                           series=ob.SeriesConfig(stride=0.1, capacity=512), theta_mean_test=ThetaMeanConfig())
    tables = measure(q, v, group=group, replica=replica, dt=0.01, duration=100.0, observe=cfg)
    expected = tables.series.groupby("trajectory").theta.mean().to_numpy()
    np.testing.assert_allclose(tables.trajectories.theta_mean, expected, rtol=1e-12, atol=1e-12)
    assert tables.summary.theta_mean[0] == pytest.approx(expected.mean(), rel=1e-12, abs=1e-12)
    assert {"alpha", "nu"} <= set(tables.summary.columns)  # the others still read their own columns


def test_unknown_or_mistyped_observables_are_refused():
    with pytest.raises(ValueError, match="unknown observable"):
        ob.ObserveConfig(msdd=ob.MSDConfig())
    with pytest.raises(TypeError, match="MSDConfig"):
        ob.ObserveConfig(msd=ob.BoutsConfig())


# ----------------------------------------------------------------------------- layering

DEVICE_SIDE = {"kernels", "ensemble", "sphere_ensemble", "backend", "runner", "executors", "api", "replay", "cli", "calibration", "service"}
"""engine's modules that drive Taichi (or import those that do); every other file of engine/, and every
file of reproduction/ and dashboard/, is the analysis layer."""


def _analysis_files() -> list[Path]:
    engine = [p for p in sorted((ROOT / "engine").rglob("*.py"))
              if p.relative_to(ROOT / "engine").parts[0].removesuffix(".py") not in DEVICE_SIDE]
    return engine + sorted((ROOT / "reproduction").rglob("*.py")) + sorted((ROOT / "dashboard").rglob("*.py"))


def _module(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def test_the_analysis_layer_does_not_load_taichi():
    """Importing every module of the analysis layer (the files of the tree, dashboard pages aside: Dash
    registers those itself), reading a study and writing the replay of one of its trajectories (what the
    group page's "replay this orbit" does in the dashboard's process) load no Taichi."""
    modules = [_module(p) for p in _analysis_files() if "pages" not in p.parts]
    code = ("import sys\n" + "".join(f"import {m}\n" for m in modules) +
            "from engine import study\nstudy.load('tests/studies/tiny.toml').observe_config()\n"
            "from engine import orbit_replay\nraw = study.tomllib.loads(open('tests/studies/tiny.toml').read())\n"
            "raw['observe']['lyapunov'] = {}\norbit_replay.replay_study(raw, 1, 1, 'tiny/x')\n"
            "print('taichi' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"
    assert len(modules) > 40 and "engine.tails" in modules and "reproduction.claims.levy" in modules


def _imports(path: Path, module_level_only: bool = False):
    """(importing module, imported name) of a file, absolute names (relative imports resolved)."""
    tree = ast.parse(path.read_text())
    package = _module(path).split(".") if path.name == "__init__.py" else _module(path).split(".")[:-1]
    nodes = tree.body if module_level_only else ast.walk(tree)
    for node in nodes:
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            yield ".".join(base + ([node.module] if node.module else []))


def test_analysis_never_imports_kernels_at_module_level():
    """The rule of docs/architecture.md: fits, tables, claims, store and dashboard import neither
    Taichi nor the kernels nor the device-side modules at module level (an observable's build() imports
    its kernel part lazily, when a run needs it)."""
    for path in _analysis_files():
        for name in _imports(path, module_level_only=True):
            parts = name.split(".")
            assert parts[0] != "taichi" and not (parts[0] == "engine" and len(parts) > 1 and parts[1] in DEVICE_SIDE), \
                (path, name)


def test_the_dashboard_never_imports_the_report_and_the_report_only_the_dashboards_figures():
    """The dashboard and the report read runs; the dashboard never imports reproduction (anywhere in a
    file), and the report draws with the dashboard's pure figure functions only (never its app, pages,
    state or data layer)."""
    for path in sorted((ROOT / "dashboard").rglob("*.py")):
        assert not [n for n in _imports(path) if n.split(".")[0] == "reproduction"], path
    for path in sorted((ROOT / "reproduction").rglob("*.py")):
        used = {n for n in _imports(path) if n.split(".")[0] == "dashboard"}
        assert used <= {"dashboard", "dashboard.figures"}, (path, used)
        if "dashboard" in used:  # `from dashboard import figures`
            tree = ast.parse(path.read_text())
            names = {a.name for node in ast.walk(tree) if isinstance(node, ast.ImportFrom) and node.module == "dashboard"
                     for a in node.names}
            assert names <= {"figures"}, (path, names)


# ----------------------------------------------------------------------------- results and store types

def test_status_flags_match_the_kernel_bits_and_carry_messages():
    from engine.kernels.advance import UNDERSAMPLED
    from engine.kernels.diagnostics import NON_FINITE

    assert (Status.NON_FINITE, Status.UNDERSAMPLED) == (NON_FINITE, UNDERSAMPLED)
    assert "NaN" in Status.describe(1) and "sample_stride" in Status.describe(2)
    assert "NaN" in Status.describe(3) and "sample_stride" in Status.describe(3)


def test_checkpoint_round_trip(tmp_path, monkeypatch):
    rng = np.random.default_rng(0)
    ck = Checkpoint(state=rng.random((2, 12, 16)).astype(np.float32), theta=rng.random((2, 16)),
                    diag=rng.random((2, len(DIAG_COLUMNS), 16)), status=np.zeros((2, 16), np.int32),
                    acc=rng.random((2, 5, 16)),
                    samples=123, drained={"series": rng.random((20, 7, 7)), "poincare": rng.random((4, 8))},
                    dropped={"poincare": 2})
    path = tmp_path / "c.npz"
    with open(path, "wb") as f:
        ck.write(f)
    back = Checkpoint.load(path)
    for name in Checkpoint.DEVICE:
        np.testing.assert_array_equal(getattr(back, name), getattr(ck, name))
        assert getattr(back, name).dtype == getattr(ck, name).dtype
    for name in ("series", "poincare"):
        np.testing.assert_array_equal(back.drained[name], ck.drained[name])
    assert (back.samples, back.dropped) == (123, {"poincare": 2})
    run = RunArrays(40, 3)
    members = np.arange(20) * 2  # the chunk holds the run's even trajectories
    run.add(members, back, columns=np.array([4, 0, 1]))
    assert run.state.shape == (40, 12) and run.acc.shape == (40, 3)
    np.testing.assert_array_equal(run.state[34], ck.state[1, :, 1])  # chunk trajectory 17 = iteration 1, lane 1
    np.testing.assert_array_equal(run.acc[34], ck.acc[1, [4, 0, 1], 1])
    assert not run.state[35].any()
    for block_bytes in (1 << 26, 1):  # consecutive trajectories (copied as a slice), in one block and one iteration at a time
        monkeypatch.setattr(results, "COPY_BLOCK_BYTES", block_bytes)
        again = RunArrays(40, 3)
        again.add(np.arange(20) + 5, back, columns=np.array([4, 0, 1]))
        np.testing.assert_array_equal(again.state[5:25], run.state[members])
        np.testing.assert_array_equal(again.acc[5:25], run.acc[members])
        np.testing.assert_array_equal(again.status[5:25], run.status[members])
        assert not again.state[:5].any() and not again.state[25:].any()
    old = dict(np.load(path))
    old["diag"] = old["diag"][:, :4]  # a checkpoint of the version before L0 and P0
    np.savez(tmp_path / "old.npz", **old)
    with pytest.raises(ValueError, match="earlier version"):
        Checkpoint.load(tmp_path / "old.npz")


def test_manifest_keeps_unknown_keys_and_the_catalogue_marks_unreadable_ones(tmp_path):
    store = Store(tmp_path)
    run_id, path = store.new_run("x")
    m = Manifest(study_name="x", run_id=run_id, status="complete", future_field=3)
    store.write_manifest(path, m)
    back = store.manifest("x", run_id)
    assert back.status == "complete" and back.model_extra == {"future_field": 3} and back.ref == f"x/{run_id}"
    _, other = store.new_run("y")
    (other / "manifest.json").write_text("[1, 2]")
    cat = store.catalogue().set_index("study")
    assert cat.loc["x", "status"] == "complete" and cat.loc["y", "status"] == "damaged"
    assert "not a JSON object" in cat.loc["y", "error"]


def test_slicing_does_not_change_any_table(tmp_path):
    """Slices of 1000, 3000 steps and the automatic (wall-time) slicing give bit-identical tables,
    diagnostics included: launches end at whole multiples of the buffers' limits and of the diagnostics
    interval, wherever a slice starts (a series chunk and Poincare crossings exercise both limits)."""
    raw = json.loads(json.dumps(SERIES_AND_SECTIONS))
    raw["observe"]["lyapunov"] = {}
    tables = []
    for i, slice_steps in enumerate((1000, 3000, None)):
        raw["integrate"].pop("slice_steps", None)
        if slice_steps:
            raw["integrate"]["slice_steps"] = slice_steps
        path = runner.run(study_mod.parse(raw), Store(tmp_path / str(i)), progress=False)
        tables.append({t: pd.read_parquet(path / f"{t}.parquet") for t in ("summary", "trajectories", "msd", "series",
                                                                             "poincare")})
    for other in tables[1:]:
        for name, df in other.items():
            pd.testing.assert_frame_equal(df, tables[0][name], check_exact=True, obj=name)


def test_launch_boundaries_do_not_depend_on_how_advance_is_called():
    """The series buffer splits launches; the splits fall at whole multiples of its limit whatever the
    call sizes, so calls of 50 or 150 samples (multiples of diag_every = 50) check the diagnostics at
    the same sample points and give the same maxima, bit for bit."""
    from engine import Ensemble

    prm = Parameters()
    q, v, _, _ = initial.energy_shell(prm, 0.9, 32, seed=8)
    cfg = ob.ObserveConfig(msd=None, series=ob.SeriesConfig(stride=0.1, capacity=16))
    out = []
    for call in (50, 150):
        ens = Ensemble(prm, q, v, dt=0.01, observe=cfg, diag_every=50)
        for _ in range(900 // call):
            ens.advance(call * ens.sample_stride)
        out.append(ens.result())
    for name in ("energy_error_max", "angular_momentum_max", "theta", "q"):
        np.testing.assert_array_equal(getattr(out[0], name), getattr(out[1], name), err_msg=name)
