"""Moving one triangle between the device state and the kernel's local lane arrays.

The device state is (n_iter, 12, lanes): rows x1, y1, x2, y2, x3, y3, then the velocities; lane l of
iteration it is one trajectory (engine.results.LaneLayout).  Inside a launch the positions and
velocities live in local (6, lanes) matrices; these funcs read and write one lane's column.
"""
import taichi as ti

from .. import backend


@ti.func
def column(m: ti.template(), l):
    """Trajectory l of a (rows, lanes) local array, as a vector."""
    return ti.Vector([m[r, l] for r in ti.static(range(m.n))])


@ti.func
def set_column(m: ti.template(), l, x):
    for r in ti.static(range(m.n)):
        m[r, l] = x[r]


def make_load_params(real, size: int):
    """``load(prm)``: the first ``size`` entries of the f64 parameter array as a vector in precision
    ``real`` (called per outer iteration: locals the compiler keeps in registers)."""

    @ti.func
    def load(prm: ti.template()):
        p = ti.Vector.zero(real, size)
        for i in ti.static(range(size)):
            p[i] = ti.cast(prm[i], real)
        return p

    return load


@ti.func
def stored(state: ti.template(), it, l):
    """Trajectory l of the device state: positions and velocities as 6-vectors."""
    return (ti.Vector([state[it, r, l] for r in ti.static(range(6))]),
            ti.Vector([state[it, 6 + r, l] for r in ti.static(range(6))]))


@ti.func
def store(state: ti.template(), it, q: ti.template(), v: ti.template(), lanes: ti.template()):
    """Write the local arrays back to the device state."""
    for l in range(lanes):
        for r in ti.static(range(6)):
            state[it, r, l] = q[r, l]
            state[it, 6 + r, l] = v[r, l]


_set_column_cache: dict = {}


def build_set_column():
    """``set_column(acc, col, values)``: column ``col`` of a (n_iter, columns, lanes) f64 array from
    (n_iter, lanes) values, so accumulators start on the device without a full host copy."""
    key = backend.program_key()
    if key not in _set_column_cache:
        acc_t = ti.types.ndarray(dtype=ti.f64, ndim=3)
        values_t = ti.types.ndarray(dtype=ti.f64, ndim=2)

        @ti.kernel
        def set_acc_column(acc: acc_t, col: ti.i32, values: values_t):
            for it, l in ti.ndrange(values.shape[0], values.shape[1]):
                acc[it, col, l] = values[it, l]

        _set_column_cache[key] = set_acc_column
    return _set_column_cache[key]


_copy_block_cache: dict = {}


def build_copy_block(dtype, ndim: int):
    """``copy_block(src, dst, start)``: iterations start .. start + len(dst) of a device array
    (n_iter, ...) into a smaller one, so the host reads a large ensemble back block by block."""
    key = (backend.program_key(), dtype, ndim)
    if key not in _copy_block_cache:
        arr = ti.types.ndarray(dtype=dtype, ndim=ndim)
        if ndim == 3:
            @ti.kernel
            def copy_block(src: arr, dst: arr, start: ti.i32):
                for i, c, l in ti.ndrange(dst.shape[0], dst.shape[1], dst.shape[2]):
                    dst[i, c, l] = src[start + i, c, l]
        else:
            @ti.kernel
            def copy_block(src: arr, dst: arr, start: ti.i32):
                for i, l in ti.ndrange(dst.shape[0], dst.shape[1]):
                    dst[i, l] = src[start + i, l]
        _copy_block_cache[key] = copy_block
    return _copy_block_cache[key]
