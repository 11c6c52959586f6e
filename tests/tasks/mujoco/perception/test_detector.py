"""The detector on renders of the scene (issue 11, acceptance 1 and 2): the face identified, the box pose
from blob bearings and laser lines, and the negative cases (obstacles, no box, two faces at once)."""

import math

import numpy as np
import pytest

from tasks.mujoco.perception.box_estimate import wrap
from tasks.mujoco.perception.camera import CameraConfig
from tasks.mujoco.perception.perceiver import RobotPerceiver

from ..helpers import scripted_env
from .views import LOOKER, facing_faces, fully_visible_faces, miss_cause, place_view, relative_pose, robot_at_distance

_FAR_BOX = (3.0, 3.0, 0.0)  # the box parked in a corner, out of every view below


def _random_views(n: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        box = (0.0, 0.0, float(rng.uniform(-math.pi, math.pi)))
        robot = robot_at_distance(box, float(rng.uniform(-math.pi, math.pi)), float(rng.uniform(0.3, 1.5)),
                                  float(rng.uniform(-0.25, 0.25)))
        yield box, robot


def _errors(obs, box, robot):
    truth = relative_pose(box, robot)
    return float(np.hypot(*(obs.pose[:2] - truth[:2]))), abs(wrap(float(obs.pose[2] - truth[2])))


def test_face_and_pose_on_50_random_views(env, perceiver):
    """50 random views, 0.3 m to 1.5 m from the box (nearest point) under ``perfect``; prints the error
    distribution and the identification rate where a face's blobs are fully visible.

    Asserted: an identified face always faces the robot, median errors <= 5 cm and <= 3 deg, no error above
    10 cm, and the fully visible face identified in at least 98% of the views that have one (the issue's
    goal; all 23 here). Over 300 views (``test_identification_over_300_views``, an experiment) the detector
    reaches 170/172 = 98.8% under ``perfect``, with faces beyond the laser's 1.5 m range placed from the
    image alone (``image_faces``).
    """
    full_views = identified = 0
    errors = []
    for box, robot in _random_views(50, seed=11):
        ranges = place_view(env, box, robot)
        obs = perceiver.observe(env.physics.data.ptr, ranges)
        full = fully_visible_faces(perceiver, box, robot)
        if obs.seen:
            assert {f.match.face for f in obs.faces} <= facing_faces(box, robot), (box, robot)
            errors.append(_errors(obs, box, robot))
        if full:
            full_views += 1
            identified += bool(obs.seen and full & {f.match.face for f in obs.faces})
    pos, yaw = np.array(errors).T
    q = (50, 90, 100)
    print(f"\nfully visible views {full_views}/50, face identified in {identified}; box seen in {len(errors)}/50")
    print("position error [cm] p50/p90/max:", np.round(np.percentile(pos, q) * 100, 2))
    print("yaw error [deg] p50/p90/max:", np.round(np.degrees(np.percentile(yaw, q)), 2))
    assert full_views >= 15
    assert identified >= 0.98 * full_views
    assert np.median(pos) <= 0.05 and np.degrees(np.median(yaw)) <= 3.0
    assert pos.max() <= 0.1


def test_two_faces_at_once(env, perceiver):
    """Looking at a corner from 1.1 m, both faces are identified and agree on the pose."""
    for box_yaw in (math.pi / 4, 3 * math.pi / 4, -math.pi / 4, -3 * math.pi / 4):
        box = (0.0, 0.0, box_yaw)
        robot = robot_at_distance(box, 0.0, 1.1, 0.0)  # the robot on +x: a corner points at it
        obs = perceiver.observe(env.physics.data.ptr, place_view(env, box, robot))
        assert obs.seen, obs.reason
        faces = {f.match.face for f in obs.faces}
        assert len(faces) == 2 and faces == facing_faces(box, robot), (box_yaw, faces)
        pos, yaw = _errors(obs, box, robot)
        assert pos < 0.05 and yaw < math.radians(3.0), (box_yaw, pos, yaw)


@pytest.mark.parametrize("kind", ["bin", "crate"])
def test_an_obstacle_never_yields_a_box(env, perceiver, kind):
    """A bin or a crate (no blob color) in front of the robot at 0.4 m to 1.4 m, the box out of view: no
    blob, and an explicit "not seen"."""
    for distance in (0.4, 0.8, 1.4):
        for yaw in (0.0, 0.7):
            ranges = place_view(env, _FAR_BOX, (-distance - 0.3, 0.0, 0.0), [(kind, 0.0, 0.0, yaw)])
            assert ranges.min() < 1.5  # the laser sees the obstacle
            obs = perceiver.observe(env.physics.data.ptr, ranges)
            assert not obs.seen and obs.pose is None and obs.blobs == () and obs.reason, (distance, yaw)


def test_no_box_is_not_seen(env, perceiver):
    """An empty view (floor and a wall) yields "not seen", never a guess."""
    obs = perceiver.observe(env.physics.data.ptr, place_view(env, _FAR_BOX, (-2.0, -1.0, math.pi)))
    assert not obs.seen and obs.pose is None and obs.faces == ()
    assert obs.reason == "no blob in the image"


def test_blobs_without_laser_support_are_not_a_box(env, perceiver):
    """Blobs in the image but a scan with no returns (a laser that sees nothing): "not seen"."""
    box = (0.0, 0.0, 0.0)
    robot = robot_at_distance(box, 0.0, 1.0, 0.0)
    place_view(env, box, robot)
    obs = perceiver.observe(env.physics.data.ptr, np.full(181, perceiver.laser.max_range))
    assert obs.blobs and not obs.seen and obs.reason == "no blob on a laser segment"


def test_full_resolution_is_as_accurate(env):
    """At the observable's 320 x 240 the same views give errors as small (the default 160 x 120 is chosen
    for speed)."""
    p = RobotPerceiver(env.task.robots[LOOKER], env.physics, CameraConfig(width=320, height=240))
    try:
        errors = []
        for box, robot in _random_views(15, seed=12):
            obs = p.observe(env.physics.data.ptr, place_view(env, box, robot))
            if obs.seen:
                errors.append(_errors(obs, box, robot))
        pos, yaw = np.array(errors).T
        print(f"\n320x240: seen {len(errors)}/15, median {np.median(pos) * 100:.2f} cm, "
              f"{np.degrees(np.median(yaw)):.2f} deg")
        assert len(errors) >= 5 and np.median(pos) <= 0.05 and np.degrees(np.median(yaw)) <= 3.0
    finally:
        p.close()


@pytest.mark.experiment
@pytest.mark.parametrize("preset, goal", [("perfect", 0.98), ("realistic", 0.95)])
def test_identification_over_300_views(preset, goal):
    """300 random views (seed 99): how often the fully visible face is identified (strict), and how often the
    box is seen with the right pose (within 10 cm and 10 deg) from another visible face instead (lenient);
    each miss is printed with its cause (``views.miss_cause``). No identified face is ever one the robot
    cannot see. The issue's goal for the strict rate is 98% under ``perfect``; ``realistic`` (1 cm laser
    noise) is held to 95%."""
    env = scripted_env(preset)
    p = RobotPerceiver(env.task.robots[LOOKER], env.physics)
    full_views = strict = lenient = camera_only = 0
    errors, misses = [], []
    try:
        for k, (box, robot) in enumerate(_random_views(300, seed=99)):
            obs = p.observe(env.physics.data.ptr, place_view(env, box, robot))
            full = fully_visible_faces(p, box, robot)
            faces = {f.match.face for f in obs.faces}
            if obs.seen:
                assert faces <= facing_faces(box, robot)
                errors.append(_errors(obs, box, robot))
                camera_only += all(len(f.segment.points) == 0 for f in obs.faces)
            if full:
                full_views += 1
                strict += bool(obs.seen and full & faces)
                lenient += bool(obs.seen and errors[-1][0] < 0.1 and errors[-1][1] < math.radians(10.0))
                if not (obs.seen and full & faces):
                    misses.append(f"view {k}: {miss_cause(p, box, robot, obs)}")
    finally:
        p.close()
    pos, yaw = np.array(errors).T
    print(f"\n{preset}: fully visible {full_views}/300, strict {strict} ({strict / full_views:.1%}), "
          f"lenient {lenient} ({lenient / full_views:.1%}); seen {len(errors)}/300 ({camera_only} from the image "
          f"alone); position p50/p90/max {np.round(np.percentile(pos, (50, 90, 100)) * 100, 2)} cm, yaw "
          f"{np.round(np.degrees(np.percentile(yaw, (50, 90, 100))), 2)} deg")
    print("\n".join(misses))
    assert strict >= goal * full_views and lenient >= goal * full_views
    assert np.median(pos) <= 0.05 and np.degrees(np.median(yaw)) <= 3.0
