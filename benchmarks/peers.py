"""What a user would write instead of the engine, timed beside it by ``threebody bench``.

All are symplectic Euler in f64 for three unit masses joined by springs of unit stiffness and rest
length 2 (the paper's parameters): per spring f = L / r - 1, then v += dt a and q += dt v.  The NumPy and
Numba peers do the engine's Cartesian arithmetic; the JAX peer the same step in Jacobi coordinates.  Arrays of initial states are (N, 3, 2) as the engine takes them.

* :func:`numpy_euler`: NumPy vectorised over the N triangles, one Python iteration per step.
* :func:`numba_euler_factory`: ``numba.njit(parallel=True)``, one triangle per ``prange`` iteration with
  its state in scalar locals (``pip install .[bench]``).
* :func:`jax_euler_factory`: ``jax.numpy`` over the N triangles (in Jacobi coordinates, :class:`JaxPeer`)
  and ``lax.fori_loop`` over steps, jit-compiled by XLA with f64 enabled (``pip install .[bench]``; with a CUDA-enabled
  jaxlib it runs on the GPU, as ``benchmarks/gpu_check.sh`` does when one is lent).  With ``msd``, it
  also carries the two statistics a map needs per cell: theta1, the orientation of r12 = r1 - r2
  unwrapped every ``stride`` steps by the signed angle between successive r12 (the engine's
  definition; with atan2, which XLA has in f64), and the paper's segment MSD at q = 2 (non-overlapping segments, each from its own origin;
  at the lags of ``lags`` (in samples) |theta1(t0 + lag) - theta1(t0)|^2 summed per trajectory).
"""
from __future__ import annotations

import math

import numpy as np


def numpy_euler(q, v, dt, n_steps, k=1.0, rest=2.0):
    """Semi-implicit Euler for all triangles at once (unit masses), NumPy vectorised over N."""
    q, v = q.copy(), v.copy()
    pairs = ((0, 1), (0, 2), (1, 2))
    for _ in range(n_steps):
        a = np.zeros_like(q)
        for i, j in pairs:
            d = q[:, i] - q[:, j]
            r = np.sqrt(np.einsum("nd,nd->n", d, d))[:, None]
            f = k * (rest / r - 1.0) * d
            a[:, i] += f
            a[:, j] -= f
        v += dt * a
        q += dt * v
    return q, v


def numba_euler_factory():
    """The Numba peer ``run(q, v, dt, n_steps) -> (q, v)`` (in place), or None without numba."""
    try:
        import numba
    except ImportError:
        return None

    @numba.njit(parallel=True, fastmath=False, cache=True)
    def run(q, v, dt, n_steps):
        """One trajectory per prange iteration, its state in scalar locals (registers); k = 1, L = 2."""
        for t in numba.prange(q.shape[0]):
            x1, y1, x2, y2, x3, y3 = q[t, 0, 0], q[t, 0, 1], q[t, 1, 0], q[t, 1, 1], q[t, 2, 0], q[t, 2, 1]
            u1, w1, u2, w2, u3, w3 = v[t, 0, 0], v[t, 0, 1], v[t, 1, 0], v[t, 1, 1], v[t, 2, 0], v[t, 2, 1]
            for _ in range(n_steps):
                dx, dy = x1 - x2, y1 - y2
                f = 2.0 / np.sqrt(dx * dx + dy * dy) - 1.0
                a1x, a1y, a2x, a2y = f * dx, f * dy, -f * dx, -f * dy
                dx, dy = x1 - x3, y1 - y3
                f = 2.0 / np.sqrt(dx * dx + dy * dy) - 1.0
                a1x, a1y, a3x, a3y = a1x + f * dx, a1y + f * dy, -f * dx, -f * dy
                dx, dy = x2 - x3, y2 - y3
                f = 2.0 / np.sqrt(dx * dx + dy * dy) - 1.0
                a2x, a2y, a3x, a3y = a2x + f * dx, a2y + f * dy, a3x - f * dx, a3y - f * dy
                u1, w1, u2, w2, u3, w3 = u1 + dt * a1x, w1 + dt * a1y, u2 + dt * a2x, w2 + dt * a2y, \
                    u3 + dt * a3x, w3 + dt * a3y
                x1, y1, x2, y2, x3, y3 = x1 + dt * u1, y1 + dt * w1, x2 + dt * u2, y2 + dt * w2, \
                    x3 + dt * u3, y3 + dt * w3
            q[t, 0, 0], q[t, 0, 1], q[t, 1, 0], q[t, 1, 1], q[t, 2, 0], q[t, 2, 1] = x1, y1, x2, y2, x3, y3
            v[t, 0, 0], v[t, 0, 1], v[t, 1, 0], v[t, 1, 1], v[t, 2, 0], v[t, 2, 1] = u1, w1, u2, w2, u3, w3
        return q, v

    return run


JACOBI_SCALE = (1 / math.sqrt(0.5), 1 / math.sqrt(2 / 3))
"""1 / sqrt(mu1), 1 / sqrt(mu2) for unit masses: r12 = c1 rho1, r3 - R12 = c2 rho2 (mass-weighted Jacobi)."""


def to_jacobi(x: np.ndarray) -> np.ndarray:
    """Mass-weighted Jacobi vectors (rho1, rho2) of unit-mass positions or velocities (N, 3, 2) -> (N, 2, 2)."""
    r1, r2, r3 = x[:, 0], x[:, 1], x[:, 2]
    return np.stack([(r1 - r2) / JACOBI_SCALE[0], (r3 - (r1 + r2) / 2) / JACOBI_SCALE[1]], axis=1)


class JaxPeer:
    """The JAX peer: ``euler(q, v, dt, n_steps) -> (rho, pi)`` and ``euler_msd(q, v, dt, n_samples, stride,
    segment, lags) -> (rho, pi, theta1, msd_sums)``, NumPy in and out (the device arrays are waited for).

    The state is the centre-of-mass frame's mass-weighted Jacobi vectors rho1, rho2 and their momenta
    (unit masses: pi = rho'), eight (N,) arrays: symplectic Euler is covariant under this linear canonical
    change of coordinates, so it is the Cartesian step of the other peers (the same to ~1e-14 after 500
    steps, tested) with two thirds of the memory traffic, the fastest form found here (1.8x the Cartesian
    one written the same way).  r12 = c1 rho1, r13 = c1 rho1 / 2 - c2 rho2, r23 = -c1 rho1 / 2 - c2 rho2
    (:data:`JACOBI_SCALE`), and theta1, the orientation of r12, is that of rho1.
    Made by :func:`jax_euler_factory`; ``device`` is the platform the arrays live on."""

    def __init__(self, jax, device):
        import jax.numpy as jnp
        from jax import lax

        self.device = device
        self._jax, self._jnp = jax, jnp
        c1, c2 = JACOBI_SCALE

        def step(state, dt):
            """One step of every triangle; k = 1, L = 2 (f = L / r - 1 per spring)."""
            ax, ay, bx, by, pax, pay, pbx, pby = state
            dx, dy = c1 * ax, c1 * ay  # r12
            f = 2.0 / jnp.sqrt(dx * dx + dy * dy) - 1.0
            fx, fy = f * dx * c1, f * dy * c1
            ex, ey, gx, gy = 0.5 * c1 * ax, 0.5 * c1 * ay, c2 * bx, c2 * by
            dx, dy = ex - gx, ey - gy  # r13
            f13 = 2.0 / jnp.sqrt(dx * dx + dy * dy) - 1.0
            hx, hy = -ex - gx, -ey - gy  # r23
            f23 = 2.0 / jnp.sqrt(hx * hx + hy * hy) - 1.0
            fx, fy = fx + 0.5 * c1 * (f13 * dx - f23 * hx), fy + 0.5 * c1 * (f13 * dy - f23 * hy)
            kx, ky = -c2 * (f13 * dx + f23 * hx), -c2 * (f13 * dy + f23 * hy)
            pax, pay, pbx, pby = pax + dt * fx, pay + dt * fy, pbx + dt * kx, pby + dt * ky
            return ax + dt * pax, ay + dt * pay, bx + dt * pbx, by + dt * pby, pax, pay, pbx, pby

        def steps(state, dt, n):
            return lax.fori_loop(0, n, lambda _, s: step(s, dt), state)

        def with_msd(state, dt, n_samples, stride, segment, n_lags, lag_index):
            """Every ``stride`` steps: theta1 += the signed angle from the last rho1 to this one, then at tau
            (samples since the segment's origin, 0 < tau < segment) a lag (lag_index[tau] >= 0) adds
            (theta1 - origin)^2 to that lag's row; at tau = segment the next segment starts from here."""
            zero = jnp.zeros_like(state[0])

            def sample(_, carry):
                state, theta, origin, acc, tau = carry
                ax, ay = state[0], state[1]
                state = steps(state, dt, stride)
                bx, by = state[0], state[1]
                theta = theta + jnp.arctan2(ax * by - ay * bx, ax * bx + ay * by)
                tau = tau + 1
                j = jnp.where(tau < segment, lag_index[jnp.minimum(tau, segment - 1)], -1)
                acc = acc.at[jnp.maximum(j, 0)].add(jnp.where(j >= 0, (theta - origin) ** 2, 0.0))
                restart = tau == segment
                return state, theta, jnp.where(restart, theta, origin), acc, jnp.where(restart, 0, tau)

            carry = (state, zero, zero, jnp.zeros((n_lags,) + zero.shape), jnp.int32(0))
            state, theta, _, acc, _ = lax.fori_loop(0, n_samples, sample, carry)
            return state, theta, acc

        self._steps = jax.jit(steps, static_argnums=(2,))
        self._with_msd = jax.jit(with_msd, static_argnums=(2, 3, 4, 5))

    def _state(self, q, v):
        """Eight device arrays: rho1 (x, y), rho2 (x, y), then their momenta."""
        device = self._jax.devices(self.device)[0]
        rho, pi = to_jacobi(np.asarray(q, float)), to_jacobi(np.asarray(v, float))
        return tuple(self._jax.device_put(np.ascontiguousarray(a[:, i, d]), device)
                     for a in (rho, pi) for i in (0, 1) for d in (0, 1))

    @staticmethod
    def _host(state):
        a = np.stack([np.asarray(x) for x in state], axis=1).reshape(-1, 2, 2, 2)  # (N, rho/pi, vector, xy)
        return a[:, 0], a[:, 1]

    def euler(self, q, v, dt, n_steps):
        state = self._jax.block_until_ready(self._steps(self._state(q, v), dt, int(n_steps)))
        return self._host(state)

    def euler_msd(self, q, v, dt, n_samples, stride, segment, lags):
        lag_index = np.full(segment, -1, np.int32)
        lag_index[np.asarray(lags, int)] = np.arange(len(lags), dtype=np.int32)
        state, theta, acc = self._jax.block_until_ready(self._with_msd(
            self._state(q, v), dt, int(n_samples), int(stride), int(segment), len(lags), self._jnp.asarray(lag_index)))
        return (*self._host(state), np.asarray(theta), np.asarray(acc).T)


def jax_euler_factory(device: str = "cpu") -> JaxPeer | None:
    """The JAX peer on ``device`` ("cpu", or "gpu" with a CUDA-enabled jaxlib), or None where jax (or
    that device) is missing.  Enables JAX's f64 for the whole process."""
    try:
        import jax
    except ImportError:
        return None
    jax.config.update("jax_enable_x64", True)
    try:
        jax.devices(device)
    except RuntimeError:
        return None
    return JaxPeer(jax, device)

