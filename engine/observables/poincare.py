"""Poincare sections in Birkhoff coordinates (SI "Poincare sections").

The kernel records every upward crossing of the surface w[surface] = value (default: dw3 = 0, the
equilibrium's w3 crossed upward), refined between sample points by cubic Hermite interpolation
(engine.kernels.poincare), as rows (trajectory, time, w1, w2, w3, p1, p2, p3) in a device buffer of
``capacity`` rows per launch; an ensemble keeps at most ``max_points`` of them and counts the rest.
Launches are kept short enough for the buffer assuming at most one crossing per ``min_interval``
samples per trajectory (w3 oscillates with period ~3.6, ~36 samples at the default interval 0.1).

Birkhoff coordinates, for the linearised reduced system about w_eq = (0, 0, 2) with mode energies
H_l = 2 dp_l^2 + omega_l^2 dw_l^2 / 8 (omega = sqrt(3/2), sqrt(3/2), sqrt 3):

    I_l = H_l / omega_l,      phi_l = atan2(-4 dp_l / omega_l, dw_l),

so that dw_l = A cos(omega t + phi), dp_l = -(A omega / 4) sin(omega t + phi) has phi_l = omega t + phi.
The SI prints I_l = (dw_l / (4 sqrt(2/omega_l)))^2 + (dp_l / sqrt(omega_l/8))^2, whose dw and dp weights
are not those of its own H_red: we treat that as a typo (docs/poincare.md).  Then J1 = I1, J2 = I1 + I2,
J3 = I3, psi1 = phi1 - phi2, psi2 = phi2, psi3 = phi3, angles in [0, 2 pi).  psi1 in (0, pi) and
(pi, 2 pi) are the two rotation senses.  Reflected states (w3 < 0, reachable above E = 2/3) are folded
into the w3 > 0 hemisphere by the mirror reflection (w3, p3) -> (-w3, -p3) and flagged ``reflected``.
"""
from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
import pandas as pd
from pydantic import Field

from ..model import Parameters, equilibrium_shape, shape_modes
from ..results import CROSSING_COLUMNS
from .base import Observable, Readout

BYTES_PER_CROSSING = 320
"""Host memory per kept crossing (8 float64 each in the live ensemble's list and the checkpoint while
running; in the merged and the sorted array when the table is written; measured 312 B with 3.3e6
crossings), used by the memory check."""


class PoincareConfig(Observable):
    name: ClassVar[str] = "poincare"
    drains: ClassVar[bool] = True
    surface: Literal["w1", "w2", "w3"] = "w3"
    value: float | None = Field(default=None, description="crossing value; default the equilibrium's (dw = 0)")
    capacity: int = Field(default=1 << 20, ge=16, le=1 << 27, description="device buffer (crossings per launch)")
    max_points: int = Field(default=2_000_000, ge=0, le=2**31 - 1, description="crossings kept per ensemble (a run's chunk); "
                            "more are counted as dropped")
    until: float | None = Field(default=None, gt=0, description="keep the crossings up to this time (default: all, "
                                "up to max_points); later ones are not kept and not counted as dropped")
    min_interval: int = Field(default=10, ge=1, le=10**6, description="samples between two crossings of one trajectory, "
                              "at least (sizes the launches)")

    @property
    def axis(self) -> int:
        return int(self.surface[1]) - 1

    def drained_table(self, parts, run, params, sample_dt: float):
        """The poincare table of a run from what each chunk drained (:func:`run_crossings`)."""
        return run_crossings(parts, run, params)

    def build(self, sample_dt, params):
        from ..kernels.poincare import Crossings

        value = float(equilibrium_shape(params)[self.axis]) if self.value is None else float(self.value)
        return Crossings(self.axis, value, self.capacity, self.max_points, self.min_interval, self.until)

    def readout(self, kernel, acc, result, sample_dt):
        return Readout()  # the crossings are drained to the host: see crossings_table()


def birkhoff(w: np.ndarray, p: np.ndarray, params: Parameters | None = None) -> pd.DataFrame:
    """Birkhoff coordinates of states (w, p), arrays (n, 3)."""
    sm = shape_modes(params or Parameters())
    w, p = np.array(w, float), np.array(p, float)
    reflected = w[:, 2] < 0
    w[reflected, 2] *= -1
    p[reflected, 2] *= -1
    dw, dp, om = w - sm.w_eq, p, sm.frequencies
    action = (2 * dp**2 + om**2 * dw**2 / 8) / om
    angle = np.mod(np.arctan2(-4 * dp / om, dw), 2 * np.pi)
    j1, j2, j3 = action[:, 0], action[:, 0] + action[:, 1], action[:, 2]
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(j2 > 0, j1 / j2, np.nan)
    return pd.DataFrame({"J1": j1, "J2": j2, "J3": j3, "J1_over_J2": ratio,
                         "psi1": np.mod(angle[:, 0] - angle[:, 1], 2 * np.pi), "psi2": angle[:, 1],
                         "psi3": angle[:, 2], "reflected": reflected})


ROWS_PER_PART = 1 << 21
"""Crossings converted to Birkhoff coordinates and written per Parquet row group (bounds the memory)."""


def crossings_table(points: np.ndarray, params: Parameters | None = None) -> pd.DataFrame:
    """Kernel crossing rows (trajectory, time, w1..w3, p1..p3) -> a table with Birkhoff coordinates."""
    df = pd.DataFrame(points, columns=list(CROSSING_COLUMNS))
    df["trajectory"] = df["trajectory"].astype(np.int64)
    b = birkhoff(points[:, 2:5], points[:, 5:8], params)
    return pd.concat([df, b], axis=1)


def run_crossings(parts, run, params):
    """The poincare table of a run in parts of ROWS_PER_PART crossings: ``parts`` [(the chunk's run
    trajectory indices, its crossing rows with chunk-local trajectory indices)] become rows with run
    trajectory ids, sorted by trajectory and time, with Birkhoff coordinates and each trajectory's group,
    replica and energy (``run``: the run's engine.plan.Plan)."""
    rows = [np.column_stack([trajectories[pts[:, 0].astype(int)], pts[:, 1:]]) for trajectories, pts in parts if pts.size]
    pts = np.concatenate(rows) if rows else np.zeros((0, len(CROSSING_COLUMNS)))
    del rows
    pts = pts[np.lexsort((pts[:, 1], pts[:, 0]))]
    for start in range(0, max(1, len(pts)), ROWS_PER_PART):
        table = crossings_table(pts[start: start + ROWS_PER_PART], params)
        idx = table.trajectory.to_numpy()
        table.insert(1, "group", run.group[idx])
        table.insert(2, "replica", run.replica[idx])
        table.insert(3, "energy", run.energy[idx])
        yield table
