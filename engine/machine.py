"""The machine type a run's bits belong to: the reproducibility promise of docs/store.md.

The same study on the same machine type gives the same numbers to the bit.  What makes a *type* here
is what can change a rounding: the CPU architecture, its vector instruction set (LLVM compiles the
Taichi kernel for the host CPU; OpenBLAS picks its kernels by it) and the SIMD paths NumPy dispatches
to at run time (its reductions and transcendental functions round differently on AVX-512 than on
AVX2).  :func:`signature` names these in one short string; the manifest records it with the run
(``versions.machine``), and the bit-identity tests compare exactly only where it matches.
"""
from __future__ import annotations

import functools
import platform
from pathlib import Path

X86_LEVELS = (("avx512", ("avx512f",)), ("avx2", ("avx2", "fma")), ("avx", ("avx",)), ("sse4", ("sse4_2",)))
"""x86 vector levels, widest first, and the /proc/cpuinfo flags each needs."""


def _cpuinfo() -> tuple[str, set[str]]:
    """(model name, flags) from /proc/cpuinfo; empty where there is none (macOS, Windows)."""
    try:
        text = Path("/proc/cpuinfo").read_text(errors="replace")
    except OSError:
        return "", set()
    model, flags = "", set()
    for line in text.splitlines():
        key, _, value = line.partition(":")
        key = key.strip().lower()
        if key in ("model name", "hardware", "cpu model") and not model:
            model = value.strip()
        elif key in ("flags", "features") and not flags:
            flags = set(value.split())
    return model, flags


def vector_level() -> str:
    """The CPU's widest vector instruction set: avx512, avx2 (with FMA), avx, sse4 on x86; the
    architecture's own name elsewhere (aarch64 always has NEON and FMA)."""
    arch = platform.machine().lower()
    _, flags = _cpuinfo()
    if arch in ("x86_64", "amd64", "i686", "i386"):
        for name, needs in X86_LEVELS:
            if flags and all(f in flags for f in needs):
                return name
        return "x86" if not flags else "baseline"
    return "sve" if "sve" in flags else arch


def numpy_simd() -> str:
    """The widest SIMD target NumPy dispatches to now (``NPY_DISABLE_CPU_FEATURES`` narrows it)."""
    try:
        from numpy._core._multiarray_umath import __cpu_baseline__, __cpu_dispatch__, __cpu_features__
    except ImportError:  # NumPy 1.x
        from numpy.core._multiarray_umath import __cpu_baseline__, __cpu_dispatch__, __cpu_features__
    enabled = [t for t in __cpu_dispatch__ if __cpu_features__.get(t)]
    return (enabled or list(__cpu_baseline__) or ["none"])[-1]


@functools.cache
def signature() -> str:
    """``ARCH-VECTOR-numpy:TARGET``, e.g. ``x86_64-avx512-numpy:X86_V4``: runs with the same signature
    give the same bits."""
    return f"{platform.machine().lower()}-{vector_level()}-numpy:{numpy_simd()}"


def cpu_identity() -> str:
    """CPU family, model and stepping (x86) or part and variant (ARM) from /proc/cpuinfo, where there is
    one: a VM's model name is often only "AMD EPYC", and two generations behind it differ in speed."""
    wanted = ("cpu family", "model", "stepping", "cpu part", "cpu variant")
    fields = {}
    try:
        lines = Path("/proc/cpuinfo").read_text(errors="replace").splitlines()
    except OSError:
        lines = []
    for line in lines:
        if not line.strip() and fields:  # the first processor's block is enough
            break
        key, _, value = line.partition(":")
        key = key.strip().lower()
        if key in wanted and key not in fields:
            fields[key] = value.strip()
    return "-".join(f"{k}={v}" for k, v in sorted(fields.items())) or platform.processor() or "unknown"


def description() -> str:
    """The CPU's model name, for people (not part of the signature: two models of one type agree)."""
    return _cpuinfo()[0] or platform.processor() or platform.machine()
