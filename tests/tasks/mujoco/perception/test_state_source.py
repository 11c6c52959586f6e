"""The ``perceived`` world-state source on the MuJoCo world: the team's box estimate, the search when
nobody sees the box (found, or a failed round), and obstacles from the laser returns the box leaves."""

import math

import numpy as np
import pytest

from tasks.mujoco.perception.search import SearchConfig
from tasks.mujoco.perception.state_source import BoxNotFoundError, PerceivedState

from ..helpers import PARKED, scripted_env
from .views import robot_at_distance


def _scan_steps(env):
    cfg = env.task.config
    return round(cfg.sensing_period / cfg.control_timestep) + 1


def _start(env, box, robots, obstacles=(), goal=(3.0, 3.0)):
    # The goal away from the box: a box at its goal ends the episode, and the next step would reset the env.
    env.task.place(env.physics, box=box, robots=robots, obstacles=list(obstacles), goal=goal)
    for _ in range(_scan_steps(env)):  # a laser scan of the placed layout
        timestep = env.step([np.zeros(2)] * len(env.action_spec()))
    return timestep


@pytest.fixture(scope="module")
def env():
    return scripted_env("perfect")


def test_team_estimate_and_obstacles(env):
    """Two robots see the box from 1 m; the third, parked, sees nothing and uses the team's estimate. A bin
    beside the box becomes an obstacle disc; the box itself does not."""
    box = (0.0, 0.0, 0.3)
    robots = list(PARKED)
    robots[0] = robot_at_distance(box, 0.3, 1.0, 0.0)
    robots[1] = robot_at_distance(box, 0.3 + math.pi / 2, 1.0, 0.0)
    timestep = _start(env, box, robots, [("bin", 0.9, 1.5)])
    source = PerceivedState(env)
    try:
        source.reset()
        source.observe(timestep.observation)
        pose = source.box_pose()
        assert source.search_time == 0.0
        assert [v.seen for v in source.views] == [True, True, False]
        assert source.shared[2] is None
        assert np.hypot(*(pose[:2] - box[:2])) < 0.05 and abs(pose[2] - box[2]) < math.radians(3.0)
        for _ in range(_scan_steps(env)):  # scans taken in with the box known
            source.observe(env.step([np.zeros(2)] * 3).observation)
        discs = source.obstacles()
        near_bin = [d for d in discs if math.hypot(d[0] - 0.9, d[1] - 1.5) < 0.35]
        assert near_bin, discs
        assert all(math.hypot(d[0], d[1]) > 0.9 for d in discs), discs  # nothing on the box
    finally:
        source.close()


def test_search_turns_until_the_box_is_seen(env):
    """The box 1 m behind the only robot that could see it: the robots turn in place and find it."""
    box = (0.0, 0.0, 0.0)
    robots = list(PARKED)
    x, y, yaw = robot_at_distance(box, 0.0, 1.0, 0.0)
    robots[1] = (x, y, yaw + math.pi)
    timestep = _start(env, box, robots)
    source = PerceivedState(env, search=SearchConfig(rotate_time=15.0, max_time=20.0))
    try:
        source.reset()
        source.observe(timestep.observation)
        pose = source.box_pose()
        assert 0.0 < source.search_time < 15.0
        assert np.hypot(*(pose[:2] - box[:2])) < 0.08
    finally:
        source.close()


def test_search_that_runs_out_fails_the_round(env):
    box = (3.0, 3.0, 0.0)
    robots = [(-3.0, 3.0, math.pi), (-3.0, -3.0, math.pi), (3.0, -3.0, -math.pi / 2)]
    timestep = _start(env, box, robots, goal=(0.0, 0.0))
    source = PerceivedState(env, search=SearchConfig(rotate_time=0.5, max_time=1.0))
    try:
        source.reset()
        source.observe(timestep.observation)
        with pytest.raises(BoxNotFoundError, match="within the 1 s search"):
            source.box_pose()
        assert source.search_time >= 1.0
    finally:
        source.close()
