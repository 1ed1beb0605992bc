"""The worker behind the dashboard: runs the store's requests (engine.requests) one at a time, in a
long-lived process that keeps Taichi initialised and its kernels compiled, so a small request answers
in about a second instead of after a fresh process start (benchmarks/RESULTS.md).

``threebody serve STORE`` runs it (``threebody dashboard`` starts one beside the app unless told not
to); with ``--scheduler ADDRESS`` it hands each request's chunks to the user's Dask cluster.  Each request's study is parsed from its stored text and handed to the ordinary runner
(engine.runner.run) with the request's label; its run is stored like any other.  A cancel asked while
it runs stops it after the current slice (``interrupted``, resumable); SIGTERM or Ctrl-C does the same
and puts the request back in the queue to be resumed by the next worker, which also takes back the
requests of a worker that died (``running`` with a pid that no longer exists).
"""
from __future__ import annotations

import os
import sys
import time
import traceback
from pathlib import Path

from . import requests
from .errors import BackendError, RunError, StoreError
from .study import StudyError

POLL_S = 0.2
"""Seconds between looks at the queue while idle."""


def _alive(pid: int | None) -> bool:
    if not pid:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def recover(root: Path) -> list[str]:
    """Requests left ``running`` by a worker that is gone go back to the queue (to be resumed where they
    have a run); returns their ids."""
    back = []
    for r in requests.all_requests(root):
        if r.state == "running" and not _alive(r.pid):
            requests.update(root, r.id, state="queued", pid=None, extra=dict(r.extra, resume=r.run is not None))
            back.append(r.id)
    return back


def next_request(root: Path) -> requests.Request | None:
    """The oldest queued request, claimed for this worker (a claim file made with O_EXCL, so two
    workers on one store never run the same request)."""
    for r in requests.all_requests(root):
        if r.state != "queued":
            continue
        claim = requests.folder(root) / r.id / f"claim-{r.extra.get('claims', 0)}"
        try:
            os.close(os.open(claim, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        except FileExistsError:
            continue
        return requests.update(root, r.id, state="running", pid=os.getpid(), started=requests.now(),
                               extra=dict(r.extra, claims=r.extra.get("claims", 0) + 1))
    return None


def _ref(run_dir: Path) -> str:
    """STUDY/RUN_ID of a run directory."""
    return f"{run_dir.parent.name}/{run_dir.name}"


def run_request(root: Path, request: requests.Request, scheduler: str | None = None) -> requests.Request:
    """Run one claimed request to its end state (its chunks on the Dask cluster at ``scheduler`` if given)."""
    from . import runner, study as study_mod
    from .store import Store

    store = Store(root)

    def started(path: Path):
        requests.update(root, request.id, run=_ref(path))

    try:
        text = requests.study_text(root, request.id)
        st = study_mod.parse(study_mod.tomllib.loads(text), source=f"request {request.id}")
        path = runner.run(st, store, source=f"request {request.id}", study_text=text, label=request.label,
                          progress=False, resume=bool(request.extra.get("resume")), on_start=started, scheduler=scheduler,
                          should_stop=lambda: requests.cancel_asked(root, request.id))
    except runner.Interrupted:
        if requests.cancel_asked(root, request.id):
            return requests.update(root, request.id, state="interrupted", pid=None, finished=requests.now(),
                                   message="cancelled: the run is saved at its last checkpoint (threebody run --resume)")
        extra = requests.read(root, request.id).extra
        requests.update(root, request.id, state="queued", pid=None, extra=dict(extra, resume=True))
        raise
    except (StudyError, StoreError, RunError, BackendError, ValueError) as e:
        return requests.update(root, request.id, state="failed", pid=None, finished=requests.now(),
                               message=str(e).splitlines()[0] if str(e) else type(e).__name__)
    except Exception as e:  # a bug, not the request's fault: said, and the worker goes on with the queue
        traceback.print_exc()
        first = str(e).splitlines()[0] if str(e) else ""
        return requests.update(root, request.id, state="failed", pid=None, finished=requests.now(),
                               message=f"{type(e).__name__}: {first} (an internal error: the worker's log has the traceback)")
    return requests.update(root, request.id, state="done", pid=None, finished=requests.now(),
                           run=_ref(path))


def serve(root: str | Path, once: bool = False, poll: float = POLL_S, scheduler: str | None = None) -> int:
    """Run requests until stopped (Ctrl-C, SIGTERM) or, with ``once``, until the queue is empty; with
    ``scheduler`` (a Dask address) each request's chunks run on that cluster (engine.executors), whose
    workers keep their kernels compiled between requests as this process does."""
    from . import runner

    root = Path(root)
    if not root.is_dir():
        raise StoreError(f"{root}: no such store")
    recover(root)
    where = f", on the Dask cluster at {scheduler}" if scheduler else ""
    print(f"threebody: serving requests of {root} (pid {os.getpid()}{where})", file=sys.stderr, flush=True)
    try:
        while True:
            request = next_request(root)
            if request is None:
                if once:
                    return 0
                time.sleep(poll)
                continue
            try:
                run_request(root, request, scheduler)
            except runner.Interrupted:  # a signal: the request waits for the next worker
                return 0
    except KeyboardInterrupt:
        return 0
