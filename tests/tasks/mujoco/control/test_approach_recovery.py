"""The approach recovers instead of giving up: a robot whose target proves unreachable falls back."""

import numpy as np

from tasks.mujoco.control.approach import TeamApproach
from tasks.mujoco.control.geometry import Footprint

FOOT = [Footprint(-0.25, 0.25, 0.25), Footprint(-0.24, 0.24, 0.19), Footprint(-0.24, 0.24, 0.19)]
BOX = np.array([0.0, 0.0, 0.0, 0.6, 0.4])


def _views(poses):
    return np.repeat(np.asarray(poses, dtype=float)[None], 3, axis=0)


def _run(team, views, steps):
    for _ in range(steps):
        team.step(views)


def test_an_unreachable_target_falls_back_to_the_location_it_came_from():
    poses = [(-2.0, -2.0, 0.0), (2.5, 2.5, 0.0), (2.5, -2.5, 0.0)]
    target = np.array([-0.89, 0.0, 0.0])  # the rear face's pushing pose ...
    obstacle = np.array([[-1.1, 0.0, 0.3]])  # ... with an obstacle standing on it
    fallback = np.array([0.0, -0.69, np.pi / 2])  # the right face, free
    team = TeamApproach(FOOT, 4.0)
    team.start({0: target}, [0, 1, 2], BOX, obstacle, _views(poses), fallbacks={0: (fallback, None)})
    _run(team, _views(poses), 12)
    assert team.fell_back == {0}
    assert np.allclose(team.targets[0], fallback)
    assert team._movers[0].state == "moving", "it drives to the location it came from"


def test_without_a_fallback_an_unreachable_target_fails():
    poses = [(-2.0, -2.0, 0.0), (2.5, 2.5, 0.0), (2.5, -2.5, 0.0)]
    team = TeamApproach(FOOT, 4.0)
    team.start({0: np.array([-0.89, 0.0, 0.0])}, [0, 1, 2], BOX, np.array([[-1.1, 0.0, 0.3]]), _views(poses))
    _run(team, _views(poses), 12)
    assert team.finished and not team.docked(0) and team.fell_back == set()


def test_a_newly_found_obstacle_on_the_route_stops_the_robot_to_plan_again():
    poses = [(-3.0, -2.0, 0.0), (2.5, 2.5, 0.0), (2.5, 2.8, 0.0)]
    team = TeamApproach(FOOT, 4.0)
    team.start({0: np.array([-0.89, 0.0, 0.0])}, [0, 1, 2], BOX, np.zeros((0, 3)), _views(poses))
    _run(team, _views(poses), 3)
    mover = team._movers[0]
    assert mover.state == "moving" and mover.transit
    legs = [m for m in mover.queue if any(m is leg for leg in mover.transit)]
    middle = 0.5 * (legs[0].start + legs[0].end)
    assert team.update_obstacles(np.zeros((0, 3))) == []  # nothing new
    assert team.update_obstacles(np.array([[*middle, 0.2]])) == [0]
    assert mover.state == "waiting" and not mover.queue
    _run(team, _views(poses), 6)
    assert mover.state == "moving", "it planned again round the obstacle"
