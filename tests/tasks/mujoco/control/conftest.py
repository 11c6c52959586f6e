"""Fixtures of the drive-controller tests."""

import pytest

from tasks.box_task import BoxPushingTask
from tasks.mujoco import Randomization, make_env


@pytest.fixture(scope="module")
def env():
    """A MuJoCo world with the `realistic` preset, nominal models and no obstacles at reset (one slot for
    placing one), reset once per test module."""
    env = make_env("realistic", seed=5, definition=BoxPushingTask(obstacle_count_range=(0, 0)), obstacle_slots=1,
                   randomization=Randomization.nominal())
    env.reset()
    return env
