"""Unit tests of the drive controllers: twist-to-wheel math, acceleration limits, paths, sync, push."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sqkf.errors import ConfigError
from tasks.mujoco.control.approach import ApproachConfig, TeamApproach, approach_point
from tasks.mujoco.control.docking import LaserMount, face_ends, fit_face
from tasks.mujoco.control.geometry import Footprint, Scene, rectangle, rectangle_distance
from tasks.mujoco.control.maneuvers import Leg, MotionLimits, Turn
from tasks.mujoco.control.planner import GridPlanner, polyline_distance, segment_clear
from tasks.mujoco.control.push import PushController
from tasks.mujoco.control.synchronization import PushSynchronizer
from tasks.mujoco.control.wheel_velocity import (
    AccelerationLimits,
    DriveGeometry,
    WheelVelocityController,
    twist_to_wheels,
)

SKID = DriveGeometry(wheel_radius=0.111, track_width=1.2, max_wheel_speed=6.3)
DIFF = DriveGeometry(wheel_radius=0.0975, track_width=0.316, max_wheel_speed=12.3)
P3DX = Footprint(-0.2875, 0.1975, 0.1905)


def test_twist_to_wheels_inverts_the_drive_kinematics():
    for geometry in (SKID, DIFF):
        wl, wr = twist_to_wheels(0.2, 0.3, geometry)
        r, b = geometry.wheel_radius, geometry.track_width
        assert r * (wl + wr) / 2 == pytest.approx(0.2)
        assert r * (wr - wl) / b == pytest.approx(0.3)


def test_wheel_limit_keeps_the_curvature():
    wl, wr = twist_to_wheels(2.0, 2.0, DIFF)  # far beyond the 12.3 rad/s wheel limit
    assert max(abs(wl), abs(wr)) == pytest.approx(DIFF.max_wheel_speed)
    r, b = DIFF.wheel_radius, DIFF.track_width
    v, w = r * (wl + wr) / 2, r * (wr - wl) / b
    assert w / v == pytest.approx(1.0)


def test_acceleration_limits_ramp_speed_and_turn_rate():
    limits = AccelerationLimits()  # 0.3 m/s^2, 100 deg/s^2
    ctl = WheelVelocityController(DIFF, dt=0.1, max_speed=1.0, max_turn_rate=2.0, limits=limits)
    speeds = []
    for _ in range(5):
        ctl.command(1.0, 0.0)
        speeds.append(ctl.twist[0])
    assert speeds == pytest.approx([0.03, 0.06, 0.09, 0.12, 0.15])
    ctl.reset()
    ctl.command(0.0, 2.0)
    assert ctl.twist[1] == pytest.approx(math.radians(10.0))
    ctl.reset()
    for _ in range(20):
        ctl.command(0.5, 0.0)
    ctl.command(-0.5, 0.0)  # reversing brakes at the deceleration limit first
    assert ctl.twist[0] == pytest.approx(0.5 - 0.03)


def test_bad_twist_and_geometry_are_config_errors():
    ctl = WheelVelocityController(DIFF, dt=0.1, max_speed=1.0, max_turn_rate=2.0)
    with pytest.raises(ConfigError, match="twist must be finite"):
        ctl.command(float("nan"), 0.0)
    with pytest.raises(ConfigError, match="twist must be finite"):
        twist_to_wheels(0.0, float("inf"), SKID)
    with pytest.raises(ConfigError, match="track_width"):
        WheelVelocityController(DriveGeometry(0.1, -1.0, 5.0), dt=0.1, max_speed=1.0, max_turn_rate=1.0)
    with pytest.raises(ConfigError, match="trans_accel"):
        AccelerationLimits(trans_accel=0.0)


def test_turn_and_leg_reach_their_marks_in_a_kinematic_simulation():
    lim = MotionLimits()
    ctl = WheelVelocityController(DIFF, dt=0.1, max_speed=1.0, max_turn_rate=lim.turn_rate)
    pose = np.array([0.0, 0.0, 0.0])
    for maneuver in (Turn(math.pi / 2, lim), Leg((0.0, 0.0), (0.05, 1.0), lim)):
        for _ in range(400):
            v, w = maneuver.step(pose)
            ctl.command(v, w)
            v, w = ctl.twist
            pose = pose + 0.1 * np.array([v * math.cos(pose[2]), v * math.sin(pose[2]), w])
            if maneuver.done:
                break
        assert maneuver.done
    assert pose[:2] == pytest.approx([0.05, 1.0], abs=0.02)


def test_waypoint_path_clears_the_box():
    box = np.array([0.0, 0.0, 0.3, 0.6, 0.4])
    scene = Scene(4.0, discs=[(0.0, 1.4, 0.3)], rectangles=[box])
    planner = GridPlanner(4.0)
    clearance = P3DX.radius + 0.12
    start, goal = np.array([-1.5, 0.1]), np.array([1.5, -0.2])
    assert not segment_clear(scene, start, goal, clearance)  # the straight line runs through the box
    path = planner.plan(scene, start, goal, clearance)
    assert path is not None and len(path) >= 3
    assert path[0] == pytest.approx(start) and path[-1] == pytest.approx(goal)
    for a, b in zip(path[:-1], path[1:]):
        assert segment_clear(scene, a, b, clearance)
    dense = np.concatenate([np.linspace(a, b, 50) for a, b in zip(path[:-1], path[1:])])
    assert scene.clearance(dense).min() >= clearance - 1e-9


def test_geometry_distances():
    a = np.array([0.0, 0.0, 0.0, 0.5, 0.25])
    assert rectangle_distance(a, np.array([1.5, 0.0, 0.0, 0.5, 0.25])) == pytest.approx(0.5)
    cross = np.array([0.0, 0.0, math.pi / 2, 0.5, 0.05])  # a plus sign: overlap without a corner inside
    assert rectangle_distance(np.array([0.0, 0.0, 0.0, 0.5, 0.05]), cross) == 0.0
    assert polyline_distance([[0, 0], [1, 0]], [[0.5, 1], [0.5, 2]]) == pytest.approx(1.0)
    assert polyline_distance([[0, 0], [1, 1]], [[0, 1], [1, 0]]) == 0.0
    assert rectangle((1.0, 2.0, 0.0), P3DX)[0] == pytest.approx(1.0 + P3DX.centre)


def test_face_fit_reads_distance_and_angle():
    mount = LaserMount(0.1, 0.0, 0.0, 1.5)
    angles = np.linspace(-math.pi / 2, math.pi / 2, 181)
    tilt = math.radians(4.0)  # the face normal points 4 deg left of the robot's heading
    normal = np.array([math.cos(tilt), math.sin(tilt)])
    ranges = []
    for a in angles:  # face line {p : p . normal = 0.6} seen from the laser at (0.1, 0)
        direction = np.array([math.cos(a), math.sin(a)])
        denom = direction @ normal
        r = (0.6 - np.array([0.1, 0.0]) @ normal) / denom if denom > 1e-6 else 1.5
        ranges.append(min(r, 1.5))
    ranges = np.array(ranges)
    ranges[90] = 0.2  # a stray return
    fix = fit_face(ranges, mount)
    assert fix.distance == pytest.approx(0.6, abs=1e-6)
    assert fix.normal == pytest.approx(tilt, abs=1e-6)
    assert fit_face(np.full(181, 1.5), mount) is None


def test_sync_waits_for_all_or_times_out():
    sync = PushSynchronizer(3, timeout=5.0)
    assert not sync.update(0.0, [True, False, False], [False] * 3).any()
    assert not sync.update(2.0, [True, True, False], [False] * 3).any()
    start = sync.update(3.0, [True, True, True], [False] * 3)
    assert start.tolist() == [True, True, True] and not sync.timed_out.any()
    assert not sync.update(3.1, [True, True, True], [False] * 3).any()  # each push starts once
    sync.reset()
    assert not sync.update(0.0, [True, False, False], [False] * 3).any()
    assert sync.update(4.9, [True, False, False], [False] * 3).tolist() == [False] * 3
    assert sync.update(5.0, [True, False, False], [False] * 3).tolist() == [True, False, False]
    assert sync.timed_out.tolist() == [True, False, False]
    assert sync.update(6.0, [True, True, False], [False] * 3).tolist() == [False, True, False]
    sync.reset()  # a robot that gave up is not waited for
    assert sync.update(0.0, [True, True, False], [False, False, True]).tolist() == [True, True, False]
    with pytest.raises(ConfigError, match="timeout"):
        PushSynchronizer(3, timeout=-1.0)


def test_push_lasts_its_duration_and_holds_the_heading():
    push = PushController(duration=2.0, speed=0.3, heading_gain=1.0)
    assert push.step((0, 0, 0), 0.1) == (0.0, 0.0)  # not started
    push.start((0.0, 0.0, 0.5))
    twists = []
    while push.pushing:
        twists.append(push.step((0.0, 0.0, 0.45), 0.1))
    assert len(twists) == 20 and push.done
    assert twists[0] == pytest.approx((0.3, 0.05))
    assert push.step((0, 0, 0), 0.1) == (0.0, 0.0)
    with pytest.raises(ConfigError, match="push speed"):
        PushController(speed=float("nan"))


def test_team_approach_plans_around_the_box_and_orders_crossing_robots():
    fps = [P3DX, P3DX]
    team = TeamApproach(fps, 4.0, ApproachConfig())
    box = np.array([0.0, 0.0, 0.0, 0.6, 0.4])
    # Robot 0 stands behind the box (-x face) and goes to the front face; robot 1 the reverse.
    targets = {0: np.array([0.6 + 0.2475, 0.0, math.pi]), 1: np.array([-0.6 - 0.2475, 0.0, 0.0])}
    views = np.array([[[-1.45, 0.0, 0.0], [1.45, 0.0, math.pi]]] * 2)
    team.start(targets, [0, 1], box, np.zeros((0, 3)), views)
    # Robot 1 stands on robot 0's approach poses (every approach distance, 0.1 m to 1 m), and vice versa.
    assert team.plan(0, views[0]) is None
    assert team.plan(1, views[1]) is None
    plan = team.plan(0, views[0], skip=(1,))
    assert plan is not None  # around the box
    scene = team._scene(0, views[0], skip=(1,))
    dense = np.concatenate([np.linspace(a, b, 50) for a, b in zip(plan.path[:-1], plan.path[1:])])
    assert scene.clearance(dense).min() >= P3DX.radius + team.config.min_margin - 1e-9
    assert plan.approach == pytest.approx(approach_point(targets[0], team.config.approach_distances[0]))
    # The deadlock is broken: robot 1 alone moves out of robot 0's way first (a wave without docking).
    team.step(views)
    assert team.launches == 1 and team._movers[1].state == "moving" and team._movers[1].dock is None
    assert team._movers[0].state == "undock"  # still waiting


def test_approach_config_rejects_bad_values():
    with pytest.raises(ConfigError, match="approach_distances"):
        ApproachConfig(approach_distances=())
    with pytest.raises(ConfigError, match="margin"):
        ApproachConfig(margin=-0.1)


def test_tight_approach_beside_a_docked_peer_with_an_obstacle_behind():
    p3at = Footprint(-0.254, 0.254, 0.2485)
    team = TeamApproach([p3at, P3DX], 4.0, ApproachConfig())
    box = np.array([0.0, 0.0, 0.0, 0.6, 0.4])
    target = np.array([0.3, 0.4 + 0.2475, -math.pi / 2])  # location 4, beside the 3-AT docked at location 5
    views = np.array([[[-0.3, 0.4 + 0.304, -math.pi / 2], [2.0, 2.0, 0.0]]] * 2)
    team.start({1: target}, [1], box, np.zeros((0, 3)), views)
    assert team.plan(1, views[1]) is not None  # room to turn 0.6 m out, beyond the 3-AT's rear
    obstacle = np.array([[0.3, 1.7, 0.25]])
    team.start({1: target}, [1], box, obstacle, views)
    assert team.plan(1, views[1]) is None  # now nowhere on the normal to turn freely
    plan = team.plan(1, views[1], tight=True)
    assert plan is not None and plan.tight
    scene = team._scene(1, views[1])
    pre, a = plan.path[-2], plan.path[-1]
    heading = math.atan2(*(a - pre)[::-1])
    poses = [(*(pre + t * (a - pre)), heading) for t in np.linspace(0, 1, 30)]
    poses += [(*a, heading + t * math.remainder(target[2] - heading, 2 * math.pi)) for t in np.linspace(0, 1, 30)]
    assert min(scene.rectangle_clearance(rectangle(q, P3DX)) for q in poses) >= team.config.dock_margin - 1e-3
    assert scene.clearance(pre[None])[0] >= P3DX.radius + team.config.min_margin


def _face_scan(mount, half_length: float, distance: float = 0.5, beams: int = 181):
    """A scan of a face square ahead at `distance`, from −`half_length` to +`half_length` across, nothing
    beyond it (max range)."""
    angles = mount.beam_angles(beams)
    ranges = np.full(beams, mount.max_range)
    for k, a in enumerate(angles):
        if math.cos(a) > 1e-6:
            r = (distance - mount.x) / math.cos(a)
            if abs(mount.y + r * math.sin(a)) <= half_length and r < mount.max_range:
                ranges[k] = r
    return ranges


def test_face_ends_are_the_corners_and_two_dropouts_inside_the_face_are_none():
    mount = LaserMount(0.1, 0.0, 0.0, 1.5)
    ranges = _face_scan(mount, 0.4)
    fix = fit_face(ranges, mount)
    right, left = face_ends(ranges, mount, fix)
    assert right[1] == pytest.approx(-0.4, abs=0.01) and left[1] == pytest.approx(0.4, abs=0.01)
    angles = mount.beam_angles(len(ranges))
    inside = [k for k in range(len(ranges)) if 0.15 < (0.5 - mount.x) * math.tan(angles[k]) < 0.3]
    dropped = ranges.copy()
    dropped[inside[0]:inside[0] + 2] = mount.max_range  # two adjacent dropouts, 15 cm left of the centre line
    right2, left2 = face_ends(dropped, mount, fit_face(dropped, mount))
    assert right2[1] == pytest.approx(right[1]) and left2[1] == pytest.approx(left[1])
    dropped[inside[0]:inside[0] + 3] = mount.max_range  # three in a row: read as the corner, as before
    assert face_ends(dropped, mount, fit_face(dropped, mount))[1][1] < 0.16
