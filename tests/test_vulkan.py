"""The GPU code path (one trajectory per thread) on Taichi's vulkan arch, against the CPU.

On a machine without a GPU, Mesa's lavapipe provides Vulkan on the CPU (Debian packages
mesa-vulkan-drivers libvulkan1, installed by .ci/run).  In CI (CI=true) a missing Vulkan is a failure,
elsewhere a skip."""
import json
import os
import subprocess
import sys

import pytest


def vulkan_available(attempts: int = 3) -> bool:
    """Whether Taichi starts on its vulkan arch; tried a few times, since lavapipe has been seen to fail
    to create its device once on a loaded machine (Taichi then falls back to the CPU)."""
    code = "import taichi as ti; ti.init(arch=ti.vulkan); import sys; " \
           "sys.exit(0 if ti.lang.impl.current_cfg().arch.name == 'vulkan' else 1)"
    return any(subprocess.run([sys.executable, "-c", code], capture_output=True, timeout=120).returncode == 0
               for _ in range(attempts))


@pytest.fixture(scope="module")
def vulkan():
    if not vulkan_available():
        if os.environ.get("CI"):
            pytest.fail("Taichi's vulkan arch is not available in CI: install mesa-vulkan-drivers libvulkan1")
        pytest.skip("no Vulkan device (install mesa-vulkan-drivers libvulkan1)")


@pytest.mark.vulkan
@pytest.mark.parametrize("model, precision, force", [("plane", "f64", "divide"), ("plane", "f32", "divide"),
                                                     ("sphere", "f64", "divide"),
                                                     pytest.param("sphere", "f32", "divide", marks=pytest.mark.slow),
                                                     pytest.param("plane", "f64", "rsqrt", marks=pytest.mark.slow)])
def test_vulkan_matches_cpu(vulkan, precision, model, force):
    """The planar kernel and the sphere's (RATTLE) on the GPU code path, against the CPU (and the rsqrt
    form of the force: with -m slow)."""
    out = subprocess.run([sys.executable, "-m", "benchmarks.gpucheck", "--arch", "vulkan", "--precision", precision,
                          "--n", "64", "--duration", "20", "--model", model, "--force", force],
                         capture_output=True, text=True, timeout=600)
    report = json.loads(out.stdout.strip().splitlines()[-1])
    assert out.returncode == 0 and report["ok"], report
