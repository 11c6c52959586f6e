"""The ``perceived`` world-state source on the MuJoCo world: the team's box estimate, the search when
nobody sees the box (found, or a failed round), and obstacles from the laser returns the box leaves."""

import math

import numpy as np
import pytest

from tasks.mujoco.perception.laser_box import laser_segments
from tasks.mujoco.perception.obstacle_map import LONGEST_OBSTACLE, ObstacleMap, world_hits
from tasks.mujoco.perception.search import SearchConfig
from tasks.mujoco.perception.state_source import BoxNotFoundError, PerceivedState
from tasks.mujoco.state_sources import SensedState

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


class _PlainMapping(SensedState):
    """The sensed source with a second obstacle map fed the plain way: every new scan segmented, its long
    runs read as max range, its returns put into the world and explained anew (with the robots' drift slack),
    none from a robot the source counts as lost."""

    def reset(self):
        super().reset()
        self.plain = ObstacleMap(self.map.half_arena, self.map.half_box, self.map.config)
        self._plain_last = [None] * self._n

    def _map_scans(self, observation):
        super()._map_scans(observation)  # first: it decides which robots are lost on this scan
        for i, obs in enumerate(observation):
            ranges = np.asarray(obs["laser"], dtype=float)
            if self._plain_last[i] is not None and np.array_equal(ranges, self._plain_last[i]):
                continue
            self._plain_last[i] = ranges
            if self.lost[i]:
                continue
            others = [j for j in range(self._n) if j != i]
            peers = np.asarray(obs["peer_pose_estimates"], dtype=float).reshape(-1, 3)
            peers = np.array([self._aligned(p, j) for p, j in zip(peers, others)]).reshape(-1, 3)
            pose = self._aligned(obs["pose_estimate"], i)
            self.plain.clear_free(self.lasers[i], ranges, pose)
            off = ranges.copy()
            for seg in laser_segments(self.lasers[i], ranges, self.lines):
                if seg.length > LONGEST_OBSTACLE:
                    off[seg.beams] = self.lasers[i].max_range
            hits = world_hits(self.lasers[i], off, pose)
            slack = self._slack(i)
            peer_slack = np.array([np.maximum(slack, self._slack(j)) for j in others]).reshape(-1, 2)
            explained = self.plain.explained(hits, self._estimate, peers, self._radii[others], slack, peer_slack)
            self.plain.add(hits, self._estimate, peers, self._radii[others], pose[:2], explained)


def test_sensed_obstacle_map_is_the_plain_ones_bit_for_bit():
    """Robots turning beside the box (its estimate off), a bin and a crate, with realistic noise: scan after
    scan the source's map (returns explained once, unsegmented scans where everything is explained, fits
    kept) holds the same cells, seen from the same places, in the same order, with the same discs as the
    plain way."""
    env = scripted_env("realistic")
    box = (0.0, 0.0, 0.3)
    robots = [robot_at_distance(box, 0.3, 1.0, 0.0), robot_at_distance(box, 0.3 + math.pi / 2, 1.2, 0.4),
              robot_at_distance(box, 0.3 + math.pi, 1.1, -0.3)]
    timestep = _start(env, box, robots, [("bin", 0.9, 1.5), ("crate", -1.6, 0.4)])
    source = _PlainMapping(env)
    source.reset()
    source.observe(timestep.observation)
    # The box known from the start, but 0.6 m off: its faces, long straight runs, are left unexplained.
    source._estimate, source._looked_at = np.array(box) + (0.6, 0.0, 0.0), source._now()
    turn = [np.array([0.6, -0.6]), np.array([-0.5, 0.5]), np.array([0.4, -0.4])]
    kept = 0
    for _ in range(40):
        source.observe(env.step(turn).observation)
        assert list(source.map._cells.items()) == list(source.plain._cells.items())
        assert np.array_equal(source.obstacles(), source.plain.discs())
        kept = max(kept, len(source.map._cells))
    assert kept > 5 and len(source.obstacles()), "the scans kept cells and found obstacles"
