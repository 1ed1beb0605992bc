"""Replay one stored trajectory exactly: the study that re-integrates its initial state with a kept series
(docs/dashboard.md, the Replay page), and the comparison of the replay with the stored run.  No Taichi
here: the dashboard builds the study and queues it (engine.requests); the worker runs it.

The run's plan (engine.plan) is rebuilt from the study its manifest keeps -- the initial states are a
deterministic function of the study -- and the state of trajectory (group, replica) is written into an
``explicit`` study with every number in full (a float's repr reads back to the same bits), beside the
Lyapunov shadow the run gave it: that one was drawn for the trajectory's whole chunk, lanes padded
(engine.initial.shadow), so it is copied, not drawn again.  The replay keeps the run's model,
integration and observables and adds ``[observe.series]`` for its one trajectory, every sample point up
to REPLAY_POINTS of them.  Each trajectory's arithmetic is its own lane's, so every per-trajectory
statistic (its row of the trajectories table, its crossings) equals the stored one to the bit on the
same arch and precision (tests/test_orbit_replay.py).
"""
from __future__ import annotations

import copy
import math

import numpy as np
import pandas as pd
import tomli_w

from . import initial
from . import plan as plan_mod
from . import study as study_mod
from .explore import without_none
from .results import LaneLayout, default_lanes

REPLAY_ORIGIN = "dashboard: replay"
"""The ``origin`` of the requests made by "replay this orbit" (the replay page finds its requests by it)."""
REPLAY_POINTS = 100_000
"""Points of the replay's kept series at most: every sample point up to this many, else every k-th."""


def replay_study(study: dict, group: int, replica: int, source: str, force: str | None = None) -> tuple[str, str]:
    """(study TOML, label) of the replay of trajectory (``group``, ``replica``) of the run whose study (as
    its manifest keeps it, engine.store.Manifest.study) is ``study``; ``source`` (STUDY/RUN_ID) names it,
    ``force`` is the form of the force the run recorded (engine.store.Manifest.force), which the replay
    states where the study asked for ``auto``.  ValueError if the run has no such trajectory."""
    st = study_mod.parse(copy.deepcopy(study), source=source)
    if st.integrate.force == "auto" and force is None:
        raise ValueError(f"{source} asked for integrate.force = \"auto\"; replaying it needs the form its manifest records")
    plan = plan_mod.plan(st, source, memory_check=False, force=force)  # planned (and run) already; no Taichi here
    hit = np.flatnonzero((plan.group == int(group)) & (plan.replica == int(replica)))
    if not hit.size:
        raise ValueError(f"{source} has no trajectory of group {group}, replica {replica} "
                         f"({len(plan.groups)} groups x {st.initial.replicas} replicas)")
    k = int(hit[0])
    d = copy.deepcopy(without_none(study))
    ini = {"family": "explicit", "states": [_numbers(plan.q[k], plan.v[k])], "replicas": 1,
           "allow_collisions": st.initial.allow_collisions, "seed": st.initial.seed}
    cfg = st.observe_config()
    if cfg.lyapunov is not None:
        chunk = next(c for c in plan.chunks if k in c.trajectories)
        j = int(np.flatnonzero(chunk.trajectories == k)[0])
        layout = LaneLayout(len(chunk.trajectories), default_lanes(st.integrate.arch))
        qs, vs = initial.shadow(st.params(), chunk.q[j:j + 1], chunk.v[j:j + 1], cfg.lyapunov.d0,  # its row's alone
                                seed=chunk.seed + chunk.index, first=j, total=layout.padded)
        ini["shadows"] = [_numbers(qs[0], vs[0])]
    d["initial"] = ini
    d.setdefault("integrate", {})["force"] = plan.integration.force  # auto as the run resolved it
    if cfg.rotation is not None:  # on by itself at L != 0 (engine.study.Study.observe_config): stated, the states carry L
        d.setdefault("observe", {})["rotation"] = without_none(cfg.rotation.model_dump(mode="json"))
    it = st.integrate
    every = max(1, math.ceil(it.n_steps / it.sample_stride / REPLAY_POINTS))
    d.setdefault("observe", {})["series"] = {"stride": every * it.sample_dt, "groups": 1, "replicas": 1}
    name = d["study"]["name"]
    d["study"] = {"name": "replay", "description": f"replay of {source}: group {group}, replica {replica} "
                  f"(the stored initial state, every {every} sample point(s))"}
    label = f"replay of {name}, group {group}, replica {replica}"
    return "# one stored trajectory replayed exactly, from the dashboard (engine.orbit_replay)\n" + tomli_w.dumps(d), label


def _numbers(q: np.ndarray, v: np.ndarray) -> list[float]:
    return [float(x) for x in np.concatenate([np.asarray(q).reshape(6), np.asarray(v).reshape(6)])]


def same_bits(a, b) -> bool:
    """Whether two values are the same number to the bit (both NaN counts as the same)."""
    try:
        x, y = float(a), float(b)
    except (TypeError, ValueError):
        return a == b
    return (math.isnan(x) and math.isnan(y)) or np.float64(x).tobytes() == np.float64(y).tobytes()


def compare(stored: pd.Series, replayed: pd.Series) -> pd.DataFrame:
    """Column by column, the stored trajectory's row against the replay's: ``stored``, ``replayed``,
    ``same`` (to the bit), ``difference`` (replayed - stored, where numeric).  The columns both rows have,
    but the bookkeeping ones (group, replica, and the replay's own indices)."""
    keys = [c for c in stored.index if c in replayed.index and c not in ("group", "replica", "trajectory")]
    rows = []
    for c in keys:
        a, b = stored[c], replayed[c]
        try:
            diff = float(b) - float(a)
        except (TypeError, ValueError):
            diff = np.nan
        rows.append({"column": c, "stored": a, "replayed": b, "same": same_bits(a, b), "difference": diff})
    return pd.DataFrame(rows, columns=["column", "stored", "replayed", "same", "difference"])
