"""The obstacle map's drift slack (``perception.obstacle_map``): a robot whose alignment onto the box fixed one
box axis only has its returns explained by the box and its peers farther along the other axis, so that the
box it sees misplaced along its face is no obstacle, while a real obstacle beyond the slack is kept."""

import math

import numpy as np
import pytest

from tasks.mujoco.perception.obstacle_map import MapConfig, ObstacleMap, drift_slack, fixed_axes

BOX = np.array([0.5, -0.4, math.radians(30.0)])  # long axis 30° from world x
HALF = (0.6, 0.4)


def _box_frame(points):
    """Box-frame points (k, 2) [m] in the world frame."""
    c, s = math.cos(BOX[2]), math.sin(BOX[2])
    p = np.asarray(points, dtype=float)
    return np.stack([BOX[0] + c * p[:, 0] - s * p[:, 1], BOX[1] + s * p[:, 0] + c * p[:, 1]], axis=1)


def _corner_seen_drifted(shift):
    """The box's +x,+y corner as a robot sees it whose pose is ``shift`` m off along the box's long axis:
    the end of the +y (long) face and the +x (short) face, world frame."""
    long_face = [(x, HALF[1]) for x in np.linspace(0.2, HALF[0], 9)]
    short_face = [(HALF[0], y) for y in np.linspace(0.0, HALF[1], 9)]
    return _box_frame(np.array(long_face + short_face) + (shift, 0.0))


def _bin_arc(centre_box, observer_box):
    """The near side of a bin (radius 0.25 m) at ``centre_box`` (box frame) seen from ``observer_box``."""
    centre, observer = np.asarray(centre_box, float), np.asarray(observer_box, float)
    facing = math.atan2(*(observer - centre)[::-1])
    a = facing + np.linspace(-1.2, 1.2, 25)
    return _box_frame(centre + 0.25 * np.stack([np.cos(a), np.sin(a)], axis=1))


def _map_with(points, observer_box, slack):
    m = ObstacleMap(4.0, HALF)
    explained = m.explained(points, BOX, np.zeros((0, 3)), np.zeros(0), slack, np.zeros((0, 2)))
    m.add(points, BOX, np.zeros((0, 3)), np.zeros(0), _box_frame([observer_box])[0], explained)
    return m.discs()


def test_the_axes_an_alignment_fixes():
    c, s = math.cos(BOX[2]), math.sin(BOX[2])
    long_normal, short_normal = (c, s), (-s, c)  # the short faces' normal lies along the long axis
    assert fixed_axes(BOX[2], [long_normal]) == (True, False)
    assert fixed_axes(BOX[2], [short_normal]) == (False, True)
    assert fixed_axes(BOX[2], [(-c, -s), short_normal]) == (True, True)
    assert fixed_axes(BOX[2], []) == (False, False)


def test_the_slack_of_aligned_unaligned_and_stale_robots():
    cfg = MapConfig()
    assert drift_slack(None, 5.0, cfg).tolist() == [0.0, 0.0]  # never aligned: its pose is all there is
    assert drift_slack((True, True), 0.2, cfg).tolist() == [0.0, 0.0]
    assert drift_slack((False, True), 0.2, cfg).tolist() == [cfg.drift_margin, 0.0]
    assert drift_slack((True, False), 0.2, cfg).tolist() == [0.0, cfg.drift_margin]
    assert drift_slack((True, True), cfg.stale_travel, cfg).tolist() == [cfg.drift_margin] * 2


def test_the_box_seen_from_a_pose_drifted_along_its_face_is_no_obstacle():
    """A robot on the long face (its alignment fixes the short axis only) drifted 0.5 m along the face: the
    corner it sees lies beyond the box's margin, an obstacle without the slack and none with it."""
    points = _corner_seen_drifted(0.5)
    observer = (0.3, 1.2)
    assert len(_map_with(points, observer, None)) == 1  # the old rule: a phantom obstacle
    slack = drift_slack((False, True), 0.0)
    assert _map_with(points, observer, slack).shape == (0, 3)


def test_a_real_bin_beyond_the_slack_is_kept():
    """A bin 1.6 m off the box's end along the unfixed axis (beyond box margin and slack), seen by that
    drifted robot, stays an obstacle of the bin's size; the same bin within the slack would be dropped."""
    cfg = MapConfig()
    slack = drift_slack((False, True), 0.0, cfg)
    x = HALF[0] + cfg.box_margin + cfg.drift_margin + 0.25 + 0.2  # the bin's nearest side 0.2 m beyond
    arc = _bin_arc((x, 0.0), (0.3, 1.2))
    discs = _map_with(arc, (0.3, 1.2), slack)
    assert discs.shape == (1, 3) and discs[0, 2] == pytest.approx(0.25)
    assert np.hypot(*(discs[0, :2] - _box_frame([(x, 0.0)])[0])) < 0.08
    beside = _bin_arc((0.0, HALF[1] + 0.55), (0.0, 2.0))  # beside the long face: the fixed axis
    assert len(_map_with(beside, (0.0, 2.0), slack)) == 1


def test_a_peer_drifted_along_the_box_is_explained_by_its_swept_disc():
    """A peer whose shared pose is 0.6 m off along the box's long axis: its returns are a phantom without
    the slack and explained with it; a point 0.3 m beyond the swept disc is not."""
    m = ObstacleMap(4.0, HALF)
    peer = np.array([[*_box_frame([(0.3, 1.0)])[0], 0.0]])
    a = np.linspace(-1.0, 1.0, 12)
    seen = _box_frame(np.stack([0.9 + 0.25 * np.sin(a), 1.0 - 0.25 * np.cos(a)], axis=1))  # the peer, 0.6 m on
    radii = np.array([0.25])
    assert not m.explained(seen, BOX, peer, radii).any()
    swept = np.array([[drift_slack((False, True), 0.0)[0], 0.0]])
    assert m.explained(seen, BOX, peer, radii, None, swept).all()
    far = _box_frame([(0.3 + swept[0, 0] + 0.25 + MapConfig().peer_margin + 0.3, 1.0)])
    assert not m.explained(far, BOX, peer, radii, None, swept).any()
