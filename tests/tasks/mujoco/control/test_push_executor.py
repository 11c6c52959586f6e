"""In the MuJoCo world, with the push guard, a robot whose face slides past it stops at the face's end, square to
the box, instead of turning round its corner, and approaches its location again at the next step; without it,
the same push turns it round the corner."""

from __future__ import annotations

import math

import numpy as np

from tasks.mujoco.control.executor import DecisionStepExecutor, ExecutorConfig
from tasks.mujoco.decision_world import KEEP_TOLERANCE


def test_a_robot_pushed_along_its_face_stops_at_its_end_and_approaches_again(env):
    task = env.task
    box = np.array((0.0, 0.0, 0.0))
    locations = [4, 3, 5]  # the 3-AT and a 3-DX push the long face sideways, past the 3-DX on the short face
    task.place(env.physics, box=tuple(box), robots=[task.pushing_pose(box, i, loc) for i, loc in enumerate(locations)],
               obstacles=[("bin", 3.0, 3.0)], goal=(0.0, -3.0))
    executor = DecisionStepExecutor(env, ExecutorConfig(push_guard=True))
    executor.locations = list(locations)
    report = executor.execute(locations, box, [(3.0, 3.0, 0.25)])
    assert not any(report.moved) and all(report.pushed)
    assert executor.pushes[1].lost == "face_end"
    assert list(executor.lost_face) == [p.lost is not None for p in executor.pushes]
    end_box = task.box_pose(env.physics)
    pose = task.true_poses(env.physics)[1]
    target = task.pushing_pose(end_box, 1, 3)
    assert abs(math.remainder(pose[2] - target[2], 2 * math.pi)) < math.radians(10.0)  # square to its face
    report = executor.execute(locations, end_box, [(3.0, 3.0, 0.25)])
    assert report.moved[1] and report.docked[1]  # it kept its location, yet went back to its mark


def test_a_robot_that_lost_its_face_keeps_its_location_only_square_in_front_of_it(env):
    task = env.task
    box = np.array((0.0, 0.0, 0.0))
    executor = DecisionStepExecutor(env, ExecutorConfig(keep_tolerance=KEEP_TOLERANCE))
    executor.locations = [4, 3, 5]
    poses = np.array([task.pushing_pose(box, i, loc) for i, loc in enumerate(executor.locations)])
    poses[0, 1] += 0.15  # backed off 15 cm along its normal (-y): in front of its location
    poses[1, 1] += 0.2  # 20 cm along the short face: where the face's end stopped it
    poses[2, 0] += 0.05  # 5 cm along the long face
    views = np.repeat(poses[None], 3, axis=0)
    assert executor._movers([4, 3, 5], box, views) == {}  # within the decision world's keep tolerance (0.35 m)
    executor.lost_face = np.array([True, True, False])
    assert sorted(executor._movers([4, 3, 5], box, views)) == [1]


def test_without_the_guard_the_same_push_turns_the_robot_round_the_corner(env):
    task = env.task
    box = np.array((0.0, 0.0, 0.0))
    locations = [4, 3, 5]
    task.place(env.physics, box=tuple(box), robots=[task.pushing_pose(box, i, loc) for i, loc in enumerate(locations)],
               obstacles=[("bin", 3.0, 3.0)], goal=(0.0, -3.0))
    executor = DecisionStepExecutor(env)  # push_guard off by default
    executor.locations = list(locations)
    executor.execute(locations, box, [(3.0, 3.0, 0.25)])
    assert all(p.lost is None for p in executor.pushes) and not executor.lost_face.any()
    pose, target = task.true_poses(env.physics)[1], task.pushing_pose(task.box_pose(env.physics), 1, 3)
    assert abs(math.remainder(pose[2] - target[2], 2 * math.pi)) > math.radians(20.0)
