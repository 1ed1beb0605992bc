"""Poincare-section crossings, detected between sample points and refined by cubic Hermite interpolation.

The surface is w_axis = value crossed upward (default dw3 = 0: w3 = w3_eq with w3' > 0).  At each sample
point g = w_axis - value is compared with its value at the previous sample; on a sign change from
negative to non-negative the crossing is located on g(q(s)) by the Illinois method (regula falsi that
halves the retained end's value when the same end is kept twice; it keeps the bracket and converges
with order ~1.44, at most 16 iterations: crossings agree with 60 bisections to 5e-14), where q(s) is the
cubic Hermite interpolant of the positions between the two samples (values q0, q1, derivatives
h v0, h v1; h = sample interval), and the velocities v(s) are interpolated the same way with the
accelerations.  Interpolation error O(h^4): ~1e-7 at h = 0.1.  The shape w and reduced momenta
p = w'/(2w) of the interpolated state are appended to a bounded buffer with an atomic counter:
(trajectory index, time, w1, w2, w3, p1, p2, p3).  When the buffer is full the counter keeps counting,
so the host knows exactly how many crossings were dropped.  Birkhoff coordinates are computed on the
host (engine.observables.poincare: exact f64 atan2, which SPIR-V lacks).

Cost per sample point and trajectory: g (about 20 flops, vectorised over the lanes) and a compare; the
accelerations and the root search only where a crossing happened (one in ~36 samples at the default
section and sample interval).
"""
import taichi as ti

from .. import backend

from .layout import column, set_column, stored
from .observers import Drain, Observer

ROOT_ITERATIONS = 16

_copy_cache: dict = {}


def build_copy_rows():
    """``copy_rows(src, dst, n)``: the first n rows of one (rows, 8) f64 array into another, so the host
    reads back only the filled part of the crossing buffer (cost per crossing, not per buffer)."""
    key = backend.program_key()
    if key not in _copy_cache:
        arr = ti.types.ndarray(dtype=ti.f64, ndim=2)
        width = len(COLUMNS)

        @ti.kernel
        def copy_rows(src: arr, dst: arr, n: ti.i32):
            for i, c in ti.ndrange(n, width):
                dst[i, c] = src[i, c]

        _copy_cache[key] = copy_rows
    return _copy_cache[key]


COLUMNS = ("trajectory", "time", "w1", "w2", "w3", "p1", "p2", "p3")
"""One buffer row (engine.results.CROSSING_COLUMNS)."""


@ti.data_oriented
class Crossings(Observer):
    """The Poincare observer's device part: no accumulator columns, a crossing buffer of ``capacity``
    rows with an atomic counter (kernel arguments ``points`` and ``counter``), and the previous
    sample's state and g per lane in the kernel's local arrays.  Kernel hooks: :meth:`begin` (the
    Jacobi constants, once per iteration), :meth:`load` (a lane's starting state) and
    :meth:`at_sample` (detect and record the crossings since the previous sample).
    ``max_points``, ``until`` and ``min_interval`` are read by the host (engine.ensemble)."""

    records_crossings = True
    needs_drain = True
    n_columns = 0

    def __init__(self, axis: int, value: float, capacity: int, max_points: int, min_interval: int,
                 until: float | None = None):
        if axis not in (0, 1, 2):
            raise ValueError(f"poincare axis must be 0, 1 or 2 (w1, w2, w3); got {axis}")
        if capacity < 1 or max_points < 0 or min_interval < 1:
            raise ValueError("poincare capacity and min_interval must be >= 1 and max_points >= 0")
        self.axis, self.value, self.capacity = int(axis), float(value), int(capacity)
        self.max_points, self.min_interval = int(max_points), int(min_interval)
        self.until = None if until is None else float(until)

    @property
    def key(self):
        return ("poincare", self.axis, self.value, self.capacity)

    def drain(self, ensemble) -> "CrossingsDrain":
        return CrossingsDrain(self, ensemble)

    def compile_for(self, real, acceleration) -> None:
        """Specialise the hooks to the kernel's precision and force."""
        self.real = real
        self.jacobi_constants, self.g, self.check = make_crossing_funcs(real, self.axis, self.value, self.capacity,
                                                                  acceleration)

    def initial_columns(self, start):
        return {}

    @ti.func
    def sample(self, acc: ti.template(), it, k, th: ti.template(), q: ti.template()):
        pass  # crossings need the velocities: at_sample

    @ti.func
    def begin(self, p):
        return self.jacobi_constants(p)

    @ti.func
    def load(self, l, x, u, qp: ti.template(), vp: ti.template(), gp: ti.template(), jc):
        set_column(qp, l, x)
        set_column(vp, l, u)
        gp[l] = self.g(x, jc)

    @ti.func
    def at_sample(self, state: ti.template(), it, k, points: ti.template(), counter: ti.template(),
                  qp: ti.template(), vp: ti.template(), gp: ti.template(), jc, p, h, n_traj):
        """Record the upward crossings between the previous sample (qp, vp, gp) and the current state
        (read from device ``state``), then make the current state the previous one."""
        gn = ti.Vector.zero(self.real, self.lanes)
        for l in range(self.lanes):  # vectorised: g of every lane
            gn[l] = self.g(stored(state, it, l)[0], jc)
        for l in range(self.lanes):  # scalar, but the crossing branch is rarely taken
            if gp[l] < 0 and gn[l] >= 0 and it * self.lanes + l < n_traj:  # (not a padding lane)
                x, u = stored(state, it, l)
                self.check(points, counter, it * self.lanes + l, k, column(qp, l), column(vp, l), gp[l], x, u,
                           gn[l], p, jc, h)
        for l in range(self.lanes):
            x, u = stored(state, it, l)
            set_column(qp, l, x)
            set_column(vp, l, u)
            gp[l] = gn[l]


def make_crossing_funcs(real, axis: int, value: float, capacity: int, acceleration):
    """ti.funcs for the kernel: ``jacobi_constants(prm)`` once per iteration, ``g(x, jc)`` = g of
    positions x at every sample point, and ``check(...)``, which records a crossing between two samples."""

    @ti.func
    def jacobi_constants(prm):
        """s1, s2 (mass weights of the Jacobi vectors) and c1, c2 (centre of mass of 1-2), general masses."""
        m1, m2, m3 = 1.0 / prm[0], 1.0 / prm[1], 1.0 / prm[2]
        return ti.Vector([ti.sqrt(m1 * m2 / (m1 + m2)), ti.sqrt((m1 + m2) * m3 / (m1 + m2 + m3)),
                          m1 / (m1 + m2), m2 / (m1 + m2)])

    @ti.func
    def shape(x, xd, jc):
        """w and w' of one triangle from its 6 position and 6 velocity components."""
        s1, s2, c1, c2 = jc[0], jc[1], jc[2], jc[3]
        r1 = s1 * ti.Vector([x[0] - x[2], x[1] - x[3]])
        r2 = s2 * ti.Vector([x[4] - c1 * x[0] - c2 * x[2], x[5] - c1 * x[1] - c2 * x[3]])
        d1 = s1 * ti.Vector([xd[0] - xd[2], xd[1] - xd[3]])
        d2 = s2 * ti.Vector([xd[4] - c1 * xd[0] - c2 * xd[2], xd[5] - c1 * xd[1] - c2 * xd[3]])
        w = ti.Vector([0.5 * (r1.dot(r1) - r2.dot(r2)), r1.dot(r2), -(r1[0] * r2[1] - r1[1] * r2[0])])
        wd = ti.Vector([r1.dot(d1) - r2.dot(d2), d1.dot(r2) + r1.dot(d2),
                        -(d1[0] * r2[1] - d1[1] * r2[0] + r1[0] * d2[1] - r1[1] * d2[0])])
        return w, wd

    @ti.func
    def g(x, jc):
        """g = w_axis - value at positions x (the section is g = 0, crossed upward)."""
        return shape(x, x, jc)[0][axis] - value  # w' (from the placeholder velocities) is discarded

    @ti.func
    def hermite(y0, d0, y1, d1, s, h):
        s2, s3 = s * s, s * s * s
        return (2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * h * d0 + (-2 * s3 + 3 * s2) * y1 + (s3 - s2) * h * d1

    @ti.func
    def check(points: ti.template(), counter: ti.template(), traj, k, x0, u0, g0, x1, u1, g1, prm, jc, h):
        """Record the upward crossing (g0 < 0 <= g1) of one trajectory between two sample points, given its
        positions, velocities and g at the previous (x0, u0, g0) and the current one (x1, u1, g1).  The
        accelerations for the velocity interpolant are only computed here."""
        if g0 < 0 and g1 >= 0:
            a0, a1 = acceleration(x0, prm), acceleration(x1, prm)
            # Illinois (modified regula falsi) on g(s) along the interpolant: keeps the bracket, converges
            # superlinearly (order ~1.44)
            lo, hi = ti.cast(0.0, real), ti.cast(1.0, real)
            glo, ghi = g0, g1
            side = 0
            s = hi
            for _ in range(ROOT_ITERATIONS):
                s = (lo * ghi - hi * glo) / (ghi - glo)  # ghi - glo > 0: the bracket keeps glo < 0 <= ghi
                gs = g(hermite(x0, u0, x1, u1, s, h), jc)
                if gs < 0:
                    lo, glo = s, gs
                    if side == -1:
                        ghi *= 0.5
                    side = -1
                else:
                    hi, ghi = s, gs
                    if side == 1:
                        glo *= 0.5
                    side = 1
                if gs == 0 or hi - lo <= 0:
                    break
            w, wd = shape(hermite(x0, u0, x1, u1, s, h), hermite(u0, a0, u1, a1, s, h), jc)
            wn = w.norm()
            idx = ti.atomic_add(counter[0], 1)
            if idx < capacity:
                points[idx, 0] = ti.cast(traj, ti.f64)
                points[idx, 1] = (ti.cast(k - 1, ti.f64) + ti.cast(s, ti.f64)) * ti.cast(h, ti.f64)
                for c in ti.static(range(3)):
                    points[idx, 2 + c] = ti.cast(w[c], ti.f64)
                    points[idx, 5 + c] = ti.cast(wd[c] / (2 * wn), ti.f64)

    return jacobi_constants, g, check


class CrossingsDrain(Drain):
    """The crossings on the host: after each launch the filled rows of the device buffer are read back
    (through a staging array of at most twice their number, reused) and the counter reset; crossings
    past ``until`` are not wanted (neither kept nor dropped), and those that did not fit the buffer or
    the ensemble's ``max_points`` are counted in ``dropped`` (never silently truncated).  Launches are
    limited to ``min_interval * capacity / trajectories`` samples, one crossing per ``min_interval``
    samples per trajectory at most.  ``points()``: rows (trajectory, time, w1, w2, w3, p1, p2, p3),
    ordered by trajectory and time."""

    def __init__(self, kernel: Crossings, ensemble):
        self.kernel, self.ensemble, self.parts, self.dropped, self._staging = kernel, ensemble, [], 0, None

    def launch_limit(self):
        return max(1, self.kernel.min_interval * self.kernel.capacity // self.ensemble.layout.padded)

    def drain(self):
        counter = self.ensemble._counter
        count = int(counter.to_numpy()[0])
        if count == 0:
            return
        cap = self.kernel.capacity
        pts = self._filled(min(count, cap))
        if self.kernel.until is not None:
            pts = pts[pts[:, 1] <= self.kernel.until]
        kept = sum(len(c) for c in self.parts)
        room = max(0, self.kernel.max_points - kept)
        self.dropped += max(0, count - cap) + max(0, len(pts) - room)
        if room:
            self.parts.append(pts[:room])
        counter.fill(0)

    def _filled(self, n: int):
        points = self.ensemble._points
        if n == points.shape[0]:
            return points.to_numpy()
        rows = max(1024, 1 << (n - 1).bit_length())
        if self._staging is None or self._staging.shape[0] < n or self._staging.shape[0] > 2 * rows:
            self._staging = ti.ndarray(ti.f64, shape=(min(rows, points.shape[0]), points.shape[1]))
        build_copy_rows()(points, self._staging, n)
        return self._staging.to_numpy()[:n]

    def points(self):
        import numpy as np

        pts = np.concatenate(self.parts) if self.parts else np.zeros((0, len(COLUMNS)))
        return pts[np.lexsort((pts[:, 1], pts[:, 0]))]

    def restore(self, points, dropped):
        self.parts = [points] if points is not None and points.size else []
        self.dropped = int(dropped)
