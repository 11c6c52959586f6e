"""Fixtures of the detector tests: a scripted `perfect` world and the looking robot's perceiver, per module."""

import pytest

from tasks.mujoco.perception.perceiver import RobotPerceiver

from ..helpers import scripted_env
from .views import LOOKER


@pytest.fixture(scope="module")
def env():
    return scripted_env("perfect")


@pytest.fixture(scope="module")
def perceiver(env):
    p = RobotPerceiver(env.task.robots[LOOKER], env.physics)
    yield p
    p.close()
