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


def _sweep(leg, heading, foot):
    from tasks.mujoco.control.geometry import rectangle

    return [rectangle((*(leg.start + t * (leg.end - leg.start)), heading), foot) for t in np.linspace(0, 1, 30)]


def test_robots_backing_out_together_keep_clear_of_each_others_sweep():
    from tasks.mujoco.control.geometry import rectangles_overlap

    box = np.array([0.45, 0.2, 0.0, 0.6, 0.4])
    # Two 3-DX just above the box's top face, their backs turned toward each other's way out.
    poses = [(2.5, -2.5, 0.0), (0.0, 0.95, np.radians(210.0)), (0.9, 0.95, np.radians(-30.0))]
    targets = {1: np.array([-0.45, -1.5, 0.0]), 2: np.array([1.35, -1.5, 0.0])}
    team = TeamApproach(FOOT, 4.0)
    views = _views(poses)
    alone = team  # each robot's own way out, ignoring the other's motion, crosses the other's
    alone.targets, alone.box_rect, alone.obstacles = targets, box, np.zeros((0, 3))
    first, second = alone._undock(1, views[1]), alone._undock(2, views[2])
    assert first and second
    crossing = any(rectangles_overlap(a, b) for a in _sweep(first[0], poses[1][2], FOOT[1])
                   for b in _sweep(second[0], poses[2][2], FOOT[2]))
    assert crossing, "the layout must make the two straight ways out meet"
    team = TeamApproach(FOOT, 4.0)
    team.start(targets, [1, 2], box, np.zeros((0, 3)), views)
    legs = {i: team._movers[i].queue for i in (1, 2)}
    sweeps = {i: [r for leg in legs[i] for r in _sweep(leg, poses[i][2], FOOT[i])] for i in (1, 2)}
    assert not any(rectangles_overlap(a, b) for a in sweeps[1] for b in sweeps[2])
    assert legs[1], "the first in priority order backs out as before"


def test_a_refused_plan_is_asked_again_only_once_something_changed():
    poses = [(-2.0, -2.0, 0.0), (2.5, 2.5, 0.0), (2.5, -2.5, 0.0)]
    team = TeamApproach(FOOT, 4.0)
    team.start({0: np.array([-0.89, 0.0, 0.0])}, [0, 1, 2], BOX, np.array([[-1.1, 0.0, 0.3]]), _views(poses))
    searched = []
    inner = team._plan
    team._plan = lambda *args: searched.append(args[0]) or inner(*args)
    view = _views(poses)[0]
    assert team.plan(0, view) is None and team.plan(0, view) is None
    assert searched == [0], "the same question is answered from the refusal"
    moved = view.copy()
    moved[1, 0] += 0.1  # a peer moved: the scene changed
    assert team.plan(0, moved) is None
    assert searched == [0, 0]
    team.obstacles = np.zeros((0, 3))  # the obstacle proved a ghost: the target is reachable now
    assert team.plan(0, view) is not None


def test_a_robot_that_docked_across_the_only_way_of_a_waiting_one_makes_way():
    # Seed 0's trial 17 of the approach trials, as the robots saw it: the box near the arena's corner, the
    # 3-AT (robot 0) docked at its front face, robot 2 keeping the rear face, robot 1 on its way to the left
    # face: round the front it passes only where the 3-AT stands.
    foot = [Footprint(-0.254, 0.254, 0.249), Footprint(-0.288, 0.198, 0.191), Footprint(-0.288, 0.198, 0.191)]
    box = np.array([-2.524, 2.454, 0.825, 0.6, 0.4])
    obstacles = np.array([[-1.341, -0.908, 0.25]])
    poses = [(-1.916, 3.114, -2.318), (-2.067, 1.631, 2.392), (-3.095, 1.826, 0.858)]
    targets = {0: np.array(poses[0]), 1: np.array([-3.203, 2.672, -0.746])}
    views = _views(poses)
    team = TeamApproach(foot, 4.0)
    team.start(targets, [0, 1], box, obstacles, views)
    team._movers[0].queue, team._movers[0].state = [], "docked"  # robot 0 has docked in this step
    assert team.plan(1, views[1]) is None and team.plan(1, views[1], tight=True) is None
    assert team.plan(1, views[1], skip=(0,)) is not None, "the layout must leave robot 1 a way without robot 0"
    team.step(views)
    mover = team._movers[0]
    assert mover.state == "waiting" and mover.queue and mover.queue[0].reverse, "robot 0 backs out of its face"
    assert team._yielding(0) and team._movers[1].state != "failed" and team.fell_back == set()
    team.step(views)  # robot 0 has not moved yet (the views are frozen): it waits for robot 1, which waits
    assert team._movers[0].state == "waiting"
