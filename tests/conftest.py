"""Suite-wide settings and fixtures."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, settings

import nnsmc

# Numba kernels compile (or load from their on-disk cache) on first call: no per-example deadline.
settings.register_profile("nnsmc", max_examples=60, deadline=None, derandomize=False,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("nnsmc")


@pytest.fixture(scope="session")
def robot() -> nnsmc.Robot:
    return nnsmc.default_robot()
