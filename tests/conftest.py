"""Fixtures shared by the env-level test modules."""

import pytest

from envs import ForestEnv

SMALL_FOREST = dict(mission_distance=30.0, view_distance=15.0)  # a 30 m mission: fast to build, still a real world


@pytest.fixture(scope="module")
def env():
    """One small forest env per test module (building the world and its tiles is the slow part)."""
    e = ForestEnv(**SMALL_FOREST)
    yield e
    e.close()
