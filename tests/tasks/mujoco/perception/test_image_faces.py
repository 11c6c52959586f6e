"""Faces the laser alone cannot place, on renders of the scene: a face beyond the laser's range placed from
the image (``image_faces``), faces whose blobs the image border cuts, and neighbouring faces seen at grazing
angles; with the negative cases (the laser disagrees, a lone blob another face could show)."""

import math

import numpy as np
import pytest

from tasks.mujoco.perception.box_estimate import EstimateConfig, wrap
from tasks.mujoco.perception.image_faces import box_ranges
from tasks.mujoco.perception.perceiver import RobotPerceiver

from .views import LOOKER, facing_faces, fully_visible_faces, place_view, relative_pose

_ORIGIN = (0.0, 0.0, 0.0)


def _look(env, perceiver, box, robot=_ORIGIN, ranges=None):
    """The observation of ``box`` by the looking robot at ``robot``, with its own scan or ``ranges``."""
    scan = place_view(env, box, robot)
    return perceiver.observe(env.physics.data.ptr, scan if ranges is None else ranges), scan


def _with_and_without_image(env, box):
    """{True: ..., False: ...}: the observation of ``box`` and its fully visible faces, by a perceiver with the
    image-only box (the default) and by one without it (``EstimateConfig(image=None)``)."""
    out = {}
    for image in (True, False):
        cfg = EstimateConfig() if image else EstimateConfig(image=None)
        p = RobotPerceiver(env.task.robots[LOOKER], env.physics, estimate=cfg)
        try:
            obs, _ = _look(env, p, box)
            out[image] = obs, fully_visible_faces(p, box, _ORIGIN)
        finally:
            p.close()
    return out


def _errors(obs, box, robot=_ORIGIN):
    truth = relative_pose(box, robot)
    return float(np.hypot(*(obs.pose[:2] - truth[:2]))), abs(wrap(float(obs.pose[2] - truth[2])))


@pytest.mark.parametrize("box", [
    (2.4, 0.0, 0.0),  # nx head-on, 1.8 m ahead
    (2.2, 0.0, -math.pi / 2),  # ny head-on
    (2.2, 0.0, math.pi / 2),  # py head-on
    (2.3, 0.0, 0.4),  # a corner: nx and py
    (2.3, 0.0, math.pi - 0.3),  # a corner: px and ny
])
def test_a_face_beyond_the_laser_range_is_placed_from_the_image(env, perceiver, box):
    obs, scan = _look(env, perceiver, box)
    assert (scan >= perceiver.laser.max_range * (1 - 1e-6)).all()  # the laser has no return at all
    full = fully_visible_faces(perceiver, box, _ORIGIN)
    faces = {f.match.face for f in obs.faces}
    assert obs.seen and full and full <= faces <= facing_faces(box, _ORIGIN), (faces, full)
    assert all(len(f.segment.points) == 0 for f in obs.faces) and obs.weight == 1
    pos, yaw = _errors(obs, box)
    assert pos < 0.03 and yaw < math.radians(2.0), (pos, math.degrees(yaw))


def test_the_image_alone_never_contradicts_the_laser(env, perceiver):
    box = (2.2, 0.0, -math.pi / 2)  # ny beyond the laser's range: placed from the image (above)
    assert _look(env, perceiver, box)[0].seen
    # Something 1 m ahead, in front of where the image puts the box: the box is not seen, not guessed.
    near = np.full(len(perceiver.laser.directions), perceiver.laser.max_range)
    near[60:121] = 1.0
    obs, _ = _look(env, perceiver, box, ranges=near)
    assert not obs.seen and obs.pose is None
    # The same face within the laser's range, but a scan without returns: the laser would have seen it.
    box = (1.4, 0.0, -math.pi / 2)
    obs, _ = _look(env, perceiver, box, ranges=np.full(len(near), perceiver.laser.max_range))
    assert obs.blobs and not obs.seen


def _bearing_hiding_py_small_blob(perceiver, box):
    """A robot yaw at the origin [rad] that keeps py's big blob whole in the image and puts its small one
    wholly beyond the border."""
    cam = perceiver.camera.model
    for yaw in np.radians(np.arange(0.0, -25.0, -0.25)):  # turning right moves the view left
        rel = relative_pose(box, (0.0, 0.0, yaw))
        c, s = math.cos(rel[2]), math.sin(rel[2])
        z = perceiver.floor_height + 0.25 + 0.05
        centres = [(rel[0] + c * x - s * 0.4, rel[1] + s * x + c * 0.4, z) for x in (-0.2, 0.25)]  # big, small
        (ub, _), (us, _) = cam.project(np.array(centres))[0]
        r_big = cam.focal * 0.16 / math.hypot(*centres[0][:2])
        r_small = cam.focal * 0.08 / math.hypot(*centres[1][:2])
        if r_big + 2 <= ub <= cam.width - r_big - 2 and (us < -r_small - 2 or us > cam.width + r_small + 2):
            return float(yaw)
    raise AssertionError("no such bearing")


def test_a_lone_blob_another_face_could_show_is_not_guessed(env, perceiver):
    # py head-on beyond the laser's range, its small blob out of view: its big blob alone could be the px
    # face's single blob, so neither is reported (no wrong face).
    box = (2.3, 0.0, math.pi / 2)
    robot = (0.0, 0.0, _bearing_hiding_py_small_blob(perceiver, box))
    obs, _ = _look(env, perceiver, box, robot)
    assert [b.color for b in obs.blobs] == ["blue"] and not obs.blobs[0].touches_border
    assert not obs.seen and obs.pose is None
    # px head-on beyond the range: its lone blob fixes the size of the yaw but not its sign (both fit).
    obs, _ = _look(env, perceiver, (2.4, 0.0, math.pi))
    assert len(obs.blobs) == 1 and not obs.seen


def test_a_face_whose_blob_the_border_cuts(env, perceiver):
    # py 1 m ahead, the robot turned left: the border cuts its big blob, the small one stays whole; the
    # laser line and the blobs left identify py.
    box = (1.4, 0.0, math.pi / 2)
    robot = (0.0, 0.0, math.radians(14.0))
    obs, _ = _look(env, perceiver, box, robot)
    assert sorted((b.area > 500, b.cut_sides) for b in obs.blobs) == [(True, False), (True, True)]
    assert obs.seen and [f.match.face for f in obs.faces] == ["py"]
    pos, yaw = _errors(obs, box, robot)
    assert pos < 0.02 and yaw < math.radians(1.0)
    # Beyond the laser's range: py whole, px's blob cut by the left border is explained by the same box.
    box = (2.125, 0.381, 2.559)
    obs, _ = _look(env, perceiver, box)
    assert any(b.cut_sides for b in obs.blobs) and obs.seen and {f.match.face for f in obs.faces} == {"py"}
    pos, yaw = _errors(obs, box)
    assert pos < 0.04 and yaw < math.radians(2.0)


def test_a_grazing_neighbour_is_confirmed_by_the_blobs_the_camera_resolves(env):
    # nx seen on its laser line; py at 89 degrees of incidence: its small blob is under a pixel wide (not
    # rendered), its big one a sliver two pixels wide where the pose puts it.
    box = (1.757, -0.134, 0.184)
    faces = {}
    for width in (1.0, 0.0):
        p = RobotPerceiver(env.task.robots[LOOKER], env.physics, estimate=EstimateConfig(sliver_width=width))
        try:
            obs, _ = _look(env, p, box)
            assert "py" in fully_visible_faces(p, box, _ORIGIN)
        finally:
            p.close()
        faces[width] = {f.match.face for f in obs.faces}
    assert faces[1.0] == {"nx", "py"}
    assert faces[0.0] == {"nx"}  # every blob required: the sub-pixel one is missing, py is not confirmed


def test_unexplained_blobs_are_placed_by_the_image_where_it_agrees_with_the_laser(env):
    # nx seen on 5 returns at the laser's range limit (its pose 4 degrees off); ny's blobs whole in view
    # but farther than the confirmation tolerance from where that pose puts them: the image-only box
    # agrees with the laser's and names ny.
    box = (2.157, 0.291, -0.29)
    faces = {}
    for image, (obs, visible) in _with_and_without_image(env, box).items():
        assert visible == {"ny"}
        assert obs.seen and len(obs.faces[0].segment.points) > 0  # the pose is the laser's
        faces[image] = {f.match.face for f in obs.faces}
    assert faces[True] == {"nx", "ny"} and faces[False] == {"nx"}


def test_the_laser_settles_a_face_that_a_longer_one_could_be(env):
    # px 1.2 m ahead, nearly head-on; its lone blue blob could also be py's big one with py's small blob
    # beyond the border, and the laser line ends in nothing on both sides (near its range). py would go on
    # 0.4 m to the left, where the laser reads nothing within its range: px it is.
    box = (1.811, 0.247, 3.183)
    seen = {}
    for image, (obs, _) in _with_and_without_image(env, box).items():
        assert [b.color for b in obs.blobs] == ["blue"]
        seen[image] = [f.match.face for f in obs.faces]
    assert seen[True] == ["px"] and seen[False] == []


def test_box_ranges_meet_the_footprint(perceiver):
    laser = perceiver.laser
    ahead = int(np.argmin(np.abs(np.arctan2(laser.directions[:, 1], laser.directions[:, 0]))))
    ranges = box_ranges(laser, np.array([2.0, 0.0, 0.0]))  # the nx face at x = 1.4, the box 0.8 m wide
    assert ranges[ahead] == pytest.approx(1.4 - laser.origin[0])
    angles = np.arctan2(laser.directions[:, 1], laser.directions[:, 0])
    hits = np.isfinite(ranges)
    # A beam meets the face where its y at x = 1.4 lies within 0.4 m.
    y_at_face = (1.4 - laser.origin[0]) * np.tan(angles)
    assert (hits == ((np.abs(angles) < math.pi / 2) & (np.abs(y_at_face) <= 0.4))).all()
    assert box_ranges(laser, np.array([-3.0, 0.0, 0.0])).min() == math.inf  # behind the laser
