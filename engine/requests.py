"""Requests to compute, queued in the store for a worker (engine.service): how the dashboard explores.

A request is an ordinary study: its TOML text, validated by the same schema and bounds as a study file
(engine.study; refused with the same one-line message), plus a label saying where it came from.  It
lives in the store under ``.requests/<id>/``: ``study.toml`` (the text as submitted) and
``status.json`` (:class:`Request`), written atomically, so requests survive a restart of the dashboard
or of the worker.  Nothing from a request reaches a shell: the worker parses the text and hands the
study to the ordinary runner, whose run is then stored like any other, with the request's label.

States: ``queued`` -> ``running`` -> ``done`` (the run is complete), ``failed`` (with the message),
``interrupted`` (cancelled while running, or its worker died: the run is saved at its last
checkpoint and resumable with ``threebody run --resume``) or ``cancelled`` (before it started).

Limits (:data:`MAX_PENDING` queued or running requests, :data:`MAX_TRIANGLE_STEPS` per request)
refuse a request with a message saying which, before anything is written.

This module does not import Taichi: the dashboard uses it.
"""
from __future__ import annotations

import json
import time
import uuid
from dataclasses import asdict, dataclass, field
from pathlib import Path

from . import study as study_mod
from .errors import StoreError
from .store import atomic_write_json
from .study import StudyError

REQUESTS_DIR = ".requests"
MAX_PENDING = 8
"""Requests queued or running at once, at most."""
MAX_TRIANGLE_STEPS = 2e10
"""Triangle-steps (trajectories x steps, the Lyapunov shadow not counted) of one request at most: about
two minutes of this project's 2-core CPU; larger campaigns are study files run from a shell."""
STATES = ("queued", "running", "done", "failed", "interrupted", "cancelled")
PENDING = ("queued", "running")


class RequestRefused(StudyError):
    """A request beyond the limits (its study itself may be fine)."""


@dataclass
class Request:
    """One request's status: ``id``, the study name, its ``label`` and ``origin`` (where it came from:
    "dashboard: poincare click at ...", "cli"), ``state`` (one of STATES), ``submitted``, ``started`` and
    ``finished`` (ISO times), ``run`` (STUDY/RUN_ID once it has one), ``message`` (why it failed), the
    worker's ``pid`` while running."""

    id: str
    study: str
    label: str
    origin: str
    state: str = "queued"
    submitted: str = ""
    started: str | None = None
    finished: str | None = None
    run: str | None = None
    message: str | None = None
    pid: int | None = None
    triangle_steps: float = 0.0
    extra: dict = field(default_factory=dict)


def folder(root: str | Path) -> Path:
    return Path(root) / REQUESTS_DIR


def now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%S")


def read(root: str | Path, request_id: str) -> Request:
    path = folder(root) / request_id / "status.json"
    try:
        return Request(**json.loads(path.read_text()))
    except (OSError, ValueError, TypeError) as e:
        raise StoreError(f"request {request_id}: no readable status ({type(e).__name__})") from None


def write(root: str | Path, request: Request) -> None:
    atomic_write_json(folder(root) / request.id / "status.json", asdict(request))


def update(root: str | Path, request_id: str, **changes) -> Request:
    request = read(root, request_id)
    for key, value in changes.items():
        setattr(request, key, value)
    write(root, request)
    return request


def all_requests(root: str | Path) -> list[Request]:
    """Every request of the store, oldest first (unreadable ones left out)."""
    base = folder(root)
    out = []
    for d in sorted(base.iterdir()) if base.is_dir() else []:
        if d.is_dir() and (d / "status.json").exists():
            try:
                out.append(read(root, d.name))
            except StoreError:
                continue
    return sorted(out, key=lambda r: r.id)


def triangle_steps(st) -> float:
    """Trajectories x steps of a study, from its axes alone (nothing is built)."""
    return float(st.n_groups() * st.initial.replicas * st.integrate.n_steps)


def submit(root: str | Path, text: str, label: str = "", origin: str = "cli", extra: dict | None = None) -> Request:
    """Validate ``text`` as a study (StudyError, one line, as for a file) and queue it under ``label``
    (default: the study name), with ``extra`` (what the page that made it wants to find it by);
    RequestRefused if
    the store already has MAX_PENDING pending requests or the study is larger than MAX_TRIANGLE_STEPS."""
    if not Path(root).is_dir():
        raise StoreError(f"{root}: no such store")
    try:
        raw = study_mod.tomllib.loads(text)
    except study_mod.tomllib.TOMLDecodeError as e:
        raise StudyError(f"request: not valid TOML: {e}") from None
    st = study_mod.parse(raw, source="request")
    size = triangle_steps(st)
    if size > MAX_TRIANGLE_STEPS:
        raise RequestRefused(f"request: {size:.3g} triangle-steps is more than a request may ask "
                             f"({MAX_TRIANGLE_STEPS:.0e}); run a study this large from a shell (threebody run)")
    pending = [r for r in all_requests(root) if r.state in PENDING]
    if len(pending) >= MAX_PENDING:
        raise RequestRefused(f"request: {len(pending)} requests are already queued or running (at most "
                             f"{MAX_PENDING}); wait for one to finish or cancel one")
    ns = time.time_ns()  # ids sort in submission order (nanoseconds), the suffix keeps them apart
    request_id = time.strftime("%Y%m%d-%H%M%S", time.localtime(ns // 10**9)) + f"-{ns % 10**9:09d}-{uuid.uuid4().hex[:4]}"
    where = folder(root) / request_id
    where.mkdir(parents=True)
    (where / "study.toml").write_text(text, encoding="utf-8")
    request = Request(id=request_id, study=st.study.name, label=label or st.study.name, origin=origin, submitted=now(),
                      triangle_steps=size, extra=dict(extra or {}))
    write(root, request)
    return request


def cancel(root: str | Path, request_id: str) -> Request:
    """Cancel a request: a queued one is ``cancelled`` at once; a running one is asked to stop (its worker
    stops after the current slice, saves a checkpoint and marks it ``interrupted``)."""
    request = read(root, request_id)
    if request.state == "queued":
        return update(root, request_id, state="cancelled", finished=now())
    if request.state == "running":
        (folder(root) / request_id / "cancel").touch()
    return request


def cancel_asked(root: str | Path, request_id: str) -> bool:
    return (folder(root) / request_id / "cancel").exists()


def study_text(root: str | Path, request_id: str) -> str:
    return (folder(root) / request_id / "study.toml").read_text(encoding="utf-8")
