"""Small linear algebra whose bits do not depend on the machine: no BLAS, no LAPACK.

NumPy hands matrix products to BLAS and inverses to LAPACK, and OpenBLAS picks its kernels by CPU
type at run time (Haswell on an AMD EPYC, SkylakeX on an Intel Xeon with AVX-512, NEON on ARM): the
kernels order their multiply-adds differently, so the same initial conditions came out different in
the last bit on two machines, and the chaotic dynamics amplified that into different trajectories.
The initial states are built here instead from elementwise NumPy multiplications and additions in a
fixed order (each rounded once, IEEE 754, whatever the vector width) and from Python floats, so a
study starts from the same bits on every machine (docs/store.md, "Reproducibility").
"""
from __future__ import annotations

import numpy as np


def matmul(x: np.ndarray, m: np.ndarray) -> np.ndarray:
    """``x @ m`` for x (..., k) and m (k, j), summed over k in index order (no BLAS)."""
    x, m = np.asarray(x, float), np.asarray(m, float)
    if x.shape[-1] != m.shape[0]:
        raise ValueError(f"matmul: shapes {x.shape} and {m.shape} do not match")
    out = x[..., 0, None] * m[0]
    for i in range(1, m.shape[0]):
        out = out + x[..., i, None] * m[i]
    return out


def weighted_sum(weights, columns: np.ndarray) -> np.ndarray:
    """sum_i weights[i] columns[:, i] over the three masses, in index order."""
    return weights[0] * columns[:, 0] + weights[1] * columns[:, 1] + weights[2] * columns[:, 2]


def dot(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """x . y of planar vectors (..., 2)."""
    return x[..., 0] * y[..., 0] + x[..., 1] * y[..., 1]


def cross(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The z component of x x y of planar vectors (..., 2)."""
    return x[..., 0] * y[..., 1] - x[..., 1] * y[..., 0]


def inverse(m: np.ndarray) -> np.ndarray:
    """The inverse of a small square matrix by Gauss-Jordan elimination with partial pivoting, in
    Python floats (no LAPACK).  ValueError if it is singular to working precision."""
    a = [[float(v) for v in row] for row in np.asarray(m, float)]
    n = len(a)
    if any(len(row) != n for row in a):
        raise ValueError("inverse: the matrix must be square")
    inv = [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]
    scale = max((abs(v) for row in a for v in row), default=0.0)
    for col in range(n):
        pivot = max(range(col, n), key=lambda r: abs(a[r][col]))
        if abs(a[pivot][col]) <= 1e-14 * scale:
            raise ValueError("inverse: the matrix is singular")
        a[col], a[pivot] = a[pivot], a[col]
        inv[col], inv[pivot] = inv[pivot], inv[col]
        p = a[col][col]
        a[col] = [v / p for v in a[col]]
        inv[col] = [v / p for v in inv[col]]
        for r in range(n):
            f = a[r][col]
            if r != col and f != 0.0:
                a[r] = [v - f * w for v, w in zip(a[r], a[col])]
                inv[r] = [v - f * w for v, w in zip(inv[r], inv[col])]
    return np.array(inv)
