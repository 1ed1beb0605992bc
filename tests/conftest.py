"""Shared fixtures: the paper's parameters and a seeded generator.  The tests keep their schedule
calibrations (engine.calibration) in a cache of their own, not the user's."""
import gc
import os
import sys
import tempfile

import numpy as np
import pytest

os.environ.setdefault("THREEBODY_CACHE", tempfile.mkdtemp(prefix="threebody-test-cache-"))

from engine import Parameters


@pytest.fixture(autouse=True)
def _dask_leftovers_finalised_here():
    """Collect the garbage after a test that left Dask clients behind.  A client's event loop leaves
    asyncio tasks whose exceptions ("Task exception was never retrieved") are logged, tracebacks and
    all, when the garbage collector finalises them; Python 3.11 formats a traceback with ``ast.parse``,
    and a finaliser that runs inside a Taichi kernel compile (which converts ASTs too) trips CPython's
    AST recursion check there ("AST constructor recursion depth mismatch", python/cpython#106905): a
    later test's first kernel failed that way in two of this project's full runs.  Collected here, the
    finalisers run between tests."""
    yield
    client = sys.modules.get("distributed.client")
    if client is not None and len(client.Client._instances):
        gc.collect()


@pytest.fixture
def paper():
    return Parameters()


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def random_states(rng, n=20, params=None, scale=0.3):
    """Random triangles near the equilateral one with random velocities (L and P not zero)."""
    from engine import model

    params = params or Parameters()
    q = model.equilibrium_positions(params) + scale * rng.standard_normal((n, 3, 2))
    v = scale * rng.standard_normal((n, 3, 2))
    return q, v
