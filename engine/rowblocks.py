"""Independent per-row array work in cache-sized blocks, on all cores.

NumPy runs each operation over the whole array before the next one starts, so a formula of a few
dozen operations on 10^6 initial states streams a dozen 48 MB temporaries through memory; on blocks of
:data:`ROW_BLOCK` rows the temporaries stay in cache (the normal-mode energy of 10^6 states: 2.5 s in
one call, 0.9 s in blocks on one core, 0.5 s on two; benchmarks/RESULTS.md).  NumPy releases the GIL
in its array loops, so blocks run on :data:`THREADS` threads.  Rows are independent and every
operation is elementwise per row, so the results are the same bits as one call over all rows
(tested), whatever the block size or the thread count.
"""
from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

ROW_BLOCK = 1 << 14
"""Rows per block: a block's temporaries (16384 states x 6 coordinates x 8 B = 0.8 MB each) stay in the
caches (blocks of 4096, 16384 and 65536 rows measured 0.96, 0.88 and 0.95 s for 10^6 states on one core)."""

THREADS = os.cpu_count() or 1
"""Threads that work on blocks at once."""


def each(work, pieces: list) -> list:
    """``work(piece)`` for every piece, on up to THREADS threads; results in the pieces' order.  The
    caller's floating-point error handling (``np.errstate``, which is per thread) holds in the threads."""
    if THREADS <= 1 or len(pieces) <= 1:
        return [work(p) for p in pieces]
    handling = np.geterr()

    def under_callers_errstate(piece):
        with np.errstate(**handling):
            return work(piece)
    with ThreadPoolExecutor(min(THREADS, len(pieces))) as pool:
        return list(pool.map(under_callers_errstate, pieces))


def map_rows(work, n: int, block: int | None = None):
    """``work(rows)`` for consecutive slices ``rows`` of at most ``block`` (default :data:`ROW_BLOCK`) of
    n rows, the outputs (an array, or a tuple of arrays, with one leading entry per row) joined along
    their first axis as if ``work(slice(0, n))`` had been called once.  Each block's output is written
    into the whole output as soon as it is made (the first block sets the arrays' dtypes and trailing
    shapes, which every block must give: ValueError otherwise), so the blocks' outputs are never held all
    at once beside their join."""
    block = block or ROW_BLOCK
    pieces = [slice(a, min(a + block, n)) for a in range(0, n, block)] or [slice(0, 0)]
    first = work(pieces[0])
    if len(pieces) == 1:
        return first
    one = not isinstance(first, tuple)
    outputs = tuple(np.empty((n,) + part.shape[1:], part.dtype) for part in ((first,) if one else first))

    def put(rows, parts):
        for out, part in zip(outputs, (parts,) if one else parts):
            if part.dtype != out.dtype or part.shape != (rows.stop - rows.start,) + out.shape[1:]:
                raise ValueError(f"map_rows: rows {rows.start}..{rows.stop} gave {part.dtype} {part.shape}, the first "
                                 f"block {out.dtype} (rows,) + {out.shape[1:]}: every block must give the same kind")
            out[rows] = part

    put(pieces[0], first)
    each(lambda rows: put(rows, work(rows)), pieces[1:])
    return outputs[0] if one else outputs
