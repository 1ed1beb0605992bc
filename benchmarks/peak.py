"""Calibration kernels for the benchmark: the machine's throughput of the one operation per spring and
step that does not fit the FMA units, L / r.

* ``divider``: ``c / sqrt(x)``, a square root and a division, which on a CPU share one unit (the
  engine's force before it used a reciprocal square root);
* ``rsqrt``: the alternative without the divider, an f32 reciprocal square root refined by Newton steps
  s <- s (3 - x s^2) / 2 in the working precision (two in f64 reach round-off, 2.9e-16 relative over
  x in [1e-8, 1e8]; the f32 seed is already within one ulp, so f32 needs none).  Which is faster
  depends on the machine (benchmarks/RESULTS.md, "The divider bound"): on the 2-core AMD EPYC the
  divider is faster and the engine's force keeps it.

Both run in the ensemble kernel's SIMD pattern (a runtime loop over lanes, vectorised by LLVM) on
operands that do not depend on earlier results.
"""
import taichi as ti

NEWTON_STEPS = {"f64": 2, "f32": 0}


def build_peak(real, kind: str = "divider", lanes: int = 16):
    """The calibration kernel ``kind`` ("divider" or "rsqrt") in precision ``real``."""
    steps = NEWTON_STEPS["f64" if real == ti.f64 else "f32"]

    @ti.func
    def op(x):
        out = ti.cast(0.0, real)
        if ti.static(kind == "divider"):
            out = 2.0 / ti.sqrt(x)
        else:
            s = ti.cast(ti.rsqrt(ti.cast(x, ti.f32)), real)
            for _ in ti.static(range(steps)):
                s = s * (1.5 - 0.5 * x * s * s)
            out = 2.0 * s
        return out

    @ti.kernel
    def peak(out: ti.types.ndarray(dtype=real, ndim=2), reps: ti.i32):
        for it in range(out.shape[0]):
            x = ti.Vector.zero(real, lanes)
            y = ti.Vector.zero(real, lanes)
            for l in range(lanes):
                x[l] = out[it, l]
            for r in range(reps):
                shift = ti.cast(r, real) * 1e-9  # keeps the operands independent of the results
                for l in range(lanes):
                    y[l] += op(x[l] + shift)
            for l in range(lanes):
                out[it, l] = y[l]

    return peak
