"""Moving device arrays to and from the host.

On the CPU arch a Taichi ndarray lives in this process's memory, so the host can read and write it in
place: a NumPy view of the array's own buffer costs nothing, and a copy into or out of it runs at memory
speed (a 376 MB accumulator array read in 0.08 s on the 2-core EPYC, against 0.5 s through Taichi's
``to_numpy``, which copies element by element in a kernel; written in 0.03 s against 0.5 s through
``from_numpy``, zeroed in 0.02 s against 0.45 s through ``fill``; benchmarks/RESULTS.md).  On a GPU the
memory is the device's: there :func:`host_view` answers None and the others use Taichi's copies.
"""
from __future__ import annotations

import numpy as np


class _Buffer:
    """The array interface of an ndarray's memory; it holds the ndarray, so a view keeps it alive."""

    def __init__(self, a, address: int, dtype: np.dtype):
        self.owner = a
        self.__array_interface__ = {"shape": tuple(a.shape), "typestr": dtype.str, "data": (address, False),
                                    "version": 3}


def host_view(a) -> np.ndarray | None:
    """A writable NumPy view of Taichi ndarray ``a``'s memory where it is host memory (the CPU arch),
    else None.  The launches queued before are finished first; a launch after the view is taken
    changes what it shows.  The view keeps ``a`` alive but not the Taichi program: it is valid until
    Taichi is re-initialised (engine.backend.ensure with another configuration frees every ndarray), so
    callers copy what they keep."""
    import taichi as ti
    from taichi.lang import impl
    from taichi.lang.util import to_numpy_type

    if impl.current_cfg().arch not in (ti.x64, ti.arm64) or tuple(a.element_shape):
        return None
    runtime = impl.get_runtime()
    runtime.sync()
    address = runtime.prog.get_ndarray_data_ptr_as_int(a.arr)
    return np.asarray(_Buffer(a, address, np.dtype(to_numpy_type(a.dtype))))


def to_host(a) -> np.ndarray:
    """A NumPy copy of Taichi ndarray ``a`` (of its view on the CPU, else ``to_numpy``)."""
    view = host_view(a)
    return view.copy() if view is not None else a.to_numpy()


def from_host(a, values: np.ndarray) -> None:
    """Write ``values`` (``a``'s shape, cast to its dtype) into Taichi ndarray ``a``: in place where its
    memory is the host's, else through ``from_numpy``.  ValueError for another shape (never broadcast)."""
    if tuple(np.shape(values)) != tuple(a.shape):
        raise ValueError(f"cannot write an array of shape {np.shape(values)} into a device array of shape {tuple(a.shape)}")
    view = host_view(a)
    if view is not None:
        view[...] = values
    else:
        a.from_numpy(np.ascontiguousarray(values))


def fill(a, value) -> None:
    """Set every element of Taichi ndarray ``a`` to ``value`` (in place on the CPU arch)."""
    view = host_view(a)
    if view is not None:
        view.fill(value)
    else:
        a.fill(value)
