"""The edges a hostile tester found: commands that gave tracebacks, short runs lost to their fits, store
edges (runs without a manifest or under another name, control characters, temporary files, the lock),
and strings from the store in the report's HTML."""
import json
import os
import platform
import resource
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from engine import Parameters, initial, measure, observables as ob, runner, study as study_mod
from engine.errors import StoreError, StudyError
from engine.store import RunLock, Store

HERE = Path(__file__).parent
TINY = HERE / "studies" / "tiny.toml"
THREEBODY = [sys.executable, "-m", "engine.cli"]


def one_line(*args, expect: str, **kw) -> str:
    """Run ``threebody ARGS``: it must fail with exit 2 and one stderr line (Taichi's banner aside)
    containing ``expect``."""
    out = subprocess.run(THREEBODY + list(args), capture_output=True, text=True, timeout=300, **kw)
    lines = [ln for ln in out.stderr.splitlines() if ln.strip() and not ln.startswith("[Taichi]")]
    assert out.returncode == 2 and len(lines) == 1 and "Traceback" not in out.stderr, out.stderr
    assert expect in lines[0], lines[0]
    return lines[0]


def test_commands_that_gave_tracebacks_fail_in_one_line(tmp_path):
    one_line("run", "/dev/zero", "--store", str(tmp_path / "s"), expect="not a regular file")  # read forever before
    one_line("bench", "--sizes", "2000000000", expect="sizes must lie in")
    one_line("bench", "--end-to-end", "--keep", "/etc/passwd", "--sizes", "1000", expect="not a directory")
    one_line("dashboard", "--host", "999.1.1.1", "--store", str(tmp_path), expect="cannot listen on 999.1.1.1")
    one_line("list", "--store", "", expect="the store path is empty")
    one_line("list", "--store", str(tmp_path / "nonexistent"), expect="no store at")
    limit = lambda: resource.setrlimit(resource.RLIMIT_AS, (1500 << 20, 1500 << 20))  # noqa: E731 (ulimit -v)
    # 1.5 GB: Python with NumPy, pandas and Taichi loaded takes 0.7 GB, Taichi's memory pool asks for 1 GB more;
    # one malloc arena and one BLAS thread, so that the threads' own reservations do not decide it
    quiet = dict(os.environ, MALLOC_ARENA_MAX="1", OPENBLAS_NUM_THREADS="1")
    one_line("run", str(TINY), "--store", str(tmp_path / "s"), "--quiet", expect="Taichi could not start",
             preexec_fn=limit, env=quiet)


def test_show_to_a_full_device_names_the_file_not_the_store(tmp_path):
    store = Store(tmp_path / "s")
    runner.run(study_mod.load(TINY, ["integrate.duration=200.0", "observe.msd.segment=50.0"]), store, progress=False)
    for extra in ([], ["--format", "csv"]):
        one_line("show", "tiny", "--store", str(store.root), "--out", "/dev/full", *extra,
                 expect="--out /dev/full: No space left on device")


def test_a_study_with_a_byte_order_mark_is_read(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes("\ufeff".encode() + TINY.read_bytes())
    assert study_mod.load(path).study.name == "tiny"


SHORT = {"study": {"name": "short"}, "initial": {"energy": [0.5], "replicas": 2}, "integrate": {"duration": 1000.0}}


@pytest.mark.parametrize("change, expect", [
    ({}, "msd.segment = 5000 is longer than the run"),  # default observers: a segment of 5000
    ({"integrate": {"duration": 50.0}, "observe": {"msd": {"segment": 100.0}}}, "segment = 100 is longer"),
    ({"observe": {"msd": {"segment": 1000.0, "window": [400.0, 420.0]}}}, "holds 0 of this run's lags"),
    ({"integrate": {"duration": 1e18}}, "32-bit counters"),
    ({"observe": {"msd": {"segment": 500.0}, "bouts": {"window": 400.0}}}, "fewer than three smoothing blocks"),
    ({"observe": {"msd": {"segment": 500.0}, "lyapunov": {"renorm": 2000.0}}}, "lyapunov.renorm = 2000"),
    ({"observe": {"msd": {"segment": 500.0}, "multitau": {"window": [2000.0, 3000.0]}}}, None),  # not fitted: fine
])
def test_a_short_run_is_refused_before_it_integrates(tmp_path, change, expect):
    """What a run's fits need is checked before anything runs: the run failed after integrating ("fit
    window (250.0, 2500.0) holds fewer than two lags") or gave alpha = -0.497 from a partial segment."""
    raw = json.loads(json.dumps(SHORT))
    for section, values in change.items():
        raw.setdefault(section, {}).update(values)
    if expect is None:
        study_mod.parse(raw, "short.toml")
        return
    with pytest.raises(StudyError, match=expect.replace("(", r"\(").replace(")", r"\)")):
        study_mod.parse(raw, "short.toml")
    path = tmp_path / "short.toml"
    path.write_text(_toml(raw))
    one_line("run", str(path), "--store", str(tmp_path / "s"), expect=expect)
    assert not (tmp_path / "s").exists()  # nothing stored


def _toml(raw: dict) -> str:
    def value(v):
        return json.dumps(v) if not isinstance(v, float) else repr(v)
    lines = []
    for section, table in raw.items():
        flat = {k: v for k, v in table.items() if not isinstance(v, dict)}
        lines += [f"[{section}]"] + [f"{k} = {value(v)}" for k, v in flat.items()]
        for name, sub in ((k, v) for k, v in table.items() if isinstance(v, dict)):
            lines += [f"[{section}.{name}]"] + [f"{k} = {value(v)}" for k, v in sub.items()]
    return "\n".join(lines) + "\n"


def test_the_api_checks_the_run_before_it_integrates():
    prm = Parameters()
    q, v, _ = initial.rescale_to_energy(prm, "normal_modes", [[1.3, 1.3, 1.3]], [[0, np.pi / 8, 0]], [0.5])
    with pytest.raises(ValueError, match="longer than the run"):
        measure(q, v, dt=0.01, duration=100.0)  # the default segment is 5000
    multitau = ob.ObserveConfig(msd=None, multitau=ob.MultiTauConfig(p=8, levels=4))  # lags up to 6.4
    with pytest.raises(ValueError, match=r"multitau.window = \[250, 2500\] holds 0"):
        measure(q, v, dt=0.01, duration=100.0, observe=multitau)


def test_a_fit_window_without_data_gives_nan_and_a_warning():
    """Where a window with no lags reaches the fits anyway (a run not checked first), the summary gets NaN
    fits and the tables a warning; the integration is not lost to an exception."""
    from engine.groups import Groups
    from engine.analysis import FitConfig
    from engine.observables.moments import Moments, MomentsReadout

    lags = np.array([1.0, 2.0, 4.0, 8.0])
    m = Moments(lags, np.array([1.0, 2.0]), np.ones((4, 4, 2)), np.array([3, 3, 0, 0]))
    readout = MomentsReadout(m, "segments", (4.0, 8.0))  # lags 4 and 8 have no data
    out = readout.group_summary(Groups(np.array([0, 0, 1, 1]), np.ones(4, bool)), FitConfig(n_boot=10), {})
    assert np.isnan(out["alpha"]).all() and np.isnan(out["zeta_2"]).all()
    assert "holds 0 lags with data" in readout.warnings()[0]


# ----------------------------------------------------------------------------- the store's edges

@pytest.fixture
def store(tmp_path):
    st = Store(tmp_path / "store")
    runner.run(study_mod.load(TINY, ["integrate.duration=200.0", "observe.msd.segment=50.0",
                                     'study.description="red \\u001b[31malert\\u001b[0m\\rover"']), st, progress=False)
    return st


def test_list_shows_control_characters_escaped(store):
    out = subprocess.run(THREEBODY + ["list", "--store", str(store.root)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and "\x1b" not in out.stdout and "\r" not in out.stdout
    assert "\\x1b[31malert" in out.stdout


def test_runs_without_a_manifest_or_under_another_name_are_listed_as_damaged(store):
    (path,) = [p for p in store.run_dirs()]
    bare = store.root / "tiny" / "20000101-000000-abcdef"
    bare.mkdir()
    other = store.root / "moved" / path.name
    other.parent.mkdir()
    import shutil

    shutil.copytree(path, other)  # its manifest still names tiny/...
    cat = store.catalogue().set_index(["study", "run_id"])
    assert cat.loc[("tiny", bare.name), "status"] == "damaged" and "no manifest" in cat.loc[("tiny", bare.name), "error"]
    assert cat.loc[("moved", path.name), "status"] == "damaged" and "names run tiny/" in cat.loc[("moved", path.name), "error"]
    assert cat.loc[("tiny", path.name), "status"] == "complete"
    with pytest.raises(StoreError, match="names run tiny/"):
        store.manifest("moved", path.name)


def test_a_resume_removes_the_temporary_files_of_a_killed_writer(tmp_path):
    st = study_mod.load(TINY)
    store = Store(tmp_path / "s")
    with pytest.raises(runner.Interrupted):
        runner.run(st, store, progress=False, stop_after_slices=2)
    (path,) = store.run_dirs()
    leftovers = [path / ".manifest.json.abc123.tmp", path / "chunks" / ".chunk_00000.npz.def456.tmp"]
    for f in leftovers:
        f.write_bytes(b"half a file")  # what kill -9 in the middle of an atomic write leaves
    runner.run(st, store, resume=True, progress=False)
    assert not any(f.exists() for f in leftovers)


def test_a_writer_is_not_refused_by_readers_and_a_deleted_lock_file_lets_no_second_writer_in(tmp_path):
    """Readers probe the lock (the catalogue's stale check) with a shared flock for microseconds, which
    made a writer's acquire fail 4 times in 2000; the lock is on the run directory, so deleting the
    ``.lock`` file (which only names the owner) does not let a second writer in."""
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    stop = threading.Event()

    def probe():
        while not stop.is_set():
            RunLock.held(run_dir)

    readers = [threading.Thread(target=probe) for _ in range(2)]
    for t in readers:
        t.start()
    try:
        for _ in range(500):
            lock = RunLock(run_dir)
            lock.acquire("writer")
            lock.release()
    finally:
        stop.set()
        for t in readers:
            t.join()
    first = RunLock(run_dir)
    first.acquire("first writer")
    try:
        (run_dir / ".lock").unlink()
        with pytest.raises(StoreError, match="is being written by"):
            RunLock(run_dir).acquire("second writer")
    finally:
        first.release()


# ----------------------------------------------------------------------------- the report

def test_the_report_escapes_stored_strings_and_keeps_other_documents(store, tmp_path):
    from reproduction import report

    (path,) = store.run_dirs()
    m = store.manifest("tiny", path.name)
    store.write_manifest(path, m.model_copy(update={"arch": "<img src=x onerror=alert(1)>"}))
    run = report.Run("tiny", path.name, store.manifest("tiny", path.name), store)
    page = report.to_html(report.Report(runs=[run]))
    assert "<img src=x" not in page and "&lt;img src=x onerror=alert(1)&gt;" in page
    assert "<img src=x" not in report.to_markdown(report.Report(runs=[run]))
    doc = tmp_path / "notes.md"
    doc.write_text("my notes, no markers\n")
    with pytest.raises(StoreError, match="no <!-- report:begin -->"):
        report.write_markdown(report.Report(runs=[run]), doc)
    assert doc.read_text() == "my notes, no markers\n"


def test_threebody_turns_off_numpys_hugepage_advice_unless_told(tmp_path, monkeypatch):
    """``threebody`` turns off NumPy's transparent-huge-page advice in its own process (the first touch of
    fresh memory then does not wait for compaction) and in the processes it starts (the variable set for
    them: a local Dask cluster's workers), and leaves it as NUMPY_MADVISE_HUGEPAGE says where that is set.
    The in-process half sets the advice on first, so it tests the switch wherever NumPy's default is off."""
    from numpy._core import multiarray

    from engine import cli

    before = multiarray._get_madvise_hugepage()
    try:
        multiarray._set_madvise_hugepage(True)
        monkeypatch.setenv("NUMPY_MADVISE_HUGEPAGE", "1")
        cli.without_numpy_hugepages()
        assert multiarray._get_madvise_hugepage()
        monkeypatch.delenv("NUMPY_MADVISE_HUGEPAGE")
        cli.without_numpy_hugepages()
        assert not multiarray._get_madvise_hugepage()
    finally:
        multiarray._set_madvise_hugepage(before)
    probe = ("import os, sys; from engine import cli; from numpy._core import multiarray; "
             "cli.main(['list', '--store', sys.argv[1]]); "
             "print('advice', multiarray._get_madvise_hugepage(), os.environ['NUMPY_MADVISE_HUGEPAGE'])")
    env = {k: v for k, v in os.environ.items() if k != "NUMPY_MADVISE_HUGEPAGE"}
    out = subprocess.run([sys.executable, "-c", probe, str(tmp_path)], capture_output=True, text=True, env=env,
                         cwd=Path(__file__).parents[1], timeout=120)
    assert out.stdout.strip().splitlines()[-1] == "advice False 0", out.stderr[-2000:]  # off, and for its children


def test_a_map_run_leaves_scipy_unloaded_and_trims_the_heap(tmp_path):
    """A map's run (the end-to-end bench's study, 100 cells: the MSD and lambda) imports no SciPy (its
    signal and special modules were 63 MB of every run's resident memory; the spectra and the bouts'
    log-normal test import them where they are used), and the heap trim between phases is glibc's where
    there is one, a no-op elsewhere."""
    from benchmarks.end_to_end import study_text

    study = tmp_path / "map.toml"
    study.write_text(study_text(100, duration=40.0))
    probe = ("import sys; from engine import cli, heap; "
             "cli.main(['run', sys.argv[1], '--store', sys.argv[2], '--quiet']); "
             "print('scipy', sorted(m for m in sys.modules if m == 'scipy' or m.startswith('scipy.'))[:3]); "
             "print('trim', heap._malloc_trim() is not None, type(heap.release_free_memory()).__name__)")
    root = Path(__file__).parents[1]
    out = subprocess.run([sys.executable, "-c", probe, str(study), str(tmp_path / "store")],
                         capture_output=True, text=True, cwd=root, timeout=600)
    assert out.returncode == 0, out.stderr
    assert "scipy []" in out.stdout
    assert f"trim {platform.libc_ver()[0] == 'glibc'} bool" in out.stdout


@pytest.mark.parametrize("rows", [20, 40, 41, 100_000])
def test_the_summary_a_run_prints_is_whole_up_to_40_rows_else_its_ends(tmp_path, capsys, rows):
    """`threebody run` ends by printing its summary: every row up to 40 (a study of 20 energies reads as
    a table), beyond that its first and last five with their row numbers and the count, read from the
    row groups that hold them (a 10^6-row summary is not read back whole)."""
    import pandas as pd

    from engine import cli
    from engine.store import Store, atomic_write_parquet

    store = Store(tmp_path)
    path = store.table_path("s", "20261221-120000-abcdef", "summary")
    path.parent.mkdir(parents=True)
    atomic_write_parquet(path, pd.DataFrame({"group": np.arange(rows), "alpha": np.linspace(0.0, 1.0, rows)}))
    cli._print_summary(store, "s", "20261221-120000-abcdef", brief=True)
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "s/20261221-120000-abcdef summary:"
    shown = [int(line.split()[0]) for line in lines[2:] if line.split() and line.split()[0].isdigit()]
    if rows <= 40:
        assert len(lines) == rows + 2 and shown == list(range(rows))
    else:
        assert "..." in lines and lines[-1] == f"[{rows} rows x 2 columns]"
        assert shown == [0, 1, 2, 3, 4] + list(range(rows - 5, rows))
