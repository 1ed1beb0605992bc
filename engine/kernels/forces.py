"""Spring forces of one triangle.

A trajectory's positions are a 6-vector x1, y1, x2, y2, x3, y3.  ``prm`` is a 9-vector: inverse
masses (3), stiffness k_ij (3), rest lengths L_ij (3), pairs ordered (1,2), (1,3), (2,3).

Force on mass i from spring (ij):  F_i = -k_ij (1 - L_ij / r_ij) (r_i - r_j),   F_j = -F_i.
Per trajectory and evaluation: 3 square roots and 3 divisions.  The ensemble kernel calls these inside
a runtime loop over the lanes of an outer-loop iteration, which LLVM vectorises across trajectories.
"""
import taichi as ti

PAIRS = ((0, 1), (0, 2), (1, 2))


def make_acceleration(real):
    """Return ``acceleration(x, prm) -> a`` and ``potential(x, prm) -> V`` in precision ``real``."""

    @ti.func
    def acceleration(x, prm):
        a = ti.Vector.zero(real, 6)
        for p in ti.static(range(3)):
            i, j = ti.static(PAIRS[p])
            dx = x[2 * i] - x[2 * j]
            dy = x[2 * i + 1] - x[2 * j + 1]
            f = prm[3 + p] * (prm[6 + p] / ti.sqrt(dx * dx + dy * dy) - 1.0)
            a[2 * i] += f * dx
            a[2 * i + 1] += f * dy
            a[2 * j] -= f * dx
            a[2 * j + 1] -= f * dy
        for m in ti.static(range(3)):
            a[2 * m] *= prm[m]
            a[2 * m + 1] *= prm[m]
        return a

    @ti.func
    def potential(x, prm):
        """V = sum k/2 (r - L)^2."""
        v = ti.cast(0.0, real)
        for p in ti.static(range(3)):
            i, j = ti.static(PAIRS[p])
            dx = x[2 * i] - x[2 * j]
            dy = x[2 * i + 1] - x[2 * j + 1]
            s = ti.sqrt(dx * dx + dy * dy) - prm[6 + p]
            v += 0.5 * prm[3 + p] * s * s
        return v

    return acceleration, potential
