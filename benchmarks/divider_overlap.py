"""Why the kernel interleaves two halves of its lanes: the divider's time and the arithmetic's time add
up when each lane's force waits on its own divisions, and overlap when another half's divisions run
beside it.

Bare symplectic Euler (unit masses and springs, L = 2) on N = 1e5 triangles, 16 lanes per outer
iteration, one process, f64:

* the spring factor 2 / sqrt(r^2) - 1 replaced by cheaper stand-ins (``none``: no square root or
  division; ``sqrt``: the square root only; ``div``: the division only), lanes stepped one after
  another: what each part costs when nothing overlaps it;
* ``divide`` (the real factor) and ``rsqrt`` (an f32 reciprocal square root refined by two Newton steps
  in f64, the alternative that avoids the f64 divider), each ``sequential`` and ``pipelined`` (one half's
  factors beside the other half's force arithmetic, engine.kernels.schedule).

The pipelined and sequential forms of each factor must give the same final states to the bit.
Initial states and timing as in benchmarks/lane_loop.py.  Run: ``python benchmarks/divider_overlap.py``.
"""
import numpy as np
import taichi as ti

from benchmarks.lane_loop import LANES, PAIRS, lane_states, time_lane_kernel

HALF = LANES // 2
N, STEPS = 100_000, 2000


def kernels(form):
    state_t = ti.types.ndarray(dtype=ti.f64, ndim=3)

    @ti.func
    def factor(r2):
        f = 0.0
        if ti.static(form == "none"):
            f = 2.0 * r2 - 1.0
        elif ti.static(form == "sqrt"):
            f = 2.0 * ti.sqrt(r2) - 1.0
        elif ti.static(form == "div"):
            f = 2.0 / r2 - 1.0
        elif ti.static(form == "divide"):
            f = 2.0 / ti.sqrt(r2) - 1.0
        else:  # rsqrt: f32 seed, two Newton steps
            s = ti.cast(ti.rsqrt(ti.cast(r2, ti.f32)), ti.f64)
            s = s * (1.5 - 0.5 * r2 * s * s)
            s = s * (1.5 - 0.5 * r2 * s * s)
            f = 2.0 * s - 1.0
        return f

    @ti.func
    def prepare(q: ti.template(), w: ti.template(), l):
        for p in ti.static(range(3)):
            i, j = ti.static(PAIRS[p])
            dx, dy = q[2 * i, l] - q[2 * j, l], q[2 * i + 1, l] - q[2 * j + 1, l]
            w[p, l] = factor(dx * dx + dy * dy)

    @ti.func
    def complete(q: ti.template(), v: ti.template(), w: ti.template(), l, dt):
        a = ti.Vector.zero(ti.f64, 6)
        for p in ti.static(range(3)):
            i, j = ti.static(PAIRS[p])
            dx, dy = q[2 * i, l] - q[2 * j, l], q[2 * i + 1, l] - q[2 * j + 1, l]
            a[2 * i] += w[p, l] * dx
            a[2 * i + 1] += w[p, l] * dy
            a[2 * j] -= w[p, l] * dx
            a[2 * j + 1] -= w[p, l] * dy
        for r in ti.static(range(6)):
            v[r, l] += dt * a[r]
            q[r, l] += dt * v[r, l]

    def build(pipelined):
        @ti.kernel
        def run(state: state_t, steps: ti.i32, dt: ti.f64):
            for it in range(state.shape[0]):
                q = ti.Matrix.zero(ti.f64, 6, LANES)
                v = ti.Matrix.zero(ti.f64, 6, LANES)
                w = ti.Matrix.zero(ti.f64, 3, LANES)
                for l in range(LANES):
                    for r in ti.static(range(6)):
                        q[r, l], v[r, l] = state[it, r, l], state[it, 6 + r, l]
                if ti.static(pipelined):
                    for l in range(HALF):
                        prepare(q, w, l)
                    for s in range(steps):
                        for l in range(HALF):
                            complete(q, v, w, l, dt)
                            prepare(q, w, HALF + l)
                        if s + 1 < steps:
                            for l in range(HALF):
                                prepare(q, w, l)
                                complete(q, v, w, HALF + l, dt)
                        else:
                            for l in range(HALF):
                                complete(q, v, w, HALF + l, dt)
                else:
                    for _ in range(steps):
                        for l in range(LANES):
                            prepare(q, w, l)
                            complete(q, v, w, l, dt)
                for l in range(LANES):
                    for r in ti.static(range(6)):
                        state[it, r, l], state[it, 6 + r, l] = q[r, l], v[r, l]

        return run

    return build(False), build(True)


def main():
    ti.init(arch=ti.cpu, default_fp=ti.f64, log_level=ti.WARN)
    start = lane_states(N)

    def throughput(kernel):
        return time_lane_kernel(kernel, ti.f64, start, STEPS, summary=min)

    print("steps/s (best of 3), N = 1e5, f64, 16 lanes")
    for form in ("none", "sqrt", "div"):
        rate, _ = throughput(kernels(form)[0])
        print(f"  {form:8s} sequential {rate:.3g}")
    for form in ("divide", "rsqrt"):
        sequential, pipelined = kernels(form)
        (r_seq, s_seq), (r_pipe, s_pipe) = throughput(sequential), throughput(pipelined)
        same = "identical" if np.array_equal(s_seq, s_pipe) else "DIFFERENT"
        print(f"  {form:8s} sequential {r_seq:.3g}  pipelined {r_pipe:.3g}  ({r_pipe / r_seq:.2f}x; states {same})")


if __name__ == "__main__":
    main()
