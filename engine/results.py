"""What an integration leaves behind, as plain NumPy data: no Taichi here.

* :class:`Status` -- the per-trajectory outcome flags, each with the message a user reads.
* :data:`DIAG_COLUMNS` -- the kernel's running diagnostics, one column each.
* :class:`LaneLayout` -- how N trajectories sit in the device arrays: ``(n_iter, columns, lanes)``
  with trajectory ``i = it * lanes + l`` and the last iteration padded with copies of trajectory 0.
* :class:`EnsembleResult` -- final states, theta1, diagnostics and status of N trajectories.
* :class:`Checkpoint` -- the complete device state of one ensemble at a sample point (what a run
  writes after every time slice), with a per-trajectory view and the merge of a run's chunks.

The analysis layer (:mod:`engine.observables`, :mod:`engine.tables`, :mod:`engine.analysis`) depends
on this module, never on the kernels.
"""
from __future__ import annotations

import enum
import hashlib
import zipfile
from dataclasses import dataclass, field

import numpy as np


class Status(enum.IntFlag):
    """Outcome of one trajectory: 0 (``OK``) or a bit set.  Only ``OK`` trajectories enter statistics."""

    OK = 0
    NON_FINITE = 1
    UNDERSAMPLED = 2
    MOMENTUM_DRIFT = 4
    INACCURATE_ENERGY = 8

    @property
    def message(self) -> str:
        """What the flags mean, one clause per bit set."""
        if self == Status.OK:
            return "integrated normally"
        return "; ".join(text for bit, text in _MESSAGES.items() if self & bit)

    @classmethod
    def describe(cls, status: int) -> str:
        """The message of a stored status value (a bit set)."""
        return cls(int(status)).message


ENERGY_LIMIT = 0.1
"""An energy error above this fraction of E0 flags a trajectory (engine.results.Status.INACCURATE_ENERGY).
Why 10%: symplectic Euler conserves a modified energy, so its energy error oscillates, bounded, with a
relative amplitude of about omega dt / 2 for the fastest mode (omega = sqrt 3): 0.9% at the paper's
dt = 0.01 (0.5-2% measured), 8.7% at dt = 0.1 (7.65% measured: bounded, not flagged).  Above 10% the
step resolves the stretch mode worse than ten samples per period (omega dt > 0.2), on the way to the
instability at omega dt = 2, or the orbit passed a near-collision (dt = 1 at E = 0.3 gives 41%).  The flag
marks such failures; it is not an accuracy criterion: accuracy is chosen with dt, and energy_error_max
in the trajectories table (and the robustness studies) says what a dt gives."""
MOMENTUM_LIMIT = 1e-4
"""A drift of L or P above this flags a trajectory (engine.results.Status.MOMENTUM_DRIFT): a rigid rotation
L / I ~ 3e-5 rad per unit time, 0.15 rad over the paper's segment of 5000 (f64 drifts ~1e-12, f32 with
the projection ~5e-6)."""


_MESSAGES = {Status.NON_FINITE: "the state became NaN or infinite; excluded from statistics",
             Status.UNDERSAMPLED: "r12 turned by more than pi/2 between two sample points, so near r12 = 0 that "
                                  "the turn cannot be certified (theta1 may be off by 2 pi); use a smaller "
                                  "integrate.sample_stride (1 follows near-collisions)",
             Status.MOMENTUM_DRIFT: f"L or P drifted by more than {MOMENTUM_LIMIT:.0e}".replace("e-0", "e-") + " from its initial value "
                                    "(round-off; engine.kernels.diagnostics); excluded from statistics",
             Status.INACCURATE_ENERGY: f"the energy error exceeded {ENERGY_LIMIT:.0%} of E: the time step is too large "
                                       "for this energy (use a smaller integrate.dt); excluded from statistics"}

DIAG_COLUMNS = ("energy0", "energy_error_max", "angular_momentum_max", "linear_momentum_max", "angular_momentum0",
                "momentum0_x", "momentum0_y")
"""Diagnostics per trajectory: E at t = 0, the maxima of |E - E0|, |L - L0| and |P - P0| over the checks,
and L0, P0 (the values at t = 0; zero for every study)."""

DIAG_EVERY = 100
"""Sample points between two evaluations of the diagnostics (engine.ensemble.Ensemble's default)."""

STATE_COLUMNS = 12
"""x1, y1, x2, y2, x3, y3, then the six velocity components."""

SPHERE_DIAG_COLUMNS = ("energy0", "energy_error_max", "angular_momentum_max", "constraint_error_max",
                       "angular_momentum0_x", "angular_momentum0_y", "angular_momentum0_z")
"""Diagnostics per trajectory: E at t = 0, the maxima of |E - E0|, |J - J0| (the total angular momentum
vector about the centre) and ||x_i| - R| over the checks, and J0."""
SPHERE_STATE_COLUMNS = 18
"""On the sphere: x1, y1, z1, x2, y2, z2, x3, y3, z3, then the nine velocity components."""


def default_lanes(arch: str) -> int:
    """Trajectories per outer-loop iteration: 16 on the CPU (the kernel's SIMD loop over lanes: four
    AVX2 vectors of doubles, two of floats), 1 on a GPU (one trajectory per thread)."""
    return 16 if arch == "cpu" else 1


@dataclass(frozen=True)
class LaneLayout:
    """N trajectories in device arrays of shape (n_iter, columns, lanes): trajectory i is lane
    i % lanes of iteration i // lanes; the last iteration is padded with copies of trajectory 0."""

    n: int
    lanes: int

    @property
    def n_iter(self) -> int:
        return -(-self.n // self.lanes)

    @property
    def padded(self) -> int:
        return self.n_iter * self.lanes

    def pad(self, per_traj: np.ndarray) -> np.ndarray:
        """(n, ...) -> (padded, ...), the padding rows copies of row 0."""
        extra = self.padded - per_traj.shape[0]
        return np.concatenate([per_traj, np.repeat(per_traj[:1], extra, axis=0)]) if extra else per_traj

    def to_lanes(self, per_traj: np.ndarray) -> np.ndarray:
        """(padded, c) -> (n_iter, c, lanes); or any whole number of lane rows, (k lanes, c) -> (k, c, lanes)."""
        c = per_traj.shape[1]
        return np.ascontiguousarray(per_traj.reshape(-1, self.lanes, c).transpose(0, 2, 1))

    def from_lanes(self, arr: np.ndarray) -> np.ndarray:
        """(n_iter, c, lanes) -> (n, c), or (n_iter, lanes) -> (n,): padding dropped."""
        if arr.ndim == 2:
            return arr.reshape(-1)[: self.n]
        return arr.transpose(0, 2, 1).reshape(self.padded, -1)[: self.n]


@dataclass
class EnsembleResult:
    """What a run returns, as NumPy arrays over the N trajectories.

    ``status`` is a :class:`Status` bit set per trajectory; ``ok`` is ``status == 0``: only those
    trajectories enter statistics.  ``q`` and ``v`` (the final state) are None in the result a run's
    statistics are computed from once its final state is let go (:meth:`RunArrays.release_final_state`).
    """

    q: np.ndarray | None
    v: np.ndarray | None
    theta: np.ndarray
    energy0: np.ndarray
    energy_error_max: np.ndarray
    angular_momentum_max: np.ndarray
    linear_momentum_max: np.ndarray
    status: np.ndarray
    time: float
    steps: int
    samples: int

    @property
    def ok(self) -> np.ndarray:
        return self.status == Status.OK

    def diagnostics(self) -> dict[str, np.ndarray]:
        """The per-trajectory diagnostics of the trajectories table, by column."""
        return {"energy_error_max": self.energy_error_max, "angular_momentum_max": self.angular_momentum_max,
                "linear_momentum_max": self.linear_momentum_max}

    @classmethod
    def from_arrays(cls, state: np.ndarray | None, theta: np.ndarray, diag: np.ndarray, status: np.ndarray,
                    samples: int, sample_stride: int, dt: float) -> "EnsembleResult":
        """From per-trajectory state (N, 12; None: q and v None), theta (N,), diagnostics (N, 4) and status (N,)."""
        q, v = _final_state(state, 6)
        steps = samples * sample_stride
        return cls(q=q, v=v, theta=theta,
                   energy0=diag[:, 0], energy_error_max=diag[:, 1], angular_momentum_max=diag[:, 2],
                   linear_momentum_max=diag[:, 3], status=status, time=steps * dt, steps=steps, samples=samples)


@dataclass
class SphereResult:
    """Final positions x and velocities v (N, 3, 3), theta (the orientation), the diagnostics and the
    status of N trajectories on the sphere of ``radius``; ``ok`` as for the plane (x and v None as q and v
    there)."""

    x: np.ndarray | None
    v: np.ndarray | None
    theta: np.ndarray
    energy0: np.ndarray
    energy_error_max: np.ndarray
    angular_momentum_max: np.ndarray
    constraint_error_max: np.ndarray
    status: np.ndarray
    radius: float
    time: float
    steps: int
    samples: int

    @property
    def ok(self) -> np.ndarray:
        return self.status == Status.OK

    def diagnostics(self) -> dict[str, np.ndarray]:
        """The per-trajectory diagnostics of the trajectories table, by column (|J - J0| as
        angular_momentum_max)."""
        return {"energy_error_max": self.energy_error_max, "angular_momentum_max": self.angular_momentum_max,
                "constraint_error_max": self.constraint_error_max}

    @classmethod
    def from_arrays(cls, state: np.ndarray | None, theta: np.ndarray, diag: np.ndarray, status: np.ndarray, samples: int,
                    sample_stride: int, dt: float, radius: float) -> "SphereResult":
        """From per-trajectory state (N, 18; None: x and v None), theta (N,), diagnostics (N, 7:
        SPHERE_DIAG_COLUMNS) and status."""
        x, v = _final_state(state, 9)
        steps = samples * sample_stride
        return cls(x=x, v=v, theta=theta, energy0=diag[:, 0],
                   energy_error_max=diag[:, 1], angular_momentum_max=diag[:, 2], constraint_error_max=diag[:, 3],
                   status=status, radius=radius, time=steps * dt, steps=steps, samples=samples)


def _final_state(state: np.ndarray | None, half: int) -> tuple:
    """Positions and velocities (N, 3, half / 3) in f64 from a state (N, 2 * half), or (None, None)."""
    if state is None:
        return None, None
    state = state.astype(np.float64, copy=False)
    return state[:, :half].reshape(-1, 3, half // 3), state[:, half:].reshape(-1, 3, half // 3)


CROSSING_COLUMNS = ("trajectory", "time", "w1", "w2", "w3", "p1", "p2", "p3")
"""One Poincare crossing: trajectory index, time, shape w and reduced momenta p = w'/(2|w|)."""


@dataclass
class Checkpoint:
    """The complete state of one ensemble after ``samples`` sample points, bit for bit.

    Device arrays in the lane layout (``state`` (n_iter, 12, lanes) in the run's precision, ``theta``,
    ``diag``, ``status``, ``acc`` in f64), then what the host drained so far, by observable: ``drained``
    (a kept series (N, points, 7); the Poincare crossings, rows of :data:`CROSSING_COLUMNS` with
    trajectory indices local to the ensemble) and ``dropped`` (the records not kept, where an observable
    counts them).
    """

    state: np.ndarray
    theta: np.ndarray
    diag: np.ndarray
    status: np.ndarray
    acc: np.ndarray
    samples: int
    drained: dict = field(default_factory=dict)
    dropped: dict = field(default_factory=dict)

    DEVICE = ("state", "theta", "diag", "status", "acc")

    def checksum(self, owner: str = "") -> bytes:
        """SHA-256 over every array (dtype, shape and bytes, in a fixed order), the two counters and
        ``owner`` (the run's fingerprint and the chunk index), so a checkpoint copied onto another
        chunk's or another study's file fails its check."""
        h = hashlib.sha256()
        arrays = [(name, getattr(self, name)) for name in self.DEVICE] + [(f"drained:{k}", self.drained[k])
                                                                        for k in sorted(self.drained)]
        for name, a in arrays:
            a = np.ascontiguousarray(a)
            h.update(f"{name}:{a.dtype.str}:{a.shape};".encode())
            h.update(a.data)
        dropped = ",".join(f"{k}={self.dropped[k]}" for k in sorted(self.dropped))
        h.update(f"samples:{self.samples};dropped:{dropped};owner:{owner}".encode())
        return h.digest()

    def write(self, f, owner: str = "") -> None:
        """Write as .npz to the binary file object ``f`` (streamed: no copy of the whole in memory), with
        its ``owner`` (:func:`checkpoint_owner`) and :meth:`checksum`."""
        np.savez(f, **{k: getattr(self, k) for k in self.DEVICE}, samples=np.array(self.samples),
                 **{f"drained_{k}": v for k, v in self.drained.items()},
                 **{f"dropped_{k}": np.array(v) for k, v in self.dropped.items()},
                 owner=np.array(owner), checksum=np.frombuffer(self.checksum(owner), np.uint8))

    @classmethod
    def load(cls, path, owner: str = "") -> "Checkpoint":
        """Read a checkpoint written for ``owner``.  DamagedCheckpoint if it cannot be read whole
        (truncated, not an .npz, a missing array), belongs to another chunk or study (or was written by a
        version that kept no owner, before 2026-12-18), or its checksum does not match its contents; ValueError if it holds another number of diagnostics columns than
        DIAG_COLUMNS (written by an earlier version: L0 and P0 were added on 2026-12-14)."""
        try:
            with np.load(path) as z:
                ckpt = cls(**{k: z[k] for k in cls.DEVICE}, samples=int(z["samples"]),
                           drained={k[8:]: z[k] for k in z.files if k.startswith("drained_")},
                           dropped={k[8:]: int(z[k]) for k in z.files if k.startswith("dropped_")})
                stored = bytes(z["checksum"]) if "checksum" in z.files else None
                written_for = str(z["owner"]) if "owner" in z.files else None
        except (zipfile.BadZipFile, EOFError, KeyError, OSError, ValueError) as e:
            raise DamagedCheckpoint(f"{path}: damaged checkpoint ({type(e).__name__}: {e})") from None
        if ckpt.diag.ndim != 3 or ckpt.diag.shape[1] != len(DIAG_COLUMNS):
            raise ValueError(f"{path}: checkpoint has {ckpt.diag.shape[1:2]} diagnostics columns, this version "
                             f"{len(DIAG_COLUMNS)}: it was written by an earlier version; resume it with that "
                             "version or start the run again")
        if written_for != owner:
            raise DamagedCheckpoint(f"{path}: checkpoint of {written_for or 'an unnamed chunk'}, not of {owner}")
        if stored != ckpt.checksum(owner):
            raise DamagedCheckpoint(f"{path}: damaged checkpoint (its checksum does not match its contents)")
        return ckpt

    def check_shape(self, n_trajectories: int, n_acc: int, max_samples: int, path="checkpoint",
                    sphere: bool = False) -> None:
        """DamagedCheckpoint unless the arrays hold ``n_trajectories`` in one lane layout with ``n_acc``
        accumulator columns (and the state and diagnostics of the plane, or of the ``sphere``), at no more
        than ``max_samples`` sample points."""
        n_iter, lanes = self.theta.shape if self.theta.ndim == 2 else (0, 0)
        rows, diag = (SPHERE_STATE_COLUMNS, SPHERE_DIAG_COLUMNS) if sphere else (STATE_COLUMNS, DIAG_COLUMNS)
        want = {"state": (n_iter, rows, lanes), "theta": (n_iter, lanes), "diag": (n_iter, len(diag), lanes),
                "status": (n_iter, lanes), "acc": (n_iter, n_acc, lanes)}
        bad = [f"{k} {getattr(self, k).shape} (expected {v})" for k, v in want.items() if getattr(self, k).shape != v]
        if lanes == 0 or not (n_iter - 1) * lanes < n_trajectories <= n_iter * lanes:
            bad.append(f"{n_iter} x {lanes} slots for {n_trajectories} trajectories")
        if not 0 <= self.samples <= max_samples:
            bad.append(f"sample {self.samples} of {max_samples}")
        if bad:
            raise DamagedCheckpoint(f"{path}: checkpoint of another shape: {'; '.join(bad)}")

    @property
    def lanes(self) -> int:
        return self.theta.shape[1]


COPY_BLOCK_BYTES = 1 << 26
"""Bytes of device state copied to the run's per-trajectory arrays at a time (engine.results.RunArrays)."""


def block_iterations(device: dict) -> int:
    """Outer-loop iterations of the lane layout per copy block: :data:`COPY_BLOCK_BYTES` of the arrays in
    ``device`` (name -> array or Taichi ndarray, first axis the iterations), at least one."""
    row_bytes = sum(8 * int(np.prod(a.shape[1:])) for a in device.values())
    return max(1, COPY_BLOCK_BYTES // row_bytes)


def checkpoint_owner(fingerprint: str | None, chunk: int) -> str:
    """The identity a chunk's checkpoint is written for: the study's fingerprint and the chunk index."""
    return f"study {fingerprint}, chunk {chunk}"


class DamagedCheckpoint(ValueError):
    """A checkpoint file that cannot be trusted; the run recomputes its chunk from the start."""


class RunArrays:
    """Per-trajectory arrays of a whole run, filled chunk by chunk from checkpoints: ``state`` (N, 12),
    ``theta`` (N,), ``diag`` (N, len(DIAG_COLUMNS)), ``status`` (N,), ``acc`` (N, columns) in the run's standard
    accumulator layout; on a sphere of ``radius`` (not None) the state is (N, 18) and the diagnostics
    SPHERE_DIAG_COLUMNS.  A chunk is copied block by block (engine.ensemble.DeviceEnsemble.copy_into), so at
    most one block of it is held transposed."""

    def __init__(self, n: int, n_acc: int, radius: float | None = None):
        self.n, self.radius = n, radius
        self.state = np.zeros((n, STATE_COLUMNS if radius is None else SPHERE_STATE_COLUMNS))
        self.theta = np.zeros(n)
        self.diag = np.zeros((n, len(DIAG_COLUMNS if radius is None else SPHERE_DIAG_COLUMNS)))
        self.status = np.zeros(n, dtype=np.int32)
        self.acc = np.zeros((n, max(1, n_acc)))

    def add(self, trajectories: np.ndarray, ckpt: Checkpoint, columns: np.ndarray | None = None) -> None:
        """Copy a chunk holding run trajectories ``trajectories`` (in its order) from its checkpoint, in
        blocks of :data:`COPY_BLOCK_BYTES`; ``columns`` picks and orders its accumulator columns (None: all)."""
        device = {k: getattr(ckpt, k) for k in Checkpoint.DEVICE}
        step = block_iterations(device)
        for it0 in range(0, device["theta"].shape[0], step):
            self.add_block(trajectories, it0, {k: a[it0:it0 + step] for k, a in device.items()}, columns)

    def add_block(self, trajectories: np.ndarray, it0: int, block: dict, columns: np.ndarray | None = None) -> None:
        """Copy iterations it0 .. it0 + b of a chunk's device arrays in the lane layout (``block``: state,
        theta, diag, status, acc, each (b, ..., lanes)); chunk trajectory i = it * lanes + l is run
        trajectory ``trajectories[i]``.  Each array of the block is put in trajectory order (one copy of
        the block) and written at once, as a slice where the trajectories are consecutive (a chunk of a
        run without a kept series: 10^6 rows in 0.2 s instead of 2.5 s scattered lane by lane)."""
        b, lanes = block["theta"].shape
        rows = trajectories[it0 * lanes:(it0 + b) * lanes]
        k = rows.size
        if k and rows[-1] - rows[0] == k - 1 and np.all(np.diff(rows) == 1):
            rows = slice(int(rows[0]), int(rows[0]) + k)
        for name in ("state", "theta", "diag", "status", "acc"):
            part = block[name]
            part = (part.reshape(b * lanes) if part.ndim == 2 else part.transpose(0, 2, 1).reshape(b * lanes, -1))[:k]
            getattr(self, name)[rows] = part if name != "acc" or columns is None else part[:, columns]

    @classmethod
    def adopt(cls, device: dict, n: int, radius: float | None = None) -> "RunArrays | None":
        """A whole run's arrays made of its device state without a copy: ``device`` (name -> array in the
        lane layout, the names of Checkpoint.DEVICE) holds the run's n trajectories in run order and the
        run's accumulator layout; each array's memory is re-laid in trajectory order
        (:func:`in_trajectory_order`) and taken over, so ``device`` must not be read in the lane layout
        again.  The state keeps the run's precision (``result`` gives f64).  None, with nothing changed,
        where an array is not writable C-contiguous memory (a read-only buffer a cluster sent)."""
        if not all(a.flags.c_contiguous and a.flags.writeable for a in device.values()):
            return None
        arrays = cls.__new__(cls)
        arrays.n, arrays.radius = n, radius
        for name in Checkpoint.DEVICE:
            setattr(arrays, name, in_trajectory_order(device[name], n))
        return arrays

    def rows(self, trajectories: slice | np.ndarray) -> "RunArrays":
        """The arrays but the final state (``state`` None: no table holds it) of some of the run's
        trajectories, in the order given: views where ``trajectories`` is a slice, copies of those rows
        where it is an index array (engine.finishing: the tables of the groups a finished chunk completed)."""
        part = RunArrays.__new__(RunArrays)
        part.radius, part.state = self.radius, None
        for name in ("theta", "diag", "status", "acc"):
            setattr(part, name, getattr(self, name)[trajectories])
        part.n = part.theta.shape[0]
        return part

    def release_final_state(self) -> None:
        """Let the final positions and velocities go (``state`` None; :meth:`result`'s q and v then None):
        no table holds them, so a run drops them before its statistics (the 1e6-cell map: the state's
        96 MB of device memory, adopted, freed at the fits' peak).  The caller collects the garbage where
        the state was a released ensemble's memory (its Taichi array sits in a reference cycle)."""
        self.state = None

    def result(self, samples: int, sample_stride: int, dt: float) -> "EnsembleResult | SphereResult":
        if self.radius is not None:
            return SphereResult.from_arrays(self.state, self.theta, self.diag, self.status, samples, sample_stride, dt,
                                            self.radius)
        return EnsembleResult.from_arrays(self.state, self.theta, self.diag, self.status, samples, sample_stride, dt)


def in_trajectory_order(a: np.ndarray, n: int) -> np.ndarray:
    """Re-lay a lane-layout array in its own memory as rows of trajectories, and return the (n, c)
    view ((n,) for an (n_iter, lanes) array, already in trajectory order): iteration it's (c, lanes)
    block becomes lanes rows of c, so trajectory i = it * lanes + l is row i.  ``a`` (n_iter, c, lanes)
    must be C-contiguous and writable; it is not in the lane layout afterwards.  The work goes
    :data:`COPY_BLOCK_BYTES` of iterations at a time, so one block is the only temporary (432 MB in 0.36 s
    on the 2-core EPYC, where a copy needs a second 432 MB)."""
    if a.ndim == 2:
        return a.reshape(-1)[:n]
    n_iter, c, lanes = a.shape
    rows = a.reshape(n_iter, c * lanes)  # a view: ``a`` is C-contiguous
    step = max(1, COPY_BLOCK_BYTES // max(1, rows.itemsize * c * lanes))
    for it0 in range(0, n_iter, step):
        block = rows[it0:it0 + step]
        block[...] = np.ascontiguousarray(block.reshape(-1, c, lanes).transpose(0, 2, 1)).reshape(block.shape)
    return a.reshape(n_iter * lanes, c)[:n]
