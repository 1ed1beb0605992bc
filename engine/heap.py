"""Handing the C heap's free memory back to the operating system between a run's phases.

The plan of a 10^6-cell map makes and frees many arrays of 8-50 MB.  glibc's malloc serves a large
request with its own memory map, but after the first such map is freed it raises its threshold to that
size (up to 32 MB), so later arrays of that size come from the heap, and the heap's free pages stay in the
process's resident memory until the heap is trimmed: 55 MiB at the end of the map's plan, about 50 through
its integration (measured with /proc/self/status; benchmarks/RESULTS.md, "A map's host memory").  Trimming once per phase keeps the fast reuse within a
phase and returns what a phase leaves free before the next, larger one allocates its arrays.
"""
from __future__ import annotations

import ctypes
import functools


@functools.cache
def _malloc_trim():
    """glibc's ``malloc_trim``, or None where the C library has none (macOS, musl, Windows)."""
    try:  # the symbols the process has loaded (find_library would run ldconfig in a subprocess)
        return ctypes.CDLL(None).malloc_trim
    except (OSError, AttributeError, TypeError):
        return None


def release_free_memory() -> bool:
    """Return the heap's free pages to the operating system (``malloc_trim(0)``: the free memory at the
    heap's top and, since glibc 2.8, the whole free pages inside it).  True if the C library has it and
    released something; it changes no value, only the process's resident memory."""
    trim = _malloc_trim()
    return bool(trim(0)) if trim is not None else False
