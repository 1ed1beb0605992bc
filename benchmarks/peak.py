"""A calibration kernel for the benchmark: the machine's throughput of ``c / sqrt(x)``.

Every spring of every step needs one square root and one division; on a CPU they share one unit, so
their throughput bounds the integrator.  The kernel runs them in the ensemble kernel's SIMD pattern (a
runtime loop over lanes, vectorised by LLVM) on operands that do not depend on earlier results.
"""
import taichi as ti


def build_divider_peak(real, lanes: int = 16):
    @ti.kernel
    def divider_peak(out: ti.types.ndarray(dtype=real, ndim=2), reps: ti.i32):
        for it in range(out.shape[0]):
            x = ti.Vector.zero(real, lanes)
            y = ti.Vector.zero(real, lanes)
            for l in range(lanes):
                x[l] = out[it, l]
            for r in range(reps):
                shift = ti.cast(r, real) * 1e-9  # keeps the operands independent of the results
                for l in range(lanes):
                    y[l] += 2.0 / ti.sqrt(x[l] + shift)
            for l in range(lanes):
                out[it, l] = y[l]

    return divider_peak
