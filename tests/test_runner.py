"""Studies, the store and the runner: validation errors, kill -9 and resume, Dask, concurrent reading."""
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from engine import runner, study as study_mod
from engine.store import Store
from runs import manifests_once_past

HERE = Path(__file__).parent
TINY = HERE / "studies" / "tiny.toml"
THREEBODY = [sys.executable, "-m", "engine.cli"]


def cli(*args, **kw):
    return subprocess.run(THREEBODY + list(args), capture_output=True, text=True, timeout=900, **kw)


BAD = {
    "syntax": ("[study\nname = 'x'\n", "not valid TOML"),
    "unknown key": ("[study]\nname = 'x'\n[integrate]\ndt = 0.01\ntimestep = 3\n", "[integrate] timestep: unknown key"),
    "negative dt": ("[study]\nname = 'x'\n[integrate]\ndt = -0.01\n", "[integrate] dt"),
    "nan amplitude": ("[study]\nname = 'x'\n[initial]\namplitudes = [nan, 1.0, 1.0]\n", "[initial] amplitudes"),
    "collision energy": ("[study]\nname = 'x'\n[initial]\nenergy = [0.5, 2.5]\n", "pair-collision"),
    "wrong type": ("[study]\nname = 'x'\n[initial]\nreplicas = 'ten'\n", "[initial] replicas"),
    "series too large": ("[study]\nname = 'x'\n[integrate]\nduration = 2e8\n[observe.series]\nstride = 0.1\n"
                         "groups = 1\n", "kept series"),
    "too many samples": ("[study]\nname = 'x'\n[integrate]\nduration = 1e9\n", "32-bit counters"),
    "bad grid parameter": ("[study]\nname = 'x'\n[[initial.grid]]\nparameter = 'mass'\nvalues = [1]\n", "parameter"),
    "infinite segment": ("[study]\nname = 'x'\n[observe.msd]\nsegment = inf\n", "msd.segment"),
    "infinite series": ("[study]\nname = 'x'\n[observe.series]\nuntil = inf\n", "series.until"),
    "nan section value": ("[study]\nname = 'x'\n[observe.poincare]\nvalue = nan\n", "poincare.value"),
    "huge bouts window": ("[study]\nname = 'x'\n[observe.bouts]\nwindow = 1e30\n", "32-bit"),
    "empty grid axis": ("[study]\nname = 'x'\n[[initial.grid]]\nparameter = 'energy'\nvalues = []\n", "no values"),
    "huge grid": ("[study]\nname = 'x'\n[[initial.grid]]\nparameter = 'energy'\nstart = 0.1\nstop = 1.0\nnum = 100000\n"
                  "[[initial.grid]]\nparameter = 'phase_difference'\nstart = 0.0\nstop = 3.0\nnum = 100000\n", "split it"),
    "huge n_boot": ("[study]\nname = 'x'\n[run]\nn_boot = 10000000\n", "[run] n_boot"),
    "capacity beyond int32": ("[study]\nname = 'x'\n[observe.poincare]\ncapacity = 4000000000\n", "poincare.capacity"),
    "huge perturbation": ("[study]\nname = 'x'\n[initial]\nperturbation = 1e10\nreplicas = 2\nenergy = [0.3]\n",
                          "perturbation"),
    "huge amplitudes": ("[study]\nname = 'x'\n[initial]\namplitudes = [1e300, 1e300, 1e300]\nenergy = [0.3]\n", "non-finite energy"),
    "amplitudes off the target": ("[study]\nname = 'x'\n[initial]\namplitudes = [1e150, 1e150, 1e150]\nenergy = [0.3]\n",
                                  "instead of 0.3"),
    "long name": ("[study]\nname = '" + "x" * 300 + "'\n", "[study] name"),
    "section axes elsewhere": ("[study]\nname = 'x'\n[[initial.grid]]\nparameter = 'psi1'\nvalues = [1.0]\n",
                               "section family"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_study_fails_with_one_line(tmp_path, case):
    text, expected = BAD[case]
    path = tmp_path / "bad.toml"
    path.write_text(text)
    store = tmp_path / "store"
    out = cli("run", str(path), "--store", str(store))
    assert out.returncode == 2
    lines = [ln for ln in out.stderr.splitlines() if ln.strip() and not ln.startswith("[Taichi]")]
    assert len(lines) == 1, out.stderr
    assert str(path) in lines[0] and expected in lines[0]
    assert lines[0].count(str(path)) == 1  # named once, not "f.toml: f.toml: ..."
    assert "Traceback" not in out.stderr
    assert not store.exists() or not any(store.rglob("*"))


def one_error_line(out) -> str:
    """The single stderr line of a refused command (Taichi's banner aside), which must name no traceback."""
    lines = [ln for ln in out.stderr.splitlines() if ln.strip() and not ln.startswith("[Taichi]")]
    assert out.returncode == 2 and len(lines) == 1 and "Traceback" not in out.stderr, out.stderr
    return lines[0]


def test_arguments_files_and_paths_fail_with_one_line(tmp_path):
    binary = tmp_path / "binary.toml"
    binary.write_bytes(bytes(range(256)))
    assert "not a text file" in one_error_line(cli("run", str(binary), "--store", str(tmp_path / "s")))
    assert "is a directory" in one_error_line(cli("run", str(tmp_path), "--store", str(tmp_path / "s")))
    assert "control characters" in one_error_line(cli("run", str(TINY), "--store", str(tmp_path / "s"),
                                                      "--set", "study.description=a\nb = 1"))
    afile = tmp_path / "afile"
    afile.write_text("not a directory")
    assert str(afile) in one_error_line(cli("run", str(TINY), "--store", str(afile), "--quiet"))
    assert "--sizes" in one_error_line(cli("bench", "--sizes", "abc"))
    assert "--port" in one_error_line(cli("dashboard", "--port", "99999"))
    assert "--workers" in one_error_line(cli("run", str(TINY), "--workers", "0"))
    version = cli("--version")
    assert version.returncode == 0 and version.stdout.startswith("threebody ")


def test_a_label_names_the_run_in_the_catalogue_and_the_legend(tmp_path):
    store = tmp_path / "s"
    out = cli("run", str(TINY), "--store", str(store), "--quiet", "--label", "half the time step",
              "--set", "integrate.duration=200.0", "--set", "observe.msd.segment=50.0")
    assert out.returncode == 0, out.stderr
    listing = cli("list", "--store", str(store))
    assert "label" in listing.stdout.splitlines()[0] and "half the time step" in listing.stdout
    from dashboard import figures
    from dashboard.data import Data

    cat = Store(store).catalogue()
    assert cat.label.tolist() == ["half the time step"]
    summary = Data(store).tables([f"tiny/{cat.run_id.iloc[0]}"], "summary")
    assert set(summary.label) == {"half the time step"}
    assert figures.alpha_energy_figure(summary).data[0].name == "half the time step"
    assert "--label" in one_error_line(cli("run", str(TINY), "--store", str(store), "--label", "x" * 81))
    # the catalogue and `list` say how the run was made: its overrides, description, replicas, dt and T
    assert cat.overrides.tolist() == ["integrate.duration=200.0; observe.msd.segment=50.0"]
    assert (cat.description.iloc[0], cat.replicas.iloc[0], cat["dt"].iloc[0], cat.duration.iloc[0]) == \
        ("runner tests", 3, 0.01, 200.0)
    header = listing.stdout.splitlines()[0].split()
    assert {"replicas", "dt", "duration", "started", "overrides", "description"} <= set(header)


def test_show_exports_a_table_as_csv_or_json(reference_run, tmp_path):
    """`show --format csv|json` writes every row and column of the stored table, value for value, to
    standard output or to --out."""
    store, path = reference_run
    stored = store.read_table("tiny", path.name, "summary")
    out = cli("show", f"tiny/{path.name}", "--store", str(store.root), "--format", "csv")
    assert out.returncode == 0, out.stderr
    import io

    pd.testing.assert_frame_equal(pd.read_csv(io.StringIO(out.stdout)), stored, check_dtype=False, rtol=0, atol=0)
    target = tmp_path / "bouts.json"
    out = cli("show", "tiny", "--store", str(store.root), "--format", "json", "--table", "bouts", "--out", str(target))
    assert out.returncode == 0 and out.stdout == "" and "rows written" in out.stderr
    bouts = store.read_table("tiny", path.name, "bouts")
    got = pd.read_json(target, orient="records")
    assert len(got) == len(bouts) and list(got.columns) == list(bouts.columns)
    np.testing.assert_allclose(got["count"], bouts["count"])
    text = tmp_path / "summary.txt"
    assert cli("show", "tiny", "--store", str(store.root), "--out", str(text)).returncode == 0
    assert text.read_text().startswith("status complete") and " alpha " in text.read_text()


def test_a_closed_pipe_ends_quietly(reference_run):
    store, _ = reference_run
    proc = subprocess.Popen(THREEBODY + ["show", "tiny", "--store", str(store.root), "--table", "trajectories"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    proc.stdout.close()  # the reader is gone before the first line (as `| head -0`): every write fails with EPIPE
    err = proc.stderr.read()
    assert proc.wait(timeout=120) == 0 and "Traceback" not in err and "BrokenPipe" not in err, err


def test_unavailable_arch_fails_cleanly_before_storing(tmp_path):
    out = cli("run", str(TINY), "--store", str(tmp_path / "s"), "--arch", "cuda", "--quiet")
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert "cuda" in out.stderr.splitlines()[-1]
    assert not (tmp_path / "s").exists() or not any((tmp_path / "s").rglob("manifest.json"))


def test_collision_energy_allowed_with_override():
    raw = {"study": {"name": "x"}, "initial": {"energy": [2.5], "allow_collisions": True}}
    assert study_mod.parse(raw).initial.energy == [2.5]


def test_grid_expands_to_groups():
    raw = {"study": {"name": "g"}, "initial": {"energy": [0.1, 0.2], "grid": [
        {"parameter": "phase_difference", "start": 0.0, "stop": 3.0, "num": 4}]}}
    groups = study_mod.parse(raw).groups()
    assert len(groups) == 8
    assert sorted(groups.energy_target.unique()) == [0.1, 0.2]
    assert (groups.phase_2 - groups.phase_3).round(9).nunique() == 4


@pytest.fixture(scope="module")
def reference_run(tmp_path_factory):
    store = Store(tmp_path_factory.mktemp("ref"))
    path = runner.run(study_mod.load(TINY), store, progress=False)
    return store, path


def read_summary(path):
    return pd.read_parquet(path / "summary.parquet")


def test_store_layout_and_tables(reference_run):
    store, path = reference_run
    manifest = json.loads((path / "manifest.json").read_text())
    assert manifest["status"] == "complete" and manifest["n_trajectories"] == 9
    for name in ("summary", "trajectories", "msd", "bouts", "series"):
        assert (path / f"{name}.parquet").exists(), name
    summary = read_summary(path)
    assert {"group", "energy", "alpha", "alpha_lo", "alpha_hi", "D", "D_lo", "D_hi", "nu", "nu_lo", "nu_hi",
            "lyapunov", "amplitude_1", "phase_2"} <= set(summary.columns)
    traj = pd.read_parquet(path / "trajectories.parquet")
    assert {"group", "replica", "energy", "energy_error_max", "angular_momentum_max", "theta_final",
            "status"} <= set(traj.columns)
    series = pd.read_parquet(path / "series.parquet")
    assert series.trajectory.nunique() == 1 and len(series) == 2000  # group 0, replica 0, every 1.0 time
    cat = store.catalogue()
    assert cat.iloc[0].status == "complete" and "summary" in cat.iloc[0].tables


def test_kill_and_resume_gives_the_same_summary(reference_run, tmp_path):
    _, ref_path = reference_run
    store = tmp_path / "store"
    proc = subprocess.Popen(THREEBODY + ["run", str(TINY), "--store", str(store), "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    manifests = manifests_once_past(store, 0.3, 600)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    m = json.loads(manifests[0].read_text())
    assert m["status"] == "running" and 0.3 < m["progress"] < 1.0  # killed mid-way, no cleanup ran
    assert m["owner"].endswith(f":{proc.pid}") and m["heartbeat"]
    assert Store(store).catalogue().status.tolist() == ["stale"]  # its owner is gone
    assert list((manifests[0].parent / "chunks").glob("chunk_*.npz"))  # the resume continues from these
    out = cli("run", str(TINY), "--store", str(store), "--resume", "--quiet")
    assert out.returncode == 0, out.stderr
    path = Path(out.stdout.strip().splitlines()[-1])
    assert path == manifests[0].parent  # the same run was continued
    pd.testing.assert_frame_equal(read_summary(path), read_summary(ref_path))
    pd.testing.assert_frame_equal(pd.read_parquet(path / "series.parquet"), pd.read_parquet(ref_path / "series.parquet"))


def test_a_live_run_is_locked_and_a_dead_one_is_stale(tmp_path):
    """While a run writes, `--resume` from another process is refused (naming the owner) and the run is
    listed as running; after kill -9 it is listed as stale and its lock is free for a resume."""
    store, slow = tmp_path / "store", ["--set", "integrate.duration=400000.0"]
    proc = subprocess.Popen(THREEBODY + ["run", str(TINY), "--store", str(store), "--quiet", *slow],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 300
        while time.time() < deadline and not (list(store.glob("*/*/manifest.json"))
                                              and Store(store).catalogue().progress.iloc[0] > 0):
            time.sleep(0.1)
        other = cli("run", str(TINY), "--store", str(store), "--resume", "--quiet", *slow)
        assert other.returncode == 2 and "is being written by" in other.stderr and f":{proc.pid}" in other.stderr
        assert "Traceback" not in other.stderr
        assert Store(store).catalogue().status.tolist() == ["running"]
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert Store(store).catalogue().status.tolist() == ["stale"]
    from engine.store import RunLock

    (run_dir,) = [p.parent for p in store.glob("*/*/manifest.json")]
    lock = RunLock(run_dir)
    lock.acquire("a resuming process")  # the dead owner's lock is free: a resume takes the run over
    assert RunLock.held(run_dir)
    lock.release()


def test_stdout_carries_only_the_programs_output(tmp_path):
    """No Taichi banner on stdout, serial or with Dask workers: the last line is the run directory."""
    for extra in ([], ["--workers", "1"]):
        out = cli("run", str(TINY), "--store", str(tmp_path / "s"), "--quiet", *extra)
        assert out.returncode == 0, out.stderr
        lines = out.stdout.strip().splitlines()
        assert not any(ln.startswith("[Taichi]") for ln in lines), out.stdout
        assert lines[0].startswith("tiny/") and Path(lines[-1]).is_dir()


def test_every_trajectory_excluded_warns_and_keeps_the_summary_schema(reference_run, tmp_path, capfd):
    """dt = 1 at these energies gives energy errors of tens of percent: every trajectory is flagged
    INACCURATE_ENERGY; the run completes with a warning on stderr and in the manifest, and its summary
    has the columns of a normal run (NaN statistics)."""
    store, ref_path = reference_run
    st = study_mod.load(TINY, ["integrate.dt=1.0", "integrate.duration=2000.0", "integrate.slice_steps=100",
                               "integrate.sample_stride=1", "observe.msd.segment=100.0", "observe.series.stride=1.0"])
    path = runner.run(st, Store(tmp_path), progress=False)
    err = capfd.readouterr().err
    assert "9 of 9 trajectories excluded" in err and "INACCURATE_ENERGY" in err
    m = Store(tmp_path).manifest("tiny", path.name)
    assert m.n_excluded == 9 and m.warnings and m.status == "complete"
    summary, ref = read_summary(path), read_summary(ref_path)
    assert list(summary.columns) == list(ref.columns)
    assert summary.alpha.isna().all() and (summary.n_excluded == summary.n_trajectories).all()


def test_dask_options_fail_in_one_line_before_any_run_directory(tmp_path, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "distributed" else real(name, *a))
    with pytest.raises(study_mod.StudyError, match=r"pip install"):
        runner.run(study_mod.load(TINY), Store(tmp_path / "a"), workers=2, progress=False)
    monkeypatch.setattr(importlib.util, "find_spec", real)
    from engine import executors

    monkeypatch.setattr(executors, "SCHEDULER_TIMEOUT", 2.0)
    t = time.time()
    with pytest.raises(study_mod.StudyError, match="no Dask scheduler answered"):
        runner.run(study_mod.load(TINY), Store(tmp_path / "b"), scheduler="tcp://127.0.0.1:9", progress=False)
    assert time.time() - t < 30
    assert not any(tmp_path.rglob("manifest.json"))


def test_interrupt_checkpoints_then_resume_continues(reference_run, tmp_path):
    """With checkpoints due only every 5 minutes, a run stopped after 4 slices (as by Ctrl-C or SIGTERM)
    writes the checkpoint of the chunk it advanced (the local executor runs chunk 0's slices first)
    before it stops; the resumed run starts from it and ends with the reference run's numbers."""
    _, ref_path = reference_run
    st = study_mod.load(TINY, ["run.checkpoint_every=300.0"])
    store = Store(tmp_path)
    with pytest.raises(runner.Interrupted):
        runner.run(st, store, progress=False, stop_after_slices=4)
    (run_dir,) = [p.parent for p in tmp_path.glob("*/*/manifest.json")]
    manifest = store.manifest("tiny", run_dir.name)
    assert manifest.status == "interrupted" and manifest.checkpoint_bytes > 0
    assert [p.name for p in (run_dir / "chunks").glob("chunk_*.npz")] == ["chunk_00000.npz"]
    assert 0 < manifest.progress < 1
    path = runner.run(st, store, resume=True, progress=False)
    assert path == run_dir
    done = store.manifest("tiny", run_dir.name)
    assert done.status == "complete" and set(done.phases) == {"plan", "integrate", "checkpoint", "fit", "store"}
    assert done.wall_s >= sum(done.phases.values()) * 0.99
    pd.testing.assert_frame_equal(read_summary(path), read_summary(ref_path))


def test_ctrl_c_on_a_dask_run_saves_and_the_printed_command_resumes(reference_run, tmp_path):
    """Ctrl-C reaches the terminal's whole process group (client, nannies, workers): the workers ignore
    it, the client stops after the running slices, fetches every chunk's state, marks the run
    interrupted and prints a command that resumes it to the reference numbers."""
    import shlex

    _, ref_path = reference_run
    store = tmp_path / "store"
    proc = subprocess.Popen(THREEBODY + ["run", str(TINY), "--store", str(store), "--workers", "2", "--quiet",
                                         "--set", "integrate.slice_steps=1000"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    manifests = manifests_once_past(store, 0.1, 300)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "Traceback" not in err, err
    assert json.loads(manifests[0].read_text())["status"] == "interrupted"
    argv = shlex.split(err.strip().splitlines()[-1].split("resume with: ", 1)[1])
    out = cli(*argv[1:], "--quiet")
    assert out.returncode == 0, out.stderr
    pd.testing.assert_frame_equal(read_summary(manifests[0].parent), read_summary(ref_path))


@pytest.mark.slow  # 26 s; the Dask runs' numbers are checked in the default suite (test_dask_local_cluster_gives_the_same_summary)
def test_dask_slices_send_and_return_no_state(reference_run, tmp_path):
    """Chunks stay on their workers between slices: per slice the client receives a few hundred bytes
    (the samples reached and the worker's address), and sends the spec once per chunk, not a checkpoint
    (before this: every slice sent its chunk's checkpoint both ways, ~144 kB per slice here and 26 MiB
    per slice with a long kept series)."""
    st = study_mod.load(TINY, ["integrate.slice_steps=1000", "run.checkpoint_every=300.0"])  # none due
    path = runner.run(st, Store(tmp_path), workers=2, progress=False)
    traffic = Store(tmp_path).manifest("tiny", path.name).dask_traffic
    assert traffic["slices"] == 3 * 200  # three chunks of 200 slices each
    assert traffic["received"] / traffic["slices"] < 400, traffic  # the final states come after, for the tables
    assert traffic["sent"] < 3 * 20_000, traffic  # three specs (9 trajectories), no checkpoint


def test_dask_local_cluster_gives_the_same_summary(reference_run, tmp_path):
    _, ref_path = reference_run
    path = runner.run(study_mod.load(TINY), Store(tmp_path), workers=2, progress=False)
    pd.testing.assert_frame_equal(read_summary(path), read_summary(ref_path))


def test_catalogue_readable_while_a_run_writes(tmp_path):
    store = Store(tmp_path)
    errors, reads = [], [0]
    done = threading.Event()

    def reader():
        while not done.is_set():
            try:
                cat = store.catalogue()
                for row in cat.itertuples():
                    store.manifest(row.study, row.run_id)
                    for table in filter(None, row.tables.split(",")):
                        store.read_table(row.study, row.run_id, table)
                reads[0] += 1
            except Exception as e:  # any partial file would land here
                errors.append(repr(e))

    t = threading.Thread(target=reader)
    t.start()
    try:
        runner.run(study_mod.load(TINY), store, progress=False)
    finally:
        done.set()
        t.join()
    assert not errors and reads[0] > 5


def test_runs_never_overwrite(reference_run):
    store, path = reference_run
    run_id, other = store.new_run("tiny")
    assert other != path and other.exists()


@pytest.mark.parametrize("bad", ["../../etc/passwd", "tiny/../..", "tiny/20260101-000000-zzzzzz"])
def test_store_refuses_paths_outside(reference_run, bad):
    store, _ = reference_run
    with pytest.raises(Exception, match="not a|no run"):
        study, run_id = bad.split("/", 1) if "/" in bad else (bad, "x")
        store.run_dir(study, run_id)
        store.find_run(bad)


def test_smoke_study_then_show_prints_alpha_and_D(tmp_path):
    store = tmp_path / "store"
    out = cli("run", str(HERE.parent / "studies" / "smoke.toml"), "--store", str(store), "--quiet")
    assert out.returncode == 0, out.stderr
    assert Path(out.stdout.strip().splitlines()[-1]).is_dir()
    show = cli("show", "smoke", "--store", str(store))
    assert show.returncode == 0, show.stderr
    assert "alpha" in show.stdout and " D " in show.stdout
    lst = cli("list", "--store", str(store))
    assert "smoke" in lst.stdout and "complete" in lst.stdout


def test_series_until_keeps_the_first_points_and_changes_nothing_else(reference_run, tmp_path):
    """observe.series.until = 500 keeps the first 500 strobes of the same series; the statistics are the
    reference run's (the window only bounds what is kept, and so the checkpoints' size)."""
    _, ref_path = reference_run
    st = study_mod.load(TINY, ["observe.series.until=500.0"])
    path = runner.run(st, Store(tmp_path / "store"), progress=False)
    short, full = pd.read_parquet(path / "series.parquet"), pd.read_parquet(ref_path / "series.parquet")
    assert len(short) == 500 and short.time.max() == 500.0
    pd.testing.assert_frame_equal(short, full.iloc[:500])
    pd.testing.assert_frame_equal(read_summary(path), read_summary(ref_path))


def test_series_replicas_keep_more_trajectories_of_each_group(reference_run, tmp_path):
    """observe.series.replicas = 3 keeps the first three replicas of the kept group (for statistics over
    replicas); replica 0's series is the reference run's, and so are the statistics but lambda: the kept
    trajectories form their own chunk, so the chunks change, and the Lyapunov shadows' initial directions
    are drawn per chunk (seed + chunk index)."""
    _, ref_path = reference_run
    st = study_mod.load(TINY, ["observe.series.replicas=3"])
    path = runner.run(st, Store(tmp_path / "store"), progress=False)
    many, one = pd.read_parquet(path / "series.parquet"), pd.read_parquet(ref_path / "series.parquet")
    assert sorted(many.groupby("trajectory").replica.first()) == [0, 1, 2] and set(many.group) == {0}
    pd.testing.assert_frame_equal(many[many.replica == 0].reset_index(drop=True), one)
    pd.testing.assert_frame_equal(read_summary(path).drop(columns="lyapunov"),
                                  read_summary(ref_path).drop(columns="lyapunov"))


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_sigterm_and_sighup_save_and_the_printed_command_resumes(reference_run, tmp_path, sig):
    """What SLURM/docker (SIGTERM) or a closed terminal (SIGHUP) send: the run checkpoints, is marked
    interrupted, and the command it prints -- with its store and overrides -- resumes it to the
    reference numbers."""
    import shlex

    _, ref_path = reference_run
    store = tmp_path / "my store"
    proc = subprocess.Popen(THREEBODY + ["run", str(TINY), "--store", str(store), "--set", "run.n_boot=50"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(sig, signal.SIG_DFL))  # not ignored, even under nohup
    manifests = manifests_once_past(store, 0.2, 600)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 130, err
    assert json.loads(manifests[0].read_text())["status"] == "interrupted"
    hint = err.strip().splitlines()[-1].split("resume with: ", 1)[1]
    argv = shlex.split(hint)
    assert argv[:2] == ["threebody", "run"] and "--resume" in argv and str(store) in argv and "run.n_boot=50" in argv
    out = cli(*argv[1:], "--quiet")
    assert out.returncode == 0, out.stderr
    path = Path(out.stdout.strip().splitlines()[-1])
    assert path == manifests[0].parent
    pd.testing.assert_frame_equal(read_summary(path), read_summary(ref_path))


def test_rows_fitted_ahead_of_the_writer_keep_their_order_and_their_errors():
    """runner.Ahead: the parts come in the producer's order, the producer runs ahead while the consumer
    works (its parts are made during the consumer's time), an error in the producer is raised in the
    consumer, and a consumer that stops early stops the producer (no thread left blocked)."""
    import threading
    import time

    from engine.runner import Ahead

    made = []

    def slow_parts(n):
        for i in range(n):
            time.sleep(0.02)
            made.append(i)
            yield i

    ahead = Ahead(slow_parts(10))
    seen = []
    for part in ahead:
        time.sleep(0.02)  # the writer's own work, while the next part is made
        seen.append(part)
    assert seen == list(range(10)) and ahead.waited < 10 * 0.02

    def failing():
        yield 1
        raise ValueError("fit failed")

    with pytest.raises(ValueError, match="fit failed"):
        list(Ahead(failing()))
    before = threading.active_count()
    for part in Ahead(slow_parts(100), depth=1):
        if part == 2:
            break
    assert threading.active_count() == before
    assert len(made) - 10 <= 3 + 1 + 1  # three taken, one queued, one in hand when the consumer stopped


def test_a_local_run_lets_the_initial_states_go_and_keeps_its_numbers(tmp_path, monkeypatch):
    """On the local executor a chunk's initial states are let go once its live ensemble is built, before
    its first slice (engine.plan.Plan.release_initial_states: the 1e6-cell map's 96 MB), and the final
    state once the chunks are gathered, before the fits (no table holds it): after a run of three chunks
    the plan holds none, nor after a resume that finds a chunk finished (it runs no slice), and every
    table of both is the one a run that keeps them writes, bit for bit."""
    from engine.ensemble import Ensemble
    from engine.executors import LocalExecutor

    plans, held, final_states = [], [], []
    made, advance, statistics = runner.plan, Ensemble.advance, runner.GroupStatistics
    monkeypatch.setattr(runner, "plan", lambda *a, **kw: plans.append(made(*a, **kw)) or plans[-1])

    def first_slices(ens, n_steps):  # how many chunks still hold their states when one starts
        if ens.samples == 0:
            held.append(sum(c.q is not None for c in plans[-1].chunks))
        return advance(ens, n_steps)
    monkeypatch.setattr(Ensemble, "advance", first_slices)
    monkeypatch.setattr(runner, "GroupStatistics", lambda res, *a, **kw: final_states.append(res.q) or statistics(res, *a, **kw))
    st = study_mod.load(TINY)  # three chunks of 20 slices, run one after another
    released = runner.run(st, Store(tmp_path / "released"), progress=False)
    assert held == [2, 1, 0] and final_states == [None]
    p = plans[-1]
    assert len(p.chunks) == 3 and p.q is None and p.v is None and all(c.q is None and c.v is None for c in p.chunks)
    assert p.n_trajectories == st.n_groups() * st.initial.replicas
    with pytest.raises(runner.Interrupted):  # chunk 0 finished, chunk 1 part way
        runner.run(st, Store(tmp_path / "resumed"), progress=False, stop_after_slices=25)
    resumed = runner.run(st, Store(tmp_path / "resumed"), progress=False, resume=True)
    assert plans[-1].q is None and all(c.q is None for c in plans[-1].chunks)
    monkeypatch.setattr(LocalExecutor, "holds_states", False)
    kept = runner.run(st, Store(tmp_path / "kept"), progress=False)
    assert plans[-1].q is not None
    tables = sorted(f.name for f in kept.glob("*.parquet"))
    for run in (released, resumed):
        assert sorted(f.name for f in run.glob("*.parquet")) == tables
        for table in tables:
            pd.testing.assert_frame_equal(pd.read_parquet(run / table), pd.read_parquet(kept / table), check_exact=True,
                                          obj=f"{run.parent.parent.name} {table}")
