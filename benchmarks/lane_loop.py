"""Why the ensemble kernel loops over its lanes at run time: the two loop forms side by side.

Bare symplectic Euler (k = 1, L = 2, unit masses) on N = 1e5 triangles, 16 lanes per outer iteration,
in one process:

* ``unrolled``: the lanes unrolled at compile time (``ti.static``), the state in scalar registers --
  the kernel's former design; LLVM's SLP vectoriser packs that code two-wide at best;
* ``lane loop``: the lanes in a runtime loop, innermost, over local (6, lanes) arrays -- the current
  design; LLVM's loop vectoriser turns it into full-width SIMD across trajectories.

Both do the same arithmetic in the same order per trajectory, so the final states must agree to the
bit.  Run: ``python benchmarks/lane_loop.py [f64|f32]``.
"""
import sys
import time

import numpy as np
import taichi as ti

PAIRS = ((0, 1), (0, 2), (1, 2))
LANES = 16


def kernels(real):
    state_t = ti.types.ndarray(dtype=real, ndim=3)

    @ti.func
    def spring_forces(dx, dy):
        f = 2.0 / ti.sqrt(dx * dx + dy * dy) - 1.0
        return f * dx, f * dy

    @ti.kernel
    def lane_loop(state: state_t, steps: ti.i32, dt: real):
        for it in range(state.shape[0]):
            q = ti.Matrix.zero(real, 6, LANES)
            v = ti.Matrix.zero(real, 6, LANES)
            for l in range(LANES):
                for r in ti.static(range(6)):
                    q[r, l] = state[it, r, l]
                    v[r, l] = state[it, 6 + r, l]
            for _ in range(steps):
                for l in range(LANES):
                    a = ti.Vector.zero(real, 6)
                    for p in ti.static(range(3)):
                        i, j = ti.static(PAIRS[p])
                        fx, fy = spring_forces(q[2 * i, l] - q[2 * j, l], q[2 * i + 1, l] - q[2 * j + 1, l])
                        a[2 * i] += fx
                        a[2 * i + 1] += fy
                        a[2 * j] -= fx
                        a[2 * j + 1] -= fy
                    for r in ti.static(range(6)):
                        v[r, l] += dt * a[r]
                        q[r, l] += dt * v[r, l]
            for l in range(LANES):
                for r in ti.static(range(6)):
                    state[it, r, l] = q[r, l]
                    state[it, 6 + r, l] = v[r, l]

    @ti.kernel
    def unrolled(state: state_t, steps: ti.i32, dt: real):
        for it in range(state.shape[0]):
            q = ti.Matrix.zero(real, 6, LANES)
            v = ti.Matrix.zero(real, 6, LANES)
            for r, l in ti.static(ti.ndrange(6, LANES)):
                q[r, l] = state[it, r, l]
                v[r, l] = state[it, 6 + r, l]
            for _ in range(steps):
                a = ti.Matrix.zero(real, 6, LANES)
                for l in ti.static(range(LANES)):
                    for p in ti.static(range(3)):
                        i, j = ti.static(PAIRS[p])
                        fx, fy = spring_forces(q[2 * i, l] - q[2 * j, l], q[2 * i + 1, l] - q[2 * j + 1, l])
                        a[2 * i, l] += fx
                        a[2 * i + 1, l] += fy
                        a[2 * j, l] -= fx
                        a[2 * j + 1, l] -= fy
                v += dt * a
                q += dt * v
            for r, l in ti.static(ti.ndrange(6, LANES)):
                state[it, r, l] = q[r, l]
                state[it, 6 + r, l] = v[r, l]

    return {"unrolled": unrolled, "lane loop": lane_loop}


def lane_states(n, dtype=np.float64):
    """n perturbed triangles (rest lengths 2) in the kernels' (n / LANES, 12, LANES) layout, seed 0."""
    rng = np.random.default_rng(0)
    base = np.array([0, 0, 2, 0, 1, np.sqrt(3)])
    flat = np.concatenate([base + 0.1 * rng.standard_normal((n, 6)), 0.1 * rng.standard_normal((n, 6))], axis=1)
    return np.ascontiguousarray(flat.reshape(n // LANES, LANES, 12).transpose(0, 2, 1).astype(dtype))


def time_lane_kernel(kernel, real, host, steps, repeat=3, summary=np.median):
    """Triangle-steps per second of ``kernel(state, steps, dt)`` on a device copy of ``host`` (warmed up
    first; ``summary`` of ``repeat`` launches) and the final state."""
    state = ti.ndarray(real, host.shape)
    state.from_numpy(host)
    kernel(state, 10, 0.01)  # compile and warm up
    ti.sync()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        kernel(state, steps, 0.01)
        ti.sync()
        times.append(time.perf_counter() - t0)
    return host.shape[0] * host.shape[2] * steps / summary(times), state.to_numpy()


def main(precision="f64", n=100_000, steps=1000, repeat=3):
    real = ti.f64 if precision == "f64" else ti.f32
    ti.init(arch=ti.cpu, default_fp=real, offline_cache=False, log_level=ti.WARN, unrolling_limit=0)
    host = lane_states(n, np.float64 if precision == "f64" else np.float32)
    finals = {}
    for name, kernel in kernels(real).items():
        rate, finals[name] = time_lane_kernel(kernel, real, host, steps, repeat)
        print(f"{precision} {name:10s} {rate:.3g} steps/s")
    same = np.array_equal(finals["unrolled"], finals["lane loop"])
    print(f"final states bit-for-bit equal: {same}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:2]))
