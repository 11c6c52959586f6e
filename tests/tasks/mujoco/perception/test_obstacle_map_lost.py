"""The sensed source's obstacle map in the MuJoCo world (``state_sources.SensedState``): a robot whose aligned pose
is wrong by more than its slack (its laser puts a box face where neither the box nor a wall is) keeps its scans
off the map until it is aligned again, while a peer with a good pose still maps a real bin."""

import math

import numpy as np

from tasks.mujoco.state_sources import SensedState

from ..helpers import PARKED, scripted_env
from .views import robot_at_distance

BOX = (0.0, 0.0, 0.3)
BIN = (1.3, 1.4)


def _scan_steps(env):
    cfg = env.task.config
    return round(cfg.sensing_period / cfg.control_timestep) + 1


def _shifted(observation, robot, shift):
    """The observation with ``robot``'s pose estimate (and the one its peers hold of it) moved by ``shift``."""
    out = [dict(o) for o in observation]
    out[robot]["pose_estimate"] = np.asarray(out[robot]["pose_estimate"], dtype=float) + (*shift, 0.0)
    for i, o in enumerate(out):
        if i != robot:
            peers = np.asarray(o["peer_pose_estimates"], dtype=float).reshape(-1, 3).copy()
            peers[robot - (robot > i)] += (*shift, 0.0)
            o["peer_pose_estimates"] = peers
    return out


def _near_bin(discs):
    return [d for d in discs if math.hypot(d[0] - BIN[0], d[1] - BIN[1]) < 0.35]


def test_a_robot_that_sees_the_box_where_its_pose_puts_none_stays_off_the_map():
    env = scripted_env("realistic")
    robots = list(PARKED)
    robots[0] = robot_at_distance(BOX, 0.3 + math.pi / 2, 0.9, 0.0)  # before the long face, the bin to its right
    robots[1] = robot_at_distance(BOX, 0.3, 1.0, -0.6)  # before a short face, turned to see the bin
    env.task.place(env.physics, box=BOX, robots=robots, obstacles=[("bin", *BIN)], goal=(3.0, -3.0))
    stop = [np.zeros(2)] * 3
    for _ in range(_scan_steps(env)):
        timestep = env.step(stop)
    source = SensedState(env)
    source.reset()
    source.observe(timestep.observation)
    source._estimate, source._looked_at = np.array(BOX), -math.inf  # the box known: the next look aligns them
    for _ in range(2 * _scan_steps(env)):
        source.observe(env.step(stop).observation)
    assert source.fixed_axes[0] is not None and source.fixed_axes[1] is not None
    assert not any(source.lost) and _near_bin(source.obstacles())

    # Robot 0's dead reckoning jumps 2 m along the box's long axis: its face lines no longer match the box, so
    # its alignment stays the old one (stale now: the jump is travel), and what it scans lies 2 m off.
    shift = -2.0 * np.array([math.cos(BOX[2]), math.sin(BOX[2])])  # away from the bin
    source.map.clear()
    for _ in range(3 * _scan_steps(env)):
        source.observe(_shifted(env.step(stop).observation, 0, shift))
    assert source.lost == [True, False, False]
    discs = source.obstacles()
    assert len(discs) == len(_near_bin(discs)) == 1, discs  # the bin from robot 1, nothing from robot 0

    # The same scans with robot 0 counted as never aligned (the rule off for it): the bin it sees 2 m off is a phantom.
    source.map.clear()
    source.lost[0], source.fixed_axes[0], source._looked_at = False, None, math.inf
    for _ in range(3 * _scan_steps(env)):
        source.observe(_shifted(env.step(stop).observation, 0, shift))
    assert len(source.obstacles()) > len(_near_bin(source.obstacles()))
