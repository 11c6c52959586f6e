"""The planar world's optional robot-room rule: a robot pushes only where its body fits (tasks.planar.robot_room)."""

import math

import numpy as np
import pytest

from models.specs import PIONEER3AT, PIONEER3DX
from sqkf.errors import ConfigError
from tasks.box_task import BoxPushingTask
from tasks.layout import Layout, LayoutStream, Obstacle
from tasks.mujoco.config import MujocoTaskConfig
from tasks.mujoco.control.approach import ApproachConfig
from tasks.mujoco.control.geometry import Footprint, Scene
from tasks.mujoco.control.substitution import has_room as mujoco_has_room
from tasks.planar import PlanarConfig, PlanarWorld
from tasks.planar.robot_room import MARGIN, PUSHES_NOT, ROOM_DEPTH, STANDOFF, RobotRoom

TASK = BoxPushingTask()
ROOM = RobotRoom(TASK.pushing_locations, TASK.robot_kinds, TASK.arena_size / 2, TASK.box_radius)


def _bin(x, y):
    return Obstacle("bin", x, y, 0.0, 0.25)


def test_the_rule_uses_the_mujoco_executors_numbers():
    import inspect

    assert STANDOFF == MujocoTaskConfig().robot_standoff and MARGIN == ApproachConfig().dock_margin
    assert ROOM_DEPTH == inspect.signature(mujoco_has_room).parameters["room_depth"].default


def test_room_agrees_with_the_mujoco_executors_check_on_random_scenes():
    """Same box poses, obstacles and walls: the planar rectangle test and the executor's footprint test (with
    the robots' overall sizes as footprints) give the same answer for every robot and location."""
    rng = np.random.default_rng(11)
    sizes = {"p3at": (PIONEER3AT.length, PIONEER3AT.width), "p3dx": (PIONEER3DX.length, PIONEER3DX.width)}
    feet = [Footprint(-sizes[k][0] / 2, sizes[k][0] / 2, sizes[k][1] / 2) for k in TASK.robot_kinds]
    blocked = checked = 0
    for _ in range(300):
        box = (float(rng.uniform(-3.5, 3.5)), float(rng.uniform(-3.5, 3.5)), float(rng.uniform(-math.pi, math.pi)))
        discs = [(box[0] + float(rng.uniform(-1.8, 1.8)), box[1] + float(rng.uniform(-1.8, 1.8)),
                  float(rng.choice([0.25, 0.32]))) for _ in range(2)]
        scene = Scene(TASK.arena_size / 2, discs)
        for i, fp in enumerate(feet):
            for loc, p in enumerate(TASK.pushing_locations):
                c, s = math.cos(box[2]), math.sin(box[2])
                nx, ny = c * p.normal[0] - s * p.normal[1], s * p.normal[0] + c * p.normal[1]
                back = fp.front + STANDOFF
                pose = (box[0] + c * p.contact[0] - s * p.contact[1] - nx * back,
                        box[1] + s * p.contact[0] + c * p.contact[1] - ny * back, math.atan2(ny, nx))
                expected = mujoco_has_room(pose, fp, scene, MARGIN)
                assert ROOM.has_room(i, loc, box, discs) == expected, (box, discs, i, loc)
                blocked += not expected
                checked += 1
    assert 0.1 * checked < blocked < 0.9 * checked  # the scenes exercise both answers


def test_substitution_prefers_the_previous_location_then_the_nearest_free_one():
    box = (0.0, -3.35, 0.0)  # the right face (y = -3.75) lies 0.25 m from the wall: locations 1 and 2 are blocked
    assert not ROOM.has_room(0, 1, box, []) and not ROOM.has_room(0, 2, box, [])
    assert all(ROOM.has_room(i, loc, box, []) for i in range(3) for loc in (0, 3, 4, 5))
    executed, changed = ROOM.substitute((1, 0, 4), (3, 0, 4), box, [])
    assert executed == (3, 0, 4) and changed == (True, False, False)
    # The previous location taken by a peer, 1 and 2 blocked, 0, 3 and 4 chosen: 5 is the free one with room.
    executed, changed = ROOM.substitute((1, 3, 4), (3, 0, 4), box, [])
    assert executed == (5, 3, 4) and changed == (True, False, False)
    # At a round's start (no previous location): the nearest to the chosen one.
    executed, _ = ROOM.substitute((2, 0, 1), None, box, [])
    assert executed[0] in (3, 4, 5) and executed[1] == 0 and executed[2] in (3, 4, 5)
    assert executed[0] == 3  # location 2's contact (+0.3, -0.4) lies nearest the front face's centre (+0.6, 0)


def test_a_robot_with_room_nowhere_does_not_push():
    box = (0.0, 0.0, 0.0)
    ring = [(2.0 * math.cos(a), 1.6 * math.sin(a), 1.4) for a in np.linspace(0, 2 * math.pi, 8, endpoint=False)]
    assert not any(ROOM.has_room(0, loc, box, ring) for loc in range(6))
    executed, changed = ROOM.substitute((0, 1, 2), None, box, ring)
    assert executed == (PUSHES_NOT,) * 3 and changed == (True,) * 3


def _world(room: bool) -> PlanarWorld:
    return PlanarWorld(TASK, PlanarConfig(robot_room=room))


def test_a_blocked_location_pushes_from_the_substitute_as_that_joint_action_would():
    layout = Layout((0.0, -3.35, 0.0), (0.0, 2.0), ())
    room, plain = _world(True), _world(False)
    room.reset_to(layout, np.random.default_rng(0))
    result = room.step((1, 0, 4))  # the 3-AT's location 1 lies against the wall; no previous location yet
    pushed = tuple(result.info["pushed_at"])
    assert result.info["fell_back"] == (True, False, False) and pushed[1:] == (0, 4) and pushed[0] in (3, 5)
    plain.reset_to(layout, np.random.default_rng(0))
    expected = plain.step(pushed)
    assert np.array_equal(result.info["box_pose"], expected.info["box_pose"])
    assert result.reward == expected.reward and result.state == expected.state
    assert tuple(result.info["actions"]) == (1, 0, 4)  # what the learner chose, as the MuJoCo world reports


def test_off_by_default_and_bit_identical_to_the_paper_like_world():
    assert PlanarConfig().robot_room is False
    layouts = LayoutStream(TASK, 3).take(20)
    a, b = PlanarWorld(TASK), _world(False)
    rng_a, rng_b, pick = np.random.default_rng(1), np.random.default_rng(1), np.random.default_rng(2)
    for layout in layouts:
        a.reset_to(layout, rng_a)
        b.reset_to(layout, rng_b)
        for _ in range(15):
            key = tuple(int(x) for x in pick.choice(6, 3, replace=False))
            ra, rb = a.step(key), b.step(key)
            assert ra.info["pushed_at"] == key and ra.info["fell_back"] == (False,) * 3
            assert ra.reward == rb.reward and np.array_equal(ra.info["box_pose"], rb.info["box_pose"])
            if ra.terminated or ra.truncated:
                break


def test_room_changes_rounds_near_obstacles_and_walls_only():
    """Over random rounds, a step falls back only when an obstacle or a wall lies within the robots' reach,
    and every fall-back pushes where the robot has room."""
    world = _world(True)
    rng, pick = np.random.default_rng(4), np.random.default_rng(5)
    fell = steps = 0
    for layout in LayoutStream(TASK, 9).take(40):
        world.reset_to(layout, rng)
        while True:
            before = world.box_pose
            key = tuple(int(x) for x in pick.choice(6, 3, replace=False))
            result = world.step(key)
            steps += 1
            for i, (a, p, f) in enumerate(zip(key, result.info["pushed_at"], result.info["fell_back"])):
                assert f == (a != p)
                if f:
                    fell += 1
                    assert not ROOM.has_room(i, a, before, world.obstacles)
                    assert p == PUSHES_NOT or ROOM.has_room(i, p, before, world.obstacles)
                else:
                    assert ROOM.has_room(i, a, before, world.obstacles)
            if result.terminated or result.truncated:
                break
    assert 0 < fell < steps


def test_bad_actions_are_rejected_with_room_on_before_anything_moves():
    world = _world(True)
    world.reset_to(Layout((0.0, -3.35, 0.0), (0.0, 2.0), (_bin(1.5, -3.0),)), np.random.default_rng(0))
    for bad in ((1, 1, 4), (0, 1), (0, 1, 6), (0, 1, -1)):
        with pytest.raises(ConfigError):
            world.step(bad)
        assert world.box_pose == (0.0, -3.35, 0.0)


def test_the_option_is_checked():
    with pytest.raises(ConfigError, match="robot_room must be true or false"):
        PlanarConfig(robot_room=1)


def test_substitution_agrees_with_the_mujoco_executors_on_random_scenes():
    """Same box, obstacles, choices and previous locations (each robot standing at its previous location's
    pushing pose): the planar rule and the executor's ``substitute_locations`` push from the same locations,
    except where a robot has room nowhere (the executor keeps its choice, the planar robot does not push) and
    where two free locations stand exactly equally far (a tie the executor's noisy pose estimate breaks)."""
    from tasks.mujoco.control.substitution import substitute_locations

    kinds = {"p3at": PIONEER3AT, "p3dx": PIONEER3DX}
    specs = [kinds[k] for k in TASK.robot_kinds]
    feet = [Footprint(sp.front_x - sp.length, sp.front_x, sp.width / 2) for sp in specs]
    rng = np.random.default_rng(23)
    compared = substituted = ties = 0
    for _ in range(600):
        box = (float(rng.uniform(-3.3, 3.3)), float(rng.uniform(-3.3, 3.3)), float(rng.uniform(-math.pi, math.pi)))
        discs = [(box[0] + float(rng.uniform(-1.6, 1.6)), box[1] + float(rng.uniform(-1.6, 1.6)),
                  float(rng.choice([0.25, 0.32]))) for _ in range(int(rng.integers(0, 3)))]
        chosen = tuple(int(a) for a in rng.choice(6, 3, replace=False))
        previous = tuple(int(a) for a in rng.choice(6, 3, replace=False))

        def pose(i, loc, box=box):
            p = TASK.pushing_locations[loc]
            c, s = math.cos(box[2]), math.sin(box[2])
            nx, ny = c * p.normal[0] - s * p.normal[1], s * p.normal[0] + c * p.normal[1]
            back = feet[i].front + STANDOFF
            return (box[0] + c * p.contact[0] - s * p.contact[1] - nx * back,
                    box[1] + s * p.contact[0] + c * p.contact[1] - ny * back, math.atan2(ny, nx))

        planar, _ = ROOM.substitute(chosen, previous, box, discs)
        if PUSHES_NOT in planar:
            continue
        poses = np.array([pose(i, previous[i]) for i in range(3)])
        executor, _ = substitute_locations(list(chosen), list(previous), poses, pose, feet,
                                           Scene(TASK.arena_size / 2, discs), 6, MARGIN)
        first = next((i for i in range(3) if planar[i] != executor[i]), None)
        if first is not None:  # only where two candidates stand equally far (the rear face's neighbours)
            ref = np.array(pose(first, previous[first])[:2])
            d = [float(np.hypot(*(np.array(pose(first, loc)[:2]) - ref))) for loc in (planar[first], executor[first])]
            assert abs(d[0] - d[1]) < 1e-9, (box, discs, chosen, previous)
            ties += 1
            continue
        compared += 1
        substituted += planar != chosen
    assert compared > 500 and substituted > 50 and ties < 0.1 * compared
