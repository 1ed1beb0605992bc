"""How well a run was integrated, read from its ``trajectories`` table (engine.tables.trajectories_table).

Per trajectory the kernel keeps the largest deviations from the initial values it saw at its
diagnostic checks (engine.results.DIAG_COLUMNS): ``energy_error_max`` = max |E(t) - E0|,
``angular_momentum_max`` = max |L(t) - L0| and ``linear_momentum_max`` = max |P(t) - P0|, and a
``status`` bit set (engine.results.Status) for the trajectories left out of every statistic.

* :func:`per_group` -- the worst of each over a group's replicas, the energy error relative to E0
  (what engine.results.ENERGY_LIMIT flags), how many were excluded and why.
* :func:`excluded` -- the excluded trajectories one per row, with the reason in words.

Symplectic integrators do not drift in energy: the error oscillates, bounded, with a relative
amplitude set by the step (about omega dt / 2 for symplectic Euler, omega = sqrt 3 the stretch mode;
engine.results.ENERGY_LIMIT), so the relative error is the number to compare across dt and
integrators.  L and P are conserved by the scheme itself; their drift is round-off (f64 ~1e-12, f32
with the projection ~5e-6) and flags a trajectory above engine.results.MOMENTUM_LIMIT.

>>> import pandas as pd
>>> t = pd.DataFrame({"group": [0, 0, 1], "replica": [0, 1, 0], "energy": [0.5, 0.5, 1.0],
...                   "energy_error_max": [0.004, 0.006, 0.2], "angular_momentum_max": [1e-13, 2e-13, 1e-12],
...                   "linear_momentum_max": [0.0, 0.0, 1e-14], "status": [0, 0, 8]})
>>> per_group(t)[["group", "energy_error_rel_max", "n_excluded"]].to_dict("list")
{'group': [0, 1], 'energy_error_rel_max': [0.012, 0.2], 'n_excluded': [0, 1]}
>>> excluded(t).status_flags.tolist()
['INACCURATE_ENERGY']
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from .results import Status

NEEDED = ("group", "energy", "energy_error_max", "angular_momentum_max", "linear_momentum_max", "status")
"""The columns of the trajectories table these functions read."""


def _check(trajectories: pd.DataFrame) -> None:
    missing = [c for c in NEEDED if c not in trajectories]
    if missing:
        raise ValueError(f"the trajectories table has no {', '.join(missing)} column (written by an older version?)")


def relative_energy_error(trajectories: pd.DataFrame) -> pd.Series:
    """max |E - E0| / |E0| per trajectory (NaN where E0 = 0)."""
    e0 = trajectories.energy.abs().where(trajectories.energy != 0)
    return trajectories.energy_error_max / e0


def flag_names(status: int) -> str:
    """The names of a status value's bits ("INACCURATE_ENERGY, MOMENTUM_DRIFT"), "" for OK."""
    return ", ".join(bit.name for bit in Status if int(status) & bit)


def per_group(trajectories: pd.DataFrame) -> pd.DataFrame:
    """One row per group: its energy (the median E0 of its replicas), ``n`` trajectories, the largest
    relative energy error over them (``energy_error_rel_max``) and the median (``..._median``), the
    largest L and P drifts, ``n_excluded`` and the flags that excluded them (``status_flags``)."""
    _check(trajectories)
    t = trajectories.assign(rel=relative_energy_error(trajectories), bad=trajectories.status != 0)
    g = t.groupby("group", sort=True)
    out = pd.DataFrame({"energy": g.energy.median(), "n": g.size(), "energy_error_rel_max": g.rel.max(),
                        "energy_error_rel_median": g.rel.median(), "angular_momentum_max": g.angular_momentum_max.max(),
                        "linear_momentum_max": g.linear_momentum_max.max(), "n_excluded": g.bad.sum().astype(int),
                        "status_any": g.status.agg(lambda s: int(np.bitwise_or.reduce(s.to_numpy(np.int64))))})
    out["status_flags"] = out.status_any.map(flag_names)
    return out.drop(columns="status_any").reset_index()


def excluded(trajectories: pd.DataFrame) -> pd.DataFrame:
    """The trajectories whose status is not OK: group, replica, energy, the relative energy error, the
    drifts, the flags by name and the reason in words (engine.results.Status.describe)."""
    _check(trajectories)
    bad = trajectories[trajectories.status != 0]
    cols = [c for c in ("group", "replica", "energy", "angular_momentum_max", "linear_momentum_max", "status") if c in bad]
    return bad[cols].assign(energy_error_rel_max=relative_energy_error(bad),
                            status_flags=bad.status.map(flag_names), reason=bad.status.map(Status.describe)
                            ).reset_index(drop=True)
