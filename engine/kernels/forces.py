"""Spring forces of one triangle.

A trajectory's positions are a 6-vector x1, y1, x2, y2, x3, y3.  ``prm`` is a 9-vector: inverse
masses (3), stiffness k_ij (3), rest lengths L_ij (3), pairs ordered (1,2), (1,3), (2,3).

Force on mass i from spring (ij):  F_i = -k_ij (1 - L_ij / r_ij) (r_i - r_j),   F_j = -F_i.

The force is computed in two parts, so that the ensemble kernel can schedule them apart
(engine.kernels.schedule):

* ``spring_factors(x, prm) -> w``: w_ij = k_ij (L_ij / r_ij - 1) for the three springs, the only part
  that needs a square root and a division (3 each per evaluation, which on a CPU go through the one
  divider unit);
* ``acceleration_from(x, w, prm) -> a``: the accelerations from w, additions and multiplications only.

``acceleration(x, prm)`` is the two in sequence.  The kernel calls these inside a runtime loop over the
lanes of an outer-loop iteration, which LLVM vectorises across trajectories.
"""
import taichi as ti

PAIRS = ((0, 1), (0, 2), (1, 2))


def make_acceleration(real):
    """Return ``spring_factors(x, prm) -> w``, ``acceleration_from(x, w, prm) -> a``,
    ``acceleration(x, prm) -> a`` and ``potential(x, prm) -> V`` in precision ``real``."""

    @ti.func
    def separation(x, p: ti.template()):
        i, j = ti.static(PAIRS[p])
        return x[2 * i] - x[2 * j], x[2 * i + 1] - x[2 * j + 1]

    @ti.func
    def spring_factors(x, prm):
        w = ti.Vector.zero(real, 3)
        for p in ti.static(range(3)):
            dx, dy = separation(x, p)
            w[p] = prm[3 + p] * (prm[6 + p] / ti.sqrt(dx * dx + dy * dy) - 1.0)
        return w

    @ti.func
    def acceleration_from(x, w, prm):
        a = ti.Vector.zero(real, 6)
        for p in ti.static(range(3)):
            i, j = ti.static(PAIRS[p])
            dx, dy = separation(x, p)
            a[2 * i] += w[p] * dx
            a[2 * i + 1] += w[p] * dy
            a[2 * j] -= w[p] * dx
            a[2 * j + 1] -= w[p] * dy
        for m in ti.static(range(3)):
            a[2 * m] *= prm[m]
            a[2 * m + 1] *= prm[m]
        return a

    @ti.func
    def acceleration(x, prm):
        return acceleration_from(x, spring_factors(x, prm), prm)

    @ti.func
    def potential(x, prm):
        """V = sum k/2 (r - L)^2."""
        v = ti.cast(0.0, real)
        for p in ti.static(range(3)):
            dx, dy = separation(x, p)
            s = ti.sqrt(dx * dx + dy * dy) - prm[6 + p]
            v += 0.5 * prm[3 + p] * s * s
        return v

    return spring_factors, acceleration_from, acceleration, potential
