"""Fault injection on Dask runs: a worker that dies after its task finished, workers killed mid-run (one
loss is one loss; two lost at once cost time, not numbers), a signal to the whole process group, and
Ctrl-C while the local cluster starts."""
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import pytest

from engine import executors, runner, study as study_mod
from engine.store import Store
from runs import manifests_once_past, published_manifests

HERE = Path(__file__).parent
TINY = HERE / "studies" / "tiny.toml"
THREEBODY = [sys.executable, "-m", "engine.cli"]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    return runner.run(study_mod.load(TINY), Store(tmp_path_factory.mktemp("ref")), progress=False)


def summary(path):
    return pd.read_parquet(path / "summary.parquet")


def worker_pids(parent: int) -> list[int]:
    """The Dask worker processes a local cluster in process ``parent`` spawned (its nannies live there)."""
    out = []
    for pid in os.listdir("/proc"):
        if pid.isdigit():
            try:
                cmd = Path(f"/proc/{pid}/cmdline").read_bytes()
                stat = Path(f"/proc/{pid}/stat").read_text().split()
            except OSError:
                continue
            if b"spawn_main" in cmd and int(stat[3]) == parent:
                out.append(int(pid))
    return out


def test_a_result_left_on_a_dead_worker_is_not_waited_for_forever():
    """A task pinned to a worker finishes; the worker is killed before its result is fetched.  The
    result would have to be recomputed on a worker that no longer exists (the pin forbids any other),
    so fetching it waited forever (a SIGTERM to a run's process group hung once in 12 tries); now the
    wait notices the worker is gone and gives the chunk up to a restart from its checkpoint."""
    ex = executors.DaskExecutor(workers=1)
    try:
        (home,) = ex._alive()
        fut = ex.client.submit(os.getpid, workers=[home], allow_other_workers=False, pure=False)
        pid = ex.client.run(os.getpid)[home]
        while not fut.done():
            time.sleep(0.05)
        os.kill(pid, signal.SIGKILL)
        t = time.time()
        with pytest.raises(executors.ChunkLost, match="is gone"):
            ex._result(fut, home, 0)
        assert time.time() - t < 60
    finally:
        ex.close()


@pytest.mark.slow  # 40 s and more: on purpose (-m slow); the Dask runs of test_runner and test_faults' SIGTERM case stay
@pytest.mark.parametrize("n_killed, checkpoint_every", [(1, 0.01), (2, 0.01), (1, 1.0)])
def test_lost_workers_are_counted_once_and_cost_time_not_numbers(reference, tmp_path, capfd, n_killed,
                                                                 checkpoint_every):
    """Workers killed mid-run (the nannies start new ones): each chunk whose progress was on a killed
    worker is restarted from its last checkpoint, once (a resubmission that fails while the cluster
    settles is not another loss: it was warned about twice), and the run ends with the reference
    numbers, also when both workers go at once.  With checkpoints a second apart the slices stream
    between them (each chunk's next slice submitted as its last returns, the survivors' slices
    returning all the while): the loss is noticed all the same."""
    st = study_mod.load(TINY, ["integrate.slice_steps=1000", f"run.checkpoint_every={checkpoint_every}"])
    killed, done = [], threading.Event()

    def kill_workers():
        deadline = time.time() + 300
        while time.time() < deadline and not done.is_set():
            manifests = published_manifests(tmp_path)
            if manifests and json.loads(manifests[0].read_text()).get("progress", 0) > 0.3:
                for pid in worker_pids(os.getpid())[:n_killed]:
                    os.kill(pid, signal.SIGKILL)
                    killed.append(pid)
                return
            time.sleep(0.05)

    killer = threading.Thread(target=kill_workers)
    killer.start()
    try:
        path = runner.run(st, Store(tmp_path), workers=2, progress=False)
    finally:
        done.set()
        killer.join()
    assert len(killed) == n_killed
    warned = [line.split(":")[2].strip() for line in capfd.readouterr().err.splitlines() if "went away" in line]
    assert len(warned) == len(set(warned)) and len(warned) <= 3, warned  # each chunk at most once
    pd.testing.assert_frame_equal(summary(path), summary(reference))


def test_sigterm_to_the_process_group_of_a_dask_run_saves_from_live_workers(reference, tmp_path):
    """``kill -TERM -PGID`` (scancel, systemd) reaches the client and every worker: the workers were
    started with the signal blocked, so they live on while the client fetches every chunk's state (no
    chunk is restarted), marks the run interrupted and exits; the resume ends at the reference."""
    store = tmp_path / "store"
    proc = subprocess.Popen(THREEBODY + ["run", str(TINY), "--store", str(store), "--workers", "2", "--quiet",
                                         "--set", "integrate.slice_steps=1000"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    manifests = manifests_once_past(store, 0.1, timeout=300)
    os.killpg(proc.pid, signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "Traceback" not in err and "went away" not in err, err
    assert json.loads(manifests[0].read_text())["status"] == "interrupted"
    out = subprocess.run(THREEBODY + ["run", str(TINY), "--store", str(store), "--quiet", "--resume",
                                      "--set", "integrate.slice_steps=1000"], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    pd.testing.assert_frame_equal(summary(manifests[0].parent), summary(reference))


CTRL_C_AT_CLUSTER_START = """
import os, signal, sys
import distributed
from engine import runner, study
from engine.store import Store

start = distributed.LocalCluster.__init__
def interrupted_start(self, *args, **kwargs):  # Ctrl-C while the cluster starts
    os.kill(os.getpid(), signal.SIGINT)
    start(self, *args, **kwargs)
distributed.LocalCluster.__init__ = interrupted_start
try:
    runner.run(study.load(sys.argv[1]), Store(sys.argv[2]), workers=2, progress=False)
    print("completed")
except runner.Interrupted:
    print("interrupted")
"""


def test_ctrl_c_while_the_local_cluster_starts_stops_the_run(tmp_path):
    """Ctrl-C pressed while the local cluster starts was lost (SIGINT was ignored then, so that the
    workers would inherit the ignore) and the run went on to complete; now the signal waits, blocked,
    until the cluster is up and stops the run cleanly."""
    out = subprocess.run([sys.executable, "-c", CTRL_C_AT_CLUSTER_START, str(TINY), str(tmp_path)],
                         capture_output=True, text=True, timeout=300, cwd=HERE.parent)
    assert out.returncode == 0 and out.stdout.split()[-1] == "interrupted", out.stdout + out.stderr
    (manifest,) = tmp_path.glob("*/*/manifest.json")
    assert json.loads(manifest.read_text())["status"] == "interrupted"
