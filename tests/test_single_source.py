"""Every copy of the box, arena, obstacle, robot and pushing-location numbers agrees with the single source,
``models.specs``: the task definition, the state encoding, the compiled MJCF models, the planar world and the
MuJoCo task's pushing poses."""

import math

import mujoco
import numpy as np
import pytest

from models import model_path
from models.specs import ARENA, BOX, OBSTACLES, PIONEER3AT, PIONEER3DX, PUSH
from tasks import state_encoding
from tasks.box_task import BoxPushingTask
from tasks.layout import footprint_radius
from tasks.planar import PlanarConfig, PlanarWorld

TASK = BoxPushingTask()
ROBOT_SPECS = {"p3at": PIONEER3AT, "p3dx": PIONEER3DX}


def _geom(name: str, geom: str):
    model = mujoco.MjModel.from_xml_path(str(model_path(name)))
    return model, model.geom(geom)


def test_the_task_definition_takes_its_numbers_from_the_specs():
    assert (TASK.box_length, TASK.box_width, TASK.box_height) == BOX.size
    assert TASK.arena_size == ARENA.size
    assert TASK.goal_radius == ARENA.goal_radius
    assert TASK.half_extents == (BOX.size[0] / 2, BOX.size[1] / 2)
    assert footprint_radius("bin") == OBSTACLES.bin_radius
    assert footprint_radius("crate") == math.hypot(OBSTACLES.crate_size[0] / 2, OBSTACLES.crate_size[1] / 2)


def test_the_state_encoding_agrees_with_the_task():
    assert state_encoding.HALF_EXTENTS == TASK.half_extents
    assert state_encoding.SENSING_RADIUS == TASK.sensing_radius


def test_the_compiled_box_arena_and_obstacles_agree():
    _, box = _geom("box", "box_geom")
    np.testing.assert_allclose(2 * box.size, BOX.size)
    np.testing.assert_allclose(box.friction[0], BOX.friction[0])
    model, floor = _geom("arena", "floor")
    np.testing.assert_allclose(2 * floor.size[:2], (TASK.arena_size, TASK.arena_size))
    for name, axis, sign in (("wall_px", 0, 1), ("wall_nx", 0, -1), ("wall_py", 1, 1), ("wall_ny", 1, -1)):
        wall = model.geom(name)
        inner = wall.pos[axis] - sign * wall.size[axis]  # the wall's face towards the arena
        assert inner == pytest.approx(sign * TASK.arena_size / 2), name
    np.testing.assert_allclose(model.geom("goal_marker").size[0], TASK.goal_radius)
    _, bin_geom = _geom("bin", "bin_geom")
    assert bin_geom.size[0] == pytest.approx(footprint_radius("bin"))
    _, crate = _geom("crate", "crate_geom")
    assert math.hypot(*crate.size[:2]) == pytest.approx(footprint_radius("crate"))


def test_the_planar_world_uses_the_task_and_the_measured_pushes():
    world = PlanarWorld()
    assert world.task == TASK
    config = world.config
    assert config == PlanarConfig()
    assert (config.box_mass, config.box_friction) == (BOX.mass, BOX.friction[0])
    assert (config.push_force("p3at"), config.push_force("p3dx")) == (PUSH.push_force_3at, PUSH.push_force_3dx)
    a, b = BOX.size[0] / 2, BOX.size[1] / 2
    contacts = [loc.contact for loc in TASK.pushing_locations]
    # Each contact point lies on a face of the box: at a face's |x| or |y|, inside its extent.
    for x, y in contacts:
        assert (abs(x) == a and abs(y) <= b) or (abs(y) == b and abs(x) <= a)


@pytest.fixture(scope="module")
def mujoco_task():
    from tasks.mujoco import make_env

    env = make_env(preset="perfect", seed=0)
    env.reset()
    return env


def _yaw(quat) -> float:
    w, x, y, z = (float(v) for v in quat)
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def test_the_mujoco_task_uses_the_same_task_and_robots(mujoco_task):
    task = mujoco_task.task
    assert task.config.definition.robot_kinds == TASK.robot_kinds
    assert tuple(rb.name for rb in task.robots) == TASK.robot_names
    physics = mujoco_task.physics
    box_geom = physics.bind(task.box.mjcf_model.find("geom", "box_geom"))
    np.testing.assert_allclose(2 * box_geom.size, BOX.size)
    for rb, kind in zip(task.robots, TASK.robot_kinds):
        assert rb.wheel_radius == ROBOT_SPECS[kind].wheel_radius


@pytest.mark.parametrize("box_pose", [(0.0, 0.0, 0.0), (0.8, -0.6, 0.9), (-1.0, 0.5, -2.6)])
def test_pushing_poses_face_the_box_with_the_bumper_at_the_standoff(mujoco_task, box_pose):
    task, physics = mujoco_task.task, mujoco_task.physics
    m, d = physics.model.ptr, physics.data.ptr
    box_geom = physics.bind(task.box.mjcf_model.find("geom", "box_geom"))
    half = box_geom.size  # the compiled box's half sizes
    box_body = int(m.geom_bodyid[box_geom.element_id])
    standoff = task.config.robot_standoff
    c, s = math.cos(box_pose[2]), math.sin(box_pose[2])
    n = len(task.robots)
    for location in TASK.pushing_locations:
        for robot in range(n):
            x, y, yaw = task.pushing_pose(box_pose, robot, location.action)
            # The robot faces the face's inward normal, in the world frame.
            normal = np.array([c * location.normal[0] - s * location.normal[1],
                               s * location.normal[0] + c * location.normal[1]])
            assert math.remainder(yaw - math.atan2(normal[1], normal[0]), 2 * math.pi) == pytest.approx(0, abs=1e-9)
            # The contact point lies on the compiled box's face (box frame).
            cx, cy = location.contact
            on_x = math.isclose(abs(cx), half[0]) and abs(cy) <= half[1]
            on_y = math.isclose(abs(cy), half[1]) and abs(cx) <= half[0]
            assert on_x or on_y, (location, half)
            # Place the box and this robot (others parked far away) and find the robot's front surface by
            # casting rays from the contact point straight out of the face, past the box.
            parked = [(-3.5 + 0.9 * k, 3.4, 0.0) for k in range(n)]
            parked[robot] = (x, y, yaw)
            task.place(physics, box=box_pose, robots=parked, obstacles=[])
            contact = np.array([box_pose[0] + c * cx - s * cy, box_pose[1] + s * cx + c * cy])
            spec = ROBOT_SPECS[TASK.robot_kinds[robot]]
            side = np.array([-normal[1], normal[0]])
            collision_only = np.array([0, 0, 0, 1, 0, 0], dtype=np.uint8)  # geom group 3: collision geoms
            hits = []
            for lateral in np.linspace(-0.4, 0.4, 9) * spec.bumper_width:
                for height in spec.bumper_z + np.array([-0.4, 0.0, 0.4]) * spec.bumper_height:
                    start = np.array([*(contact + lateral * side), height])
                    geom = np.array([-1], dtype=np.int32)
                    dist = mujoco.mj_ray(m, d, start, np.array([*(-normal), 0.0]), collision_only, 0, box_body,
                                        geom)
                    if dist >= 0 and int(m.geom_bodyid[geom[0]]) != box_body:
                        hits.append(dist)
            assert hits, (robot, location)
            assert min(hits) == pytest.approx(standoff, abs=1e-3), (task.robots[robot].name, location)
