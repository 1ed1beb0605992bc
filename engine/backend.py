"""The one place that initialises Taichi: arch, precision and threads, with clear errors.

Taichi holds one runtime per process.  :func:`ensure` (re)initialises it only when the requested
configuration differs from the running one, so repeated ``simulate`` calls in a notebook do not pay
for a restart.  Re-initialising frees every Taichi field, so an :class:`~engine.ensemble.Ensemble`
is only valid until the next change of arch or precision.
"""
from __future__ import annotations

import contextlib
import os
import sys

from dataclasses import dataclass

from .errors import BackendError  # noqa: F401 (raised here, re-exported)
from .integration import ARCHES, PRECISIONS, check_choice


@dataclass(frozen=True)
class BackendConfig:
    arch: str = "cpu"
    precision: str = "f64"
    threads: int | None = None  # CPU threads; None = all cores


_current: BackendConfig | None = None
_resolved_arch: str | None = None
_generation = 0
"""How many times ensure() has (re)initialised Taichi: part of every compiled-kernel cache key."""


def program_key() -> tuple[int, int]:
    """A key of the Taichi program that kernels compiled now belong to: the initialisation count with the
    program's id.  The id alone is not enough: after a re-initialisation (another thread count) the new
    program can reuse the freed one's id, and a cache keyed by it would hand back kernels of the old
    program (Taichi: "argument not found")."""
    import taichi as ti

    return _generation, id(ti.lang.impl.get_runtime().prog)


def validate(arch: str, precision: str) -> None:
    check_choice("arch", arch, ARCHES)
    check_choice("precision", precision, PRECISIONS)


def ensure(arch: str = "cpu", precision: str = "f64", threads: int | None = None) -> str:
    """Initialise Taichi for (arch, precision) unless it already runs so; return the arch in use.

    ``auto`` takes the first GPU Taichi finds (CUDA, then Vulkan, ...) and falls back to the CPU.
    A GPU arch that is not available, or f64 on a device without 64-bit floats, raises
    :class:`BackendError` with one line saying what to do instead.
    """
    global _current, _resolved_arch, _generation
    validate(arch, precision)
    if threads is not None and threads < 1:
        raise ValueError(f"threads must be >= 1; got {threads}")
    config = BackendConfig(arch, precision, threads)
    if config == _current:
        return _resolved_arch
    import taichi as ti

    ti_arch = {"cpu": ti.cpu, "cuda": ti.cuda, "vulkan": ti.vulkan, "auto": ti.gpu}[arch]
    kwargs = dict(
        arch=ti_arch,
        default_fp=ti.f64 if precision == "f64" else ti.f32,
        default_ip=ti.i32,
        offline_cache=True,
        log_level=ti.WARN,
        unrolling_limit=0,
    )
    if threads is not None:
        kwargs["cpu_max_num_threads"] = threads
    try:
        with contextlib.redirect_stdout(sys.stderr), _stderr_held() as held:  # stdout is the program's
            ti.init(**kwargs)
        held.replay()  # "[Taichi] Starting on arch=...", and any warning
    except RuntimeError as e:  # Taichi's own failures (its memory pool refused by ulimit -v, a broken driver)
        _current = None
        text = str(e).strip().splitlines()[-1] if str(e).strip() else type(e).__name__
        hint = (": the process may use less memory than Taichi reserves (ulimit -v?); raise the limit"
                if "alloc" in text.lower() or "memory" in text.lower() else "")
        raise BackendError(f"Taichi could not start on arch {arch!r} ({text}){hint}") from None
    _generation += 1
    resolved = ti.lang.impl.current_cfg().arch.name
    resolved = {"x64": "cpu", "arm64": "cpu"}.get(resolved, resolved)
    if arch in ("cuda", "vulkan") and resolved != arch:
        _current = None
        raise BackendError(f"arch {arch!r} is not available on this machine (Taichi fell back to {resolved}); "
                           "use --arch cpu or install the GPU driver")
    if precision == "f64" and not _supports_f64(ti):
        _current = None
        raise BackendError(f"precision f64 is not supported by arch {resolved!r} on this device; use --precision f32")
    _current, _resolved_arch = config, resolved
    return resolved


class _Held:
    text = ""

    def replay(self) -> None:
        sys.stderr.write(self.text)
        sys.stderr.flush()


@contextlib.contextmanager
def _stderr_held():
    """Hold what Taichi's C++ logger writes to file descriptor 2 while it initialises: replayed after a
    start (:meth:`_Held.replay`), dropped after a failure, whose one-line BackendError says it instead
    of Taichi's own "[E ...]" line beside it."""
    import tempfile

    sys.stderr.flush()
    held, saved = _Held(), os.dup(2)
    with tempfile.TemporaryFile() as f:
        os.dup2(f.fileno(), 2)
        try:
            yield held
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            f.seek(0)
            held.text = f.read().decode(errors="replace")


def _supports_f64(ti) -> bool:
    """Probe 64-bit float support by running a kernel whose result is wrong in f32."""
    try:
        probe = ti.field(ti.f64, shape=())

        @ti.kernel
        def _probe():
            probe[None] = ti.cast(1.0, ti.f64) + ti.cast(1e-12, ti.f64)

        _probe()
        return abs(probe[None] - (1.0 + 1e-12)) < 1e-15
    except Exception:  # the device rejects f64 code
        return False

