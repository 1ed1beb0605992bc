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

The ratio L_ij / r_ij has two forms (engine.integration.FORCES, the study's ``integrate.force``):

* ``divide``: L / sqrt(r^2), a square root and a division (the default, and the only form before the
  setting existed);
* ``rsqrt``: L y with y = 1/sqrt(r^2) from an f32 reciprocal square root refined by
  :data:`NEWTON_STEPS` Newton steps y <- y (3/2 - r^2 y^2 / 2) in the working precision: no division,
  and a square root only in f32.  A step takes a relative error e to about 1.5 e^2.  From a seed as
  good as f32 (e <= 6e-8) two steps reach the working precision's round-off: measured on the AMD EPYC
  over 10^6 values of r^2 in [0.5, 40], L / r within 1.9 ulp in f64 and 0.9 ulp in f32.  Where the
  hardware seeds with a 12-bit estimate (e ~ 4e-4) two steps leave ~1e-13 in f64.  The seed's bits are
  the hardware's, so unlike the correctly rounded division this form can round differently on another
  CPU or GPU type.  The two forms differ at round-off, so the chaos takes their trajectories apart at
  the Lyapunov rate, as for any change of rounding.

Which is faster depends on the CPU (on an Intel Xeon with AVX-512 rsqrt was 1.16x faster with the
pipelined schedule, on an AMD EPYC the division won: benchmarks/RESULTS.md); ``auto`` measures both on
the machine (engine.calibration.fastest_force).
"""
import taichi as ti

PAIRS = ((0, 1), (0, 2), (1, 2))
NEWTON_STEPS = 2


def make_length_ratio(real, force: str):
    """``ratio(L, r2) -> L / sqrt(r2)`` in precision ``real``, in the form ``force`` (module docstring)."""
    if force not in ("divide", "rsqrt"):
        raise ValueError(f"force must be divide or rsqrt here (auto is resolved before a kernel is built); got {force!r}")

    @ti.func
    def ratio(length, r2):
        out = ti.cast(0.0, real)
        if ti.static(force == "divide"):
            out = length / ti.sqrt(r2)
        else:
            y = ti.cast(ti.rsqrt(ti.cast(r2, ti.f32)), real)
            for _ in ti.static(range(NEWTON_STEPS)):
                y = y * (ti.cast(1.5, real) - ti.cast(0.5, real) * r2 * y * y)
            out = length * y
        return out

    return ratio


def make_acceleration(real, force: str = "divide"):
    """Return ``spring_factors(x, prm) -> w``, ``acceleration_from(x, w, prm) -> a``,
    ``acceleration(x, prm) -> a`` and ``potential(x, prm) -> V`` in precision ``real``, the ratio L / r
    in the form ``force``."""
    ratio = make_length_ratio(real, force)

    @ti.func
    def separation(x, p: ti.template()):
        i, j = ti.static(PAIRS[p])
        return x[2 * i] - x[2 * j], x[2 * i + 1] - x[2 * j + 1]

    @ti.func
    def spring_factors(x, prm):
        w = ti.Vector.zero(real, 3)
        for p in ti.static(range(3)):
            dx, dy = separation(x, p)
            w[p] = prm[3 + p] * (ratio(prm[6 + p], dx * dx + dy * dy) - 1.0)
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
