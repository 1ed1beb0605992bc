"""Requests (engine.requests) and the worker that runs them (engine.service, `threebody serve`): real
worker processes on a real store.  Each wait is for the state it asserts (a deadline, not a sleep)."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from engine import requests
from engine.store import Store
from engine.study import StudyError

ROOT = Path(__file__).resolve().parents[1]
TINY = (ROOT / "tests" / "studies" / "tiny.toml").read_text()
LONG = TINY.replace('name = "tiny"', 'name = "tiny_long"').replace("duration = 2000.0", "duration = 20000.0")


def worker(store: Path, *extra) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "engine.cli", "serve", "--store", str(store), *extra], cwd=ROOT,
                            stderr=subprocess.PIPE, text=True)


def wait_state(store: Path, request_id: str, states, timeout: float = 180.0, check=None) -> requests.Request:
    end = time.time() + timeout
    while time.time() < end:
        r = requests.read(store, request_id)
        if r.state in states and (check is None or check(r)):
            return r
        time.sleep(0.1)
    raise AssertionError(f"request {request_id} still {requests.read(store, request_id).state}, not {states}")


def progressed(store: Path):
    def check(r):
        return r.run is not None and Store(store).manifest(*r.run.split("/")).progress > 0
    return check


def test_a_request_is_checked_like_a_study_file_and_refused_beyond_the_limits(tmp_path, monkeypatch):
    with pytest.raises(StudyError, match="not valid TOML"):
        requests.submit(tmp_path, "[study\nname = 1")
    with pytest.raises(StudyError, match=r"request: \[integrate\] dt"):
        requests.submit(tmp_path, TINY.replace("dt = 0.01", "dt = -1.0"))
    with pytest.raises(requests.RequestRefused, match="triangle-steps is more than a request may ask"):
        requests.submit(tmp_path, TINY.replace("replicas = 3", "replicas = 10000").replace("duration = 2000.0", "duration = 20000.0"))
    monkeypatch.setattr(requests, "MAX_PENDING", 2)
    first = requests.submit(tmp_path, TINY, label="a")
    requests.submit(tmp_path, TINY)
    with pytest.raises(requests.RequestRefused, match="2 requests are already queued or running"):
        requests.submit(tmp_path, TINY)
    assert requests.cancel(tmp_path, first.id).state == "cancelled"
    third = requests.submit(tmp_path, TINY)  # a place came free
    assert [r.label for r in requests.all_requests(tmp_path)] == ["a", "tiny", "tiny"] and third.state == "queued"
    assert Store(tmp_path).catalogue().empty  # the queue is not a study


def test_the_worker_runs_requests_in_order_as_labelled_runs(tmp_path):
    """Two requests and one that fails in the runner: the worker (one process for all) stores two
    complete runs with the requests' labels and marks the third failed with a one-line message."""
    a = requests.submit(tmp_path, TINY, label="first", origin="test")
    b = requests.submit(tmp_path, TINY, label="second", origin="test")
    bad = requests.submit(tmp_path, TINY.replace('family = "normal_modes"', 'family = "shape_modes"')  # fails in the plan
                          .replace("energy = [0.3, 0.6, 1.2]\n", "").replace("[1.3, 1.3, 1.3]", "[3.0, 3.0, 3.0]"),
                          label="too high")
    out = subprocess.run([sys.executable, "-m", "engine.cli", "serve", "--store", str(tmp_path), "--once"], cwd=ROOT,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    done = [requests.read(tmp_path, r.id) for r in (a, b)]
    assert [r.state for r in done] == ["done", "done"] and done[0].finished <= done[1].started
    cat = Store(tmp_path).catalogue().set_index("label")
    assert cat.loc["first", "status"] == cat.loc["second", "status"] == "complete"
    assert {f"tiny/{cat.loc[k, 'run_id']}" for k in ("first", "second")} == {r.run for r in done}
    failed = requests.read(tmp_path, bad.id)
    assert failed.state == "failed" and "\n" not in failed.message and failed.message


def test_a_cancelled_request_is_interrupted_and_resumable(tmp_path):
    from engine import runner, study

    r = requests.submit(tmp_path, LONG, label="long")
    w = worker(tmp_path)
    try:
        running = wait_state(tmp_path, r.id, ("running",), check=progressed(tmp_path))
        requests.cancel(tmp_path, r.id)
        stopped = wait_state(tmp_path, r.id, ("interrupted",))
        assert "saved" in stopped.message and stopped.run == running.run
        assert Store(tmp_path).manifest(*stopped.run.split("/")).status == "interrupted"
        later = requests.submit(tmp_path, TINY, label="after")  # the worker goes on with the queue
        wait_state(tmp_path, later.id, ("done",))
    finally:
        w.terminate()
        w.wait(60)
    path = runner.run(study.parse(study.tomllib.loads(LONG)), Store(tmp_path), resume=True, progress=False)
    assert f"{path.parent.name}/{path.name}" == stopped.run
    assert Store(tmp_path).manifest(*stopped.run.split("/")).status == "complete"


def test_a_request_survives_its_worker(tmp_path):
    """SIGTERM to the worker mid-run saves the run and puts the request back in the queue; a worker killed
    outright leaves it running with a dead pid.  Either way the next worker resumes the same run to
    the end (one run directory, complete)."""
    r = requests.submit(tmp_path, LONG, label="long")
    w = worker(tmp_path)
    wait_state(tmp_path, r.id, ("running",), check=progressed(tmp_path))
    w.send_signal(signal.SIGTERM)
    assert w.wait(120) == 0
    back = requests.read(tmp_path, r.id)
    assert back.state == "queued" and back.extra["resume"] and back.run
    w = worker(tmp_path)
    wait_state(tmp_path, r.id, ("running",), check=lambda x: x.pid is not None and x.pid != os.getpid())
    time.sleep(0.5)
    w.kill()
    w.wait(60)
    assert requests.read(tmp_path, r.id).state == "running"  # its worker is gone without a word
    out = subprocess.run([sys.executable, "-m", "engine.cli", "serve", "--store", str(tmp_path), "--once"], cwd=ROOT,
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr
    done = requests.read(tmp_path, r.id)
    assert done.state == "done" and done.run == back.run
    cat = Store(tmp_path).catalogue()
    assert len(cat) == 1 and cat.status.iloc[0] == "complete"


def test_an_internal_error_fails_the_request_and_the_worker_goes_on(tmp_path, monkeypatch):
    """A bug in the run (here the runner raising a RuntimeError) marks that request failed with the error's
    type and first line, and the worker goes on with the next request."""
    from engine import runner, service

    broken = requests.submit(tmp_path, TINY, label="broken")
    fine = requests.submit(tmp_path, TINY, label="fine")
    real = runner.run
    calls = []

    def run(st, store, **kw):
        calls.append(kw["label"])
        if kw["label"] == "broken":
            raise RuntimeError("something no request can cause\nsecond line")
        return real(st, store, **kw)

    monkeypatch.setattr(runner, "run", run)
    assert service.serve(tmp_path, once=True) == 0
    failed = requests.read(tmp_path, broken.id)
    assert failed.state == "failed" and failed.message.startswith("RuntimeError: something no request can cause (an")
    assert requests.read(tmp_path, fine.id).state == "done" and calls == ["broken", "fine"]


def test_a_worker_with_a_scheduler_runs_the_request_on_that_dask_cluster(tmp_path):
    """`threebody serve --scheduler ADDRESS` (what `threebody dashboard --scheduler` starts): the request's
    chunks go to the user's Dask cluster (a real LocalCluster of worker processes here), the run is
    stored as any other and its manifest counts the traffic to the cluster."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        r = requests.submit(tmp_path, TINY, label="on the cluster", origin="test")
        out = subprocess.run([sys.executable, "-m", "engine.cli", "serve", "--store", str(tmp_path), "--once",
                              "--scheduler", cluster.scheduler_address], cwd=ROOT, capture_output=True, text=True,
                             timeout=600)
    assert out.returncode == 0 and "on the Dask cluster at tcp://" in out.stderr, out.stderr
    done = requests.read(tmp_path, r.id)
    assert done.state == "done"
    manifest = Store(tmp_path).manifest(*done.run.split("/"))
    assert manifest.status == "complete" and manifest.dask_traffic and manifest.dask_traffic["sent"] > 0
