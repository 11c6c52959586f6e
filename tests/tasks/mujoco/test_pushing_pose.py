import math

import pytest

from tasks.mujoco import make_env


@pytest.fixture(scope="module")
def env():
    e = make_env(preset="perfect", seed=3)
    e.reset()
    return e


@pytest.mark.parametrize("location", range(6))
def test_robot_faces_the_face_and_stands_off_its_contact_point(env, location):
    task = env.task
    box = (1.0, -0.5, 0.7)
    p = task.config.definition.pushing_locations[location]
    c, s = math.cos(box[2]), math.sin(box[2])
    contact = (box[0] + c * p.contact[0] - s * p.contact[1], box[1] + s * p.contact[0] + c * p.contact[1])
    normal = (c * p.normal[0] - s * p.normal[1], s * p.normal[0] + c * p.normal[1])
    for robot in range(3):
        x, y, yaw = task.pushing_pose(box, robot, location)
        assert yaw == pytest.approx(math.atan2(normal[1], normal[0]))
        gap = (contact[0] - x) * normal[0] + (contact[1] - y) * normal[1]  # along the push direction
        side = (contact[0] - x) * -normal[1] + (contact[1] - y) * normal[0]
        assert side == pytest.approx(0.0, abs=1e-12)
        assert gap == pytest.approx(task._front_extent[robot] + task.config.robot_standoff)


def test_place_puts_robots_at_their_pushing_poses(env):
    task, physics = env.task, env.physics
    box = task.box_pose(physics)
    task.place(physics, robots=[task.pushing_pose(box, i, a) for i, a in enumerate((0, 1, 2))])
    physics.forward()
    assert all(math.dist(p[:2], task.pushing_pose(box, i, a)[:2]) < 1e-9
               for i, (p, a) in enumerate(zip(task.true_poses(physics), (0, 1, 2))))
