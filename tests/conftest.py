"""Shared fixtures: the paper's parameters and a seeded generator.  The tests keep their schedule
calibrations (engine.calibration) in a cache of their own, not the user's."""
import os
import tempfile

import numpy as np
import pytest

os.environ.setdefault("THREEBODY_CACHE", tempfile.mkdtemp(prefix="threebody-test-cache-"))

from engine import Parameters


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
