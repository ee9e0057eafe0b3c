"""Shared fixtures. Each room's own fixtures live in its folder's conftest.py."""

import numpy as np
import pytest


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator: tests are reproducible."""
    return np.random.default_rng(12345)
