"""The swim observer of the spherical model: the paper's segment estimator applied to the swimmer's
geodesic displacement (engine.observables.swim).

The swimmer's position is the unit vector n = sum m_i x_i / |sum m_i x_i| (engine.kernels.sphere); the
displacement from a segment origin n0 is the angle psi = angle(n0, n) in [0, pi] (arc length R psi),
formed from n0 . n and |n0 x n| by engine.kernels.angles.turn_angle, so that no f64 acos or atan2 is
needed (SPIR-V has none) and small angles keep their digits.
"""
import taichi as ti

from .angles import turn_angle
from .observers import SegmentMoments


@ti.data_oriented
class SwimMoments(SegmentMoments):
    """|psi(t0 + l_j)|^q summed over segments of ``segment`` samples, at lags l_j, for every order q.

    Columns: the segment origin n0 (3), then len(lags) * len(moments) sums."""

    def __init__(self, segment: int, lags, twice, masses):
        super().__init__(segment, lags, twice)
        self.masses = tuple(float(m) for m in masses)
        self.n_columns = 3 + self.n_lags * self.nq

    @property
    def key(self):
        return ("swim", self.segment, self.lags, self.twice, self.masses, self.offset)

    def initial_columns(self, start):
        return {c: start.swimmer[:, c] for c in range(3)}

    @ti.func
    def position(self, q: ti.template(), l):
        c = ti.Vector.zero(ti.f64, 3)
        for m in ti.static(range(3)):
            for r in ti.static(range(3)):
                c[r] += self.masses[m] * ti.cast(q[3 * m + r, l], ti.f64)
        return c / c.norm()

    @ti.func
    def sample(self, acc: ti.template(), it, k, th: ti.template(), q: ti.template()):
        pos, j = self.lag_at(k)
        if j >= 0:
            for l in range(self.lanes):
                n = self.position(q, l)
                n0 = ti.Vector([acc[it, self.offset + c, l] for c in ti.static(range(3))])
                psi = turn_angle(1.0, 0.0, n0.dot(n), n0.cross(n).norm())
                self.accumulate_moments(acc, it, l, self.offset + 3 + j * self.nq, psi)
        if pos == 0:
            for l in range(self.lanes):
                n = self.position(q, l)
                for c in ti.static(range(3)):
                    acc[it, self.offset + c, l] = n[c]
