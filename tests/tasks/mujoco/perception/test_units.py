"""Perception's parts on synthetic inputs: HSV conversion, blob components, laser lines, face patterns,
tracking and the team's fit, the search's commands and the settings' validation."""

import colorsys
import math

import numpy as np
import pytest

from sqkf.errors import ConfigError
from tasks.mujoco.perception.blobs import BLOB_HUES, BlobThresholds, detect_blobs, rgb_to_hsv
from tasks.mujoco.perception.box_estimate import EstimateConfig, to_world
from tasks.mujoco.perception.camera import CameraConfig
from tasks.mujoco.perception.faces import FACE_PATTERNS, FaceConfig, SegmentBlob, identify_face
from tasks.mujoco.perception.image_faces import ImageFaceConfig
from tasks.mujoco.perception.laser_lines import LineConfig, extract_segments
from tasks.mujoco.perception.search import SearchConfig, search_command
from tasks.mujoco.perception.tracking import LineMeasurement, fit_box, track_faces


def test_hsv_matches_colorsys():
    rng = np.random.default_rng(0)
    image = rng.integers(0, 256, size=(7, 9, 3), dtype=np.uint8)
    hue, sat, val = rgb_to_hsv(image)
    for v in range(7):
        for u in range(9):
            h, s, x = colorsys.rgb_to_hsv(*(image[v, u] / 255.0))
            assert sat[v, u] == pytest.approx(s, abs=1e-6) and val[v, u] == pytest.approx(x, abs=1e-6)
            if s > 0:
                assert (hue[v, u] - 360 * h + 180) % 360 - 180 == pytest.approx(0.0, abs=1e-3)


def test_blob_hues_come_from_the_materials():
    assert BLOB_HUES["red"] == pytest.approx(0.0, abs=1e-9)
    assert BLOB_HUES["yellow"] == pytest.approx(53.3, abs=0.1)
    assert BLOB_HUES["green"] == pytest.approx(124.0, abs=0.1)
    assert BLOB_HUES["blue"] == pytest.approx(229.9, abs=0.1)


def _disc(image, u, v, r, rgb):
    vv, uu = np.mgrid[0:image.shape[0], 0:image.shape[1]]
    image[(uu + 0.5 - u) ** 2 + (vv + 0.5 - v) ** 2 <= r * r] = rgb


def test_blobs_components_and_cuts():
    image = np.full((60, 80, 3), (150, 130, 104), dtype=np.uint8)  # cardboard: saturation 0.31
    _disc(image, 20.0, 30.0, 8.0, (12, 51, 242))  # blue, whole
    _disc(image, 50.0, 30.0, 5.0, (12, 51, 242))  # blue, whole
    _disc(image, 78.0, 10.0, 6.0, (242, 12, 12))  # red, cut by the right border
    blobs = detect_blobs(image)
    assert [(b.color, b.cut_sides, b.cut_rows) for b in blobs] == [
        ("blue", False, False), ("blue", False, False), ("red", True, False)]
    big = blobs[0]
    assert big.centroid == pytest.approx((20.0, 30.0), abs=0.05) and big.area == pytest.approx(math.pi * 64, rel=0.06)
    assert big.height == 16 and big.width == 16


def test_blob_spread_gives_the_semi_axes():
    image = np.full((60, 80, 3), (150, 130, 104), dtype=np.uint8)
    vv, uu = np.mgrid[0:60, 0:80]
    image[((uu + 0.5 - 40.0) / 6.0) ** 2 + ((vv + 0.5 - 30.0) / 12.0) ** 2 <= 1.0] = (12, 51, 242)  # an ellipse
    (blob,) = detect_blobs(image)
    assert 2 * blob.spread[0] == pytest.approx(6.0, rel=0.05) and 2 * blob.spread[1] == pytest.approx(12.0, rel=0.05)


def test_touching_blobs_of_two_colors_stay_apart():
    image = np.full((60, 80, 3), (150, 130, 104), dtype=np.uint8)
    _disc(image, 30.0, 30.0, 8.0, (242, 12, 12))  # red
    _disc(image, 44.0, 30.0, 8.0, (242, 216, 12))  # yellow, overlapping the red one
    _disc(image, 60.0, 20.0, 4.0, (242, 12, 12))  # red, apart
    image[23, 30:61] = (242, 216, 12)  # a yellow line through the yellow disc, touching both red ones
    blobs = detect_blobs(image)
    assert [b.color for b in blobs] == ["red", "red", "yellow"]
    small, red = blobs[0], blobs[1]  # in raster order of their first pixels: the small disc's top is higher
    assert small.bbox[1] < red.bbox[1] and small.area < red.area
    assert red.centroid[0] < 31.0 and red.bbox[2] <= 39  # the disc on the left, without the yellow pixels
    assert sum(b.area for b in blobs) == int(np.count_nonzero(image.reshape(-1, 3)[:, 1] != 130))


def test_blob_colors_follow_the_hue_windows():
    rng = np.random.default_rng(3)
    image = rng.integers(0, 256, size=(1, 4000, 3), dtype=np.uint8)
    thresholds = BlobThresholds()
    labels = np.zeros(4000, dtype=int)
    for blob in detect_blobs(image, BlobThresholds(min_area=1)):
        labels[blob.bbox[0]:blob.bbox[2]] = -1  # pixels grouped with neighbours: checked one by one below
    names = list(BLOB_HUES)
    checked = 0
    for u in range(4000):
        h, s, v = colorsys.rgb_to_hsv(*(image[0, u] / 255.0))
        diffs = [abs((360 * h - ref + 180) % 360 - 180) for ref in BLOB_HUES.values()]
        if min(abs(d - thresholds.hue_tolerance) for d in diffs) < 1e-6 or abs(s - 0.6) < 1e-6:
            continue  # on a window's edge
        expected = next((names[k] for k, d in enumerate(diffs) if d <= thresholds.hue_tolerance), None)
        if s < thresholds.min_saturation or v < thresholds.min_value:
            expected = None
        single = np.zeros((1, 1, 3), dtype=np.uint8)
        single[0, 0] = image[0, u]
        found = detect_blobs(single, BlobThresholds(min_area=1))
        assert [b.color for b in found] == ([expected] if expected else []), image[0, u]
        checked += 1
    assert checked > 3900


def test_a_grey_or_brown_image_has_no_blobs():
    image = np.zeros((40, 40, 3), dtype=np.uint8)
    image[:20] = (102, 77, 56)  # the crate: saturation 0.45
    image[20:] = (64, 64, 69)  # the bin
    assert detect_blobs(image) == []


def _l_shape():
    """Returns of a box corner: 21 on a line x = 1 (y from -0.5 to 0), 11 on y = 0 (x from 1.0 to 1.5)."""
    a = np.stack([np.ones(21), np.linspace(-0.5, 0.0, 21)], 1)
    b = np.stack([np.linspace(1.02, 1.5, 11), np.zeros(11)], 1)
    pts = np.concatenate([a, b])
    order = np.argsort(np.arctan2(pts[:, 1], pts[:, 0]))
    return pts[order], np.arange(len(pts)) + 40


def test_laser_lines_split_at_the_corner():
    pts, beams = _l_shape()
    segs = extract_segments(pts, beams, np.zeros(2), n_beams=181, max_range=1.6)
    assert len(segs) == 2
    face = max(segs, key=lambda s: len(s.points))
    assert np.abs(face.normal) == pytest.approx([1.0, 0.0], abs=1e-6)  # the line x = 1, seen from the origin
    assert face.normal[0] < 0  # it points to the laser
    assert face.rms < 1e-9
    assert True in face.edges  # the corner ends it


def _in_view(lo, hi):
    return lambda s, z, r: 2 if lo + r <= s <= hi - r else int(lo <= s <= hi)


def _observed(face, delta, drop=()):
    return [SegmentBlob(b.color, delta + b.s, b.radius, False, k)
            for k, b in enumerate(FACE_PATTERNS[face]) if k not in drop]


@pytest.mark.parametrize("face", ["px", "nx", "py", "ny"])
def test_each_pattern_identifies_its_face(face):
    half = 0.6 if face in ("py", "ny") else 0.4
    matches = identify_face(_observed(face, 0.1), (0.1 - half, 0.1 + half), (True, True), _in_view(-2, 2))
    assert [(m.face, m.complete) for m in matches] == [(face, True)]
    assert matches[0].delta == pytest.approx(0.1)


def test_a_lone_big_blue_is_px_only_where_the_small_one_would_show():
    lone = _observed("px", 0.0)
    # The small blue of py would lie 0.45 m to the left: in view, so its absence rules py out.
    assert [m.face for m in identify_face(lone, (-0.3, 0.3), (False, False), _in_view(-1, 1))] == ["px"]
    # Out of view: px and py both fit; the view is ambiguous, not guessed.
    faces = {m.face for m in identify_face(lone, (-0.3, 0.3), (False, False), _in_view(-0.3, 0.3))}
    assert faces == {"px", "py"}


def test_a_face_narrower_than_the_laser_returns_is_ruled_out():
    lone = _observed("px", 0.0)
    assert [m.face for m in identify_face(lone, (-0.55, 0.55), (True, True), _in_view(-0.3, 0.3))] == []


def test_fit_averages_views_on_the_circle():
    views = [(np.array([1.0, 0.0, math.pi - 0.1]), 5.0), (np.array([3.0, 2.0, -math.pi + 0.1]), 5.0)]
    fused = fit_box(None, views, [])
    assert fused[:2] == pytest.approx([2.0, 1.0])
    assert abs(abs(fused[2]) - math.pi) < 1e-9
    assert fit_box(None, [], []) is None


def test_fit_takes_a_tracked_face_line_and_keeps_the_rest_of_the_prior():
    prior = np.array([1.0, 1.0, 0.2])
    line = LineMeasurement(np.array([1.0, 0.0]), 1.3, 0.25, 100.0)  # x = 1.3, yaw 0.25
    fused = fit_box(prior, [], [line])
    assert fused[0] == pytest.approx(1.3, abs=0.01) and fused[1] == pytest.approx(1.0)
    assert fused[2] == pytest.approx(0.25, abs=0.001)


def test_tracking_measures_the_face_a_docked_robot_pushes():
    # The box at the origin, yaw 0; a robot 0.3 m from its px face looking at it; its laser sees x = 0.6.
    robot = np.array([0.9, 0.0, math.pi])
    ys = np.linspace(-0.35, 0.35, 30)
    pts = np.stack([np.full(30, 0.3), ys], 1)  # the face in the robot frame: 0.3 m ahead
    seg = extract_segments(pts, np.arange(30) + 75, np.zeros(2), n_beams=181, max_range=1.5)[0]
    lines = track_faces([seg], np.array([0.05, 0.1, 0.05]), robot)  # the prior is off by 5 cm and 3 deg
    assert len(lines) == 1
    fused = fit_box(np.array([0.05, 0.1, 0.05]), [], lines)
    assert fused[0] == pytest.approx(0.0, abs=0.01) and fused[1] == pytest.approx(0.1, abs=0.01)
    assert fused[2] == pytest.approx(0.0, abs=0.01)
    assert to_world(np.array([1.0, 0.0, 0.0]), np.array([1.0, 1.0, math.pi / 2])) == pytest.approx(
        [1.0, 2.0, math.pi / 2])


def test_search_rotates_then_wanders_and_turns_away():
    cfg = SearchConfig(rotate_time=5.0)
    free, blocked = np.full(181, 1.5), np.full(181, 1.5)
    blocked[80:100] = 0.3
    blocked[:90] = 0.4  # more room on the left
    left, right = search_command(1.0, free, 0.1, 0.3, cfg)
    assert left < 0 < right
    assert search_command(6.0, free, 0.1, 0.3, cfg) == pytest.approx([2.5, 2.5])
    left, right = search_command(6.0, blocked, 0.1, 0.3, cfg)
    assert left < 0 < right


@pytest.mark.parametrize("make, message", [
    (lambda: CameraConfig(width=4), "width must be"),
    (lambda: CameraConfig(shadows=1), "shadows must be"),
    (lambda: BlobThresholds(hue_tolerance=30.0), "hue_tolerance must be"),
    (lambda: LineConfig(split_distance=0.0), "split_distance must be"),
    (lambda: FaceConfig(size_ratio=0.9), "size_ratio must be"),
    (lambda: EstimateConfig(agreement_yaw=4.0), "agreement_yaw must be"),
    (lambda: EstimateConfig(sliver_width=-1.0), "sliver_width must be"),
    (lambda: ImageFaceConfig(max_incidence=2.0), "max_incidence must be"),
    (lambda: ImageFaceConfig(iterations=0), "iterations must be"),
    (lambda: ImageFaceConfig(max_distance=0.0), "max_distance must be"),
    (lambda: ImageFaceConfig(spacing_ratio=1.0), "spacing_ratio must be"),
    (lambda: SearchConfig(max_time=0.0), "max_time must be"),
])
def test_bad_settings_raise_one_config_error(make, message):
    with pytest.raises(ConfigError, match=message):
        make()


def _scan_of_line(point, direction, beams, noise=None):
    """Returns of beams (1 deg apart, beam 90 straight ahead) from the origin on the line through ``point``
    along ``direction``, in beam order."""
    origin = np.zeros(2)
    out, kept = [], []
    for k in beams:
        a = math.radians(k - 90)
        d = np.array([math.cos(a), math.sin(a)])
        denom = d[0] * direction[1] - d[1] * direction[0]
        if abs(denom) < 1e-9:
            continue
        lam = ((point[0] - origin[0]) * direction[1] - (point[1] - origin[1]) * direction[0]) / denom
        if lam > 0:
            r = lam + (0.0 if noise is None else noise[len(out)])
            out.append(origin + r * d)
            kept.append(k)
    return np.array(out), np.array(kept)


def test_a_grazing_face_that_goes_on_has_no_edge():
    # A wall 12 deg off the beams' direction: near the laser's range the range grows from beam to beam by
    # more than the jump allows, so the farthest return breaks off the cluster although the wall goes on.
    direction = np.array([math.cos(math.radians(12.0)), math.sin(math.radians(12.0))])
    pts, beams = _scan_of_line(np.array([0.5, 0.3]), direction, range(0, 181))
    near = np.hypot(*pts.T) < 1.45
    pts, beams = pts[near], beams[near]
    assert np.hypot(*(pts[1] - pts[0])) > LineConfig().jump + LineConfig().jump_per_meter * 1.2
    (seg,) = extract_segments(pts, beams, np.zeros(2), n_beams=181, max_range=1.5)
    far_end = int(np.argmax(np.abs(seg.extent)))
    assert not any(seg.edges) and seg.open_ends[far_end]  # no edge there: the face may go on
    far = float((pts[0] - seg.point) @ seg.tangent)
    assert min(abs(far - e) for e in seg.extent) < 1e-6  # the extent reaches the return that broke off


def test_noise_splits_are_merged_back():
    direction = np.array([0.0, 1.0])
    noise = np.zeros(40)
    noise[20] = 0.045  # one return 4.5 cm off: farther from the chord than split_distance
    pts, beams = _scan_of_line(np.array([1.0, 0.0]), direction, range(70, 110), noise=noise)
    segs = extract_segments(pts, beams, np.zeros(2), n_beams=181, max_range=1.6)
    assert len(segs) == 1 and len(segs[0].points) == len(pts)
    pts, beams = _l_shape()  # a real corner stays split
    assert len(extract_segments(pts, beams, np.zeros(2), n_beams=181, max_range=1.6)) == 2


def test_edges_place_a_face_whose_blobs_the_border_cuts():
    # px's one blob cut by the image border (its bearing biased by 5 cm): the laser's two edges place px.
    cut = [SegmentBlob("blue", 0.05, math.nan, True, 0)]
    matches = identify_face(cut, (-0.4, 0.4), (True, True), _in_view(-1, 1))
    assert [(m.face, m.delta) for m in matches] == [("px", pytest.approx(0.0))]
    # Without an edge nothing anchors it: not seen, not guessed.
    assert identify_face(cut, (-0.4, 0.4), (False, False), _in_view(-1, 1)) == []
