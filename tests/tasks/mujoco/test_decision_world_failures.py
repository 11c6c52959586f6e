"""The decision-level MuJoCo world ends a round as a failed one where the robots cannot find the box."""

import numpy as np
import pytest

from tasks.layout import LayoutStream
from tasks.mujoco.decision_world import MujocoDecisionWorld
from tasks.mujoco.perception.state_source import BoxNotFoundError


@pytest.fixture(scope="module")
def world():
    return MujocoDecisionWorld(preset="perfect", state="privileged")


def _lose_the_box(world, monkeypatch):
    def box_pose():
        raise BoxNotFoundError("nobody saw the box within the 1 s search")

    monkeypatch.setattr(world.source, "box_pose", box_pose)


def test_box_not_found_during_a_round_ends_it_as_failed(world, monkeypatch):
    layout = LayoutStream(world.task, 7).next()
    state = world.reset(np.random.default_rng(1), layout)
    assert isinstance(state, int)
    time_before = float(world.env.physics.data.time)
    _lose_the_box(world, monkeypatch)
    result = world.step((0, 1, 3))
    assert result.truncated and not result.terminated
    assert result.info["failure"] == "box_not_found" and world.failure == "box_not_found"
    assert not result.info["success"] and result.info["duration"] == 0.0
    assert float(world.env.physics.data.time) == time_before, "no physics ran"
    assert np.isfinite(result.reward)
    with pytest.raises(RuntimeError, match="reset"):
        world.step((0, 1, 3))


def test_box_not_found_at_reset_fails_the_first_step(world, monkeypatch):
    layout = LayoutStream(world.task, 8).next()
    _lose_the_box(world, monkeypatch)
    assert world.reset(np.random.default_rng(2), layout) == 0
    result = world.step((2, 4, 5))
    assert result.truncated and result.info["failure"] == "box_not_found"
    assert result.info["step"] == 1 and result.info["moved"] == [False, False, False]


def test_a_round_that_finds_the_box_reports_no_failure(world):
    world.reset(np.random.default_rng(3), LayoutStream(world.task, 9).next())
    result = world.step(tuple(int(a) for a in world.env.task.episode_parameters["pushing_locations"]))
    assert result.info["failure"] is None


def test_failure_and_executor_are_public_read_only_views():
    world = MujocoDecisionWorld(preset="perfect", state="privileged")
    assert world.failure is None and world.executor is None
    with pytest.raises(AttributeError):
        world.failure = "box_not_found"
