"""Substitute pushing locations: a chosen location without room for the robot gives way to a free one."""

import math

import numpy as np

from tasks.box_task import BoxPushingTask
from tasks.mujoco.control.geometry import Footprint, Scene
from tasks.mujoco.control.substitution import has_room, substitute_locations

TASK = BoxPushingTask()
FOOT = Footprint(rear=-0.24, front=0.24, half_width=0.19)


def pushing_pose(box):
    def pose(i, loc):
        del i
        p = TASK.pushing_locations[loc]
        c, s = math.cos(box[2]), math.sin(box[2])
        nx, ny = c * p.normal[0] - s * p.normal[1], s * p.normal[0] + c * p.normal[1]
        back = FOOT.front + 0.05
        return (box[0] + c * p.contact[0] - s * p.contact[1] - nx * back,
                box[1] + s * p.contact[0] + c * p.contact[1] - ny * back, math.atan2(ny, nx))
    return pose


def test_a_face_against_the_wall_has_no_room():
    box = (0.0, -3.35, 0.0)  # the long face y = -3.75 lies 0.25 m from the wall at y = -4
    pose = pushing_pose(box)
    scene = Scene(4.0)
    assert not has_room(pose(0, 1), FOOT, scene, 0.03)  # right face (toward the wall)
    assert has_room(pose(0, 4), FOOT, scene, 0.03)  # left face, open
    assert has_room(pose(0, 0), FOOT, scene, 0.03)


def test_substitution_keeps_feasible_choices_and_prefers_the_current_location():
    box = (0.0, -3.35, 0.0)
    pose = pushing_pose(box)
    scene = Scene(4.0)
    poses = np.array([pose(0, 3), pose(1, 0), pose(2, 4)])
    chosen, flags = substitute_locations([1, 0, 4], [3, 0, 4], poses, pose, [FOOT] * 3, scene, 6, 0.03)
    assert chosen == [3, 0, 4] and flags == [True, False, False]  # robot 0 stays where it stands
    # Where its current location is taken, the nearest free location with room.
    chosen, flags = substitute_locations([1, 3, 4], [3, 0, 4], poses, pose, [FOOT] * 3, scene, 6, 0.03)
    assert flags == [True, False, False] and chosen[0] not in (1, 2, 3, 4)
    assert has_room(pose(0, chosen[0]), FOOT, scene, 0.03)
    expected = min((0, 5), key=lambda loc: np.hypot(*(np.array(pose(0, loc)[:2]) - poses[0, :2])))
    assert chosen[0] == expected


def test_an_obstacle_in_front_of_a_face_takes_its_room():
    box = (0.0, 0.0, 0.0)
    pose = pushing_pose(box)
    x, y, _ = pose(0, 0)
    scene = Scene(4.0, [(x - 0.2, y, 0.25)])
    assert not has_room(pose(0, 0), FOOT, scene, 0.03)
    chosen, flags = substitute_locations([0, 1, 2], [None] * 3, np.zeros((3, 3)), pose, [FOOT] * 3, scene, 6, 0.03)
    assert flags == [True, False, False] and chosen[0] in (3, 4, 5)
    chosen, flags = substitute_locations([3, 1, 2], None, np.zeros((3, 3)), pose, [FOOT] * 3, scene, 6, 0.03)
    assert chosen == [3, 1, 2] and not any(flags)
