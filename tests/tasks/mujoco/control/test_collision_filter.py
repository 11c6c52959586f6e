"""The mink collision filter: robots driven at shapes stop outside the margin, free twists pass unchanged."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sqkf.errors import ConfigError
from tasks.mujoco.control.approach import ApproachConfig, TeamApproach
from tasks.mujoco.control.collision_filter import CollisionFilter, CollisionFilterConfig
from tasks.mujoco.control.geometry import Footprint, Scene, rectangle

FP = Footprint(rear=-0.2, front=0.25, half_width=0.19)  # about a Pioneer 3-DX
ARENA_HALF = 4.0
DT = 0.1
BOX = np.array([0.0, 0.0, 0.3, 0.6, 0.4])  # (cx, cy, yaw, half_length, half_width)
OBSTACLE = np.array([[0.0, 2.5, 0.25]])


@pytest.fixture(scope="module")
def flt():
    return CollisionFilter([FP, FP, FP], ARENA_HALF, DT)


def _names(flt, pair):
    return tuple(flt.model.geom(g).name for g in pair)


def _drive(flt, poses, robot, twist, steps=300, exempt=None):
    """Integrate the unicycle on the filtered twist; the poses after ``steps`` control periods."""
    poses = np.array(poses, dtype=float)
    for _ in range(steps):
        v, w = flt.filter(poses, {robot: twist}, BOX, OBSTACLE, exempt)[robot]
        x, y, yaw = poses[robot]
        poses[robot] = (x + v * math.cos(yaw) * DT, y + v * math.sin(yaw) * DT, yaw + w * DT)
    return poses


def _gap(poses, robot):
    """Clearance of the robot's footprint from the box, the obstacle, the walls and its peers [m], computed
    independently of MuJoCo with the planar geometry."""
    peers = [rectangle(p, FP) for j, p in enumerate(poses) if j != robot]
    box = BOX.copy()
    return Scene(ARENA_HALF, OBSTACLE, [box, *peers]).rectangle_clearance(rectangle(poses[robot], FP))


def test_geom_pairs_hold_robot_box_obstacle_wall_and_peer_pairs(flt):
    pairs = {_names(flt, p) for p in flt.limit().geom_id_pairs}
    for i in range(3):
        assert (f"robot{i}", "box") in pairs
        assert (f"robot{i}", "obstacle0") in pairs
        assert {(f"robot{i}", f"wall{k}") for k in range(4)} <= pairs
    assert ("robot0", "robot1") in pairs and ("robot1", "robot2") in pairs and ("robot0", "robot2") in pairs
    exempted = {_names(flt, p) for p in flt.limit({0: {"box"}}).geom_id_pairs}
    assert not any(a.startswith("robot0") and b == "box" for a, b in exempted)
    assert ("robot1", "box") in exempted and ("robot0", "obstacle0") in exempted
    peers = {_names(flt, p) for p in flt.limit({1: {"robot0"}}).geom_id_pairs}
    assert not any(a.startswith("robot0") and b.startswith("robot1") for a, b in peers)
    assert ("robot0", "robot2") in peers and ("robot1", "robot2") in peers
    assert len(flt.limit().geom_id_pairs) == 3 * 5 * 13 + 3 * 25  # 5 geoms per robot, 13 shapes, 3 peer pairs


# Robot 0 drives straight ahead at 0.5 m/s at each kind of shape; robots 1 and 2 stand still.
@pytest.mark.parametrize("start, peers", [
    ((-2.5, -0.2, 0.3), [(3.0, -3.0, 0.0), (-3.0, 3.0, 0.0)]),  # at the box (yawed, hit obliquely)
    ((-2.0, 2.45, 0.0), [(3.0, -3.0, 0.0), (-3.0, -3.0, 0.0)]),  # at the obstacle, a little off its centre
    ((-2.0, -2.0, 0.0), [(0.0, -2.0, math.pi), (-3.0, 3.0, 0.0)]),  # at a peer facing it
    ((2.0, -2.0, 0.0), [(-3.0, 3.0, 0.0), (-3.0, -3.0, 0.0)]),  # at the wall x = 4
], ids=["box", "obstacle", "peer", "wall"])
def test_a_robot_driven_at_a_shape_stops_outside_the_margin(flt, start, peers):
    poses = _drive(flt, [start, *peers], 0, (0.5, 0.0))
    margin = flt.config.margin
    gap = _gap(poses, 0)
    assert margin - 2e-3 <= gap <= margin + 0.01, gap
    moved = math.hypot(*(poses[0][:2] - start[:2]))
    assert moved > 0.5  # it drove up to the shape, not stopped at once


def test_the_filter_brakes_no_harder_than_its_rate(flt):
    poses = np.array([(-2.0, 0.0, 0.0), (3.0, -3.0, 0.0), (-3.0, 3.0, 0.0)])
    v, _ = flt.filter(poses, {0: (0.5, 0.0)}, [0.0, 0.0, 0.0, 0.6, 0.4], ())[0]
    gap = 2.0 - 0.6 - FP.front
    assert v == pytest.approx(min(0.5, flt.config.rate * (gap - flt.config.margin)), abs=1e-6)


def test_a_twist_away_from_everything_passes_unchanged(flt):
    poses = np.array([(-1.2, 0.0, math.pi), (3.0, -3.0, 0.0), (-3.0, 3.0, 0.0)])  # its back near the box
    out = flt.filter(poses, {0: (0.4, 0.3), 1: (0.2, -0.5)}, BOX, OBSTACLE)
    assert out[0] == pytest.approx((0.4, 0.3), abs=1e-6)
    assert out[1] == pytest.approx((0.2, -0.5), abs=1e-6)
    assert flt.last_status == "solved"


def test_an_exempted_box_may_be_touched(flt):
    start = (-2.5, -0.2, 0.3)
    poses = _drive(flt, [start, (3.0, -3.0, 0.0), (-3.0, 3.0, 0.0)], 0, (0.5, 0.0), steps=60,
                   exempt={0: {"box"}})
    box_only = Scene(ARENA_HALF, (), [BOX]).rectangle_clearance(rectangle(poses[0], FP))
    assert box_only == 0.0


@pytest.mark.parametrize("call, message", [
    (lambda f: f.filter(np.zeros((2, 3)), {0: (0.1, 0.0)}, BOX), "poses must be finite (3, 3)"),
    (lambda f: f.filter(np.zeros((3, 3)), {5: (0.1, 0.0)}, BOX), "twists must map a robot index 0..2"),
    (lambda f: f.filter(np.zeros((3, 3)), {0: (0.1, 0.0)}, BOX[:3]), "box_rect must be finite"),
    (lambda f: f.filter(np.zeros((3, 3)), {0: (0.1, 0.0)}, BOX, np.ones((9, 3))), "obstacles must be at most 8"),
    (lambda f: f.filter(np.zeros((3, 3)), {0: (0.1, 0.0)}, BOX, (), {0: {"table"}}), "exempt must map"),
])
def test_bad_input_is_one_config_error_line(flt, call, message):
    with pytest.raises(ConfigError) as err:
        call(flt)
    assert message in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("kwargs, message", [
    ({"margin": -0.01}, "CollisionFilterConfig.margin must be a finite number > 0"),
    ({"detection_distance": 0.01}, "detection_distance must exceed margin"),
    ({"max_obstacles": -1}, "max_obstacles must be an integer >= 0"),
])
def test_bad_settings_are_one_config_error_line(kwargs, message):
    with pytest.raises(ConfigError) as err:
        CollisionFilterConfig(**kwargs)
    assert message in str(err.value) and "\n" not in str(err.value)
    with pytest.raises(ConfigError, match="collision_filter must be a bool"):
        ApproachConfig(collision_filter="yes")


def _team_on_a_straight_leg(collision_filter: bool):
    """A lone robot on its first travel leg (straight ahead along +x), then the box estimate moves to 3 cm in
    front of its bumper: the twist the approach requests."""
    team = TeamApproach([FP], ARENA_HALF, ApproachConfig(collision_filter=collision_filter), dt=DT)
    views = np.array([[[-3.0, 0.0, 0.0]]])
    team.start({0: np.array([1.0, 0.0, 0.0])}, [0], [3.0, 3.0, 0.0, 0.6, 0.4], np.zeros((0, 3)), views)
    v = 0.0
    for _ in range(5):
        v, _ = team.step(views)[0]
    assert v > 0.1  # driving its travel leg
    team.box_rect = np.array([-3.0 + FP.front + 0.03 + 0.6, 0.0, 0.0, 0.6, 0.4])
    return team, team.step(views)[0]


def test_the_approach_filters_its_travel_legs_and_the_switch_turns_it_off():
    team, (v, _) = _team_on_a_straight_leg(True)
    assert team.filter is not None
    assert v == pytest.approx(team.filter.config.rate * (0.03 - team.filter.config.margin), abs=2e-3)
    team, (v, _) = _team_on_a_straight_leg(False)
    assert team.filter is None and v > 0.1


def test_robots_with_nothing_near_skip_the_qp_and_keep_their_twists(flt):
    poses = np.array([(-2.0, -1.5, 0.0), (2.0, -2.0, 0.0), (-2.0, 2.0, 0.0)])  # all > 0.6 m from everything
    assert flt.near(poses, [0, 1, 2], BOX, OBSTACLE) == []
    out = flt.filter(poses, {0: (0.5, 0.2), 2: (-0.3, 0.0)}, BOX, OBSTACLE)
    assert out == {0: (0.5, 0.2), 2: (-0.3, 0.0)}
    assert flt.last_status == "clear" and flt.last_solved == ()
    poses[0] = (-1.35, 0.0, 0.0)  # its bumper 0.3 m from the box
    assert flt.near(poses, [0, 1, 2], BOX, OBSTACLE) == [0]
    flt.filter(poses, {0: (0.5, 0.2), 2: (-0.3, 0.0)}, BOX, OBSTACLE)
    assert flt.last_status == "solved" and flt.last_solved == (0,)


def test_leaving_the_far_robots_out_of_the_qp_changes_no_twist(flt):
    """The far robots' rows are inactive and their costs separate: the twists are those of one QP over every
    robot and every obstacle slot (``skip_far=False``) within its rounding."""
    full = CollisionFilter([FP, FP, FP], ARENA_HALF, DT, CollisionFilterConfig(skip_far=False))
    rng = np.random.default_rng(5)
    compared = set()
    for _ in range(60):
        poses = np.column_stack([rng.uniform(-3.5, 3.5, (3, 2)), rng.uniform(-3, 3, 3)])
        twists = {int(i): (float(rng.uniform(-0.5, 0.5)), float(rng.uniform(-1, 1)))
                  for i in rng.choice(3, rng.integers(1, 4), replace=False)}
        exempt = {0: {"box"}} if rng.random() < 0.3 else None
        out, ref = flt.filter(poses, twists, BOX, OBSTACLE, exempt), full.filter(poses, twists, BOX, OBSTACLE, exempt)
        compared.add(len(flt.last_solved))
        assert full.last_solved == tuple(sorted(twists))
        for i in twists:
            assert out[i] == pytest.approx(ref[i], abs=1e-9)
    assert compared >= {0, 1, 2}  # all clear, and one or two robots near something
