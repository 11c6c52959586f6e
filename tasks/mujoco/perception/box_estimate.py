"""One robot's box estimate: blob bearings plus the laser's face lines give the box pose in the robot frame,
and the robot's dead-reckoned pose turns it into the world frame.

For each laser segment the blobs whose bearings meet it within its extent (the nearest segment along the
bearing wins) are matched to the faces' patterns (``faces.identify_face``). An identified face fixes the
box: its yaw is the direction of the segment's normal (the face's outward normal) minus the face's normal
angle in the box frame, and its centre lies ``delta`` along the segment and half the box's depth behind
it. With two faces identified (a corner view) the two estimates are averaged when they agree (within
``agreement_distance`` and ``agreement_yaw``); otherwise the face with more laser returns wins.

No face identified is an explicit "not seen" (``BoxObservation.seen`` False, with the reason): the box is
never guessed from laser returns alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from models.specs import BOX
from tasks.mujoco.perception.blobs import ImageBlob
from tasks.mujoco.perception.camera import CameraModel
from tasks.mujoco.perception.faces import (
    FACE_HALF_DEPTH,
    FACE_NORMAL_ANGLE,
    FaceConfig,
    FaceMatch,
    SegmentBlob,
    identify_face,
)
from tasks.mujoco.perception.laser_lines import LaserModel, LineConfig, LineSegment, extract_segments
from tasks.mujoco.validation import check_number

__all__ = ["BoxObservation", "EstimateConfig", "FaceView", "estimate_box", "to_world", "wrap"]

#: Height of the box centre above the floor [m].
_BOX_CENTRE_HEIGHT = BOX.size[2] / 2


def wrap(angle: float) -> float:
    """``angle`` wrapped to [−π, π) [rad]."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class EstimateConfig:
    """Settings of the box estimate.

    Attributes:
        lines: Laser line extraction.
        faces: Face matching.
        bearing_margin: How far beyond a segment's returns a blob's bearing may meet its line [m].
        bearing_reach: How far beyond them it may meet the line of the nearest segment, where none is met
            within ``bearing_margin`` (a face partly beyond the laser's range) [m].
        agreement_distance: Largest distance between two faces' centre estimates that are averaged [m].
        agreement_yaw: Largest difference between two faces' yaw estimates that are averaged [rad].
    """

    lines: LineConfig = LineConfig()
    faces: FaceConfig = FaceConfig()
    bearing_margin: float = 0.08
    bearing_reach: float = 0.6
    agreement_distance: float = 0.15
    agreement_yaw: float = math.radians(10.0)

    def __post_init__(self) -> None:
        check_number("bearing_margin", self.bearing_margin, 0.0, unit=" [m]")
        check_number("bearing_reach", self.bearing_reach, self.bearing_margin, unit=" [m]")
        check_number("agreement_distance", self.agreement_distance, 0.0, low_open=True, unit=" [m]")
        check_number("agreement_yaw", self.agreement_yaw, 0.0, math.pi, low_open=True, unit=" [rad]")


class FaceView(NamedTuple):
    """A face identified on one laser segment, and the box pose it gives.

    Attributes:
        match: The face match.
        segment: The laser segment.
        pose: (3,) box x [m], y [m], yaw [rad] in the robot frame.
    """

    match: FaceMatch
    segment: LineSegment
    pose: np.ndarray


class BoxObservation(NamedTuple):
    """What one robot makes of one camera image and one laser scan.

    Attributes:
        seen: Whether a face was identified.
        pose: (3,) box x [m], y [m], yaw [rad] in the robot frame; None when not seen.
        faces: The identified faces.
        blobs: The image blobs.
        segments: The laser segments.
        reason: Why the box is not seen ("" when seen).
    """

    seen: bool
    pose: np.ndarray | None
    faces: tuple[FaceView, ...]
    blobs: tuple[ImageBlob, ...]
    segments: tuple[LineSegment, ...]
    reason: str

    @property
    def weight(self) -> int:
        """Laser returns on the identified faces (a measure of the estimate's support)."""
        return int(sum(len(f.segment.points) for f in self.faces))


def _in_view(camera: CameraModel, segment: LineSegment, floor_height: float):
    """``in_view(s, z, radius)`` for ``faces.identify_face``: 2 where a disc on the segment's line would be
    fully in the image, 1 where only its centre would be, 0 otherwise."""
    def in_view(s: float, z: float, radius: float) -> int:
        xy = segment.point + s * segment.tangent
        pts = np.array([[xy[0], xy[1], floor_height + _BOX_CENTRE_HEIGHT + z]])
        uv, ahead = camera.project(pts)
        if not ahead[0]:
            return 0
        depth = float(np.linalg.norm(pts[0] - camera.position))
        r = camera.focal * radius / depth + 1.0
        u, v = uv[0]
        if r <= u <= camera.width - r and r <= v <= camera.height - r:
            return 2
        return int(2.0 <= u <= camera.width - 2.0 and 2.0 <= v <= camera.height - 2.0)
    return in_view


def _radius(blob: ImageBlob, dist3: float, cos_incidence: float, focal: float) -> float:
    """A blob's radius [m] from its image height, or from its width where the top or bottom border cuts it
    (a disc on a face seen at incidence θ is cos θ as wide as high); nan where both are cut."""
    if not blob.cut_rows:
        return 0.5 * blob.height * dist3 / focal
    if not blob.cut_sides and cos_incidence > 0.3:
        return 0.5 * blob.width * dist3 / focal / cos_incidence
    return math.nan


def _place_blobs(blobs, camera: CameraModel, segments, margin: float, reach: float) -> list[list[SegmentBlob]]:
    """Per segment, the blobs whose bearings meet it: the nearest segment along the bearing whose returns
    the bearing meets within ``margin`` [m], else the nearest whose line it meets within ``reach`` [m]
    beyond its returns (a face partly beyond the laser's range)."""
    per_segment: list[list[SegmentBlob]] = [[] for _ in segments]
    if not blobs or not segments:
        return per_segment
    rays = camera.rays(np.array([b.centroid for b in blobs]))
    origin = camera.position[:2]
    for i, (blob, ray) in enumerate(zip(blobs, rays)):
        horizontal = max(float(np.linalg.norm(ray[:2])), 1e-12)
        d = ray[:2] / horizontal
        hits = [(seg.intersect(origin, d), k) for k, seg in enumerate(segments)]
        found = None
        for allowed in (margin, reach):
            inside = [(lam, k, s) for (lam, s), k in hits
                      if segments[k].extent[0] - allowed <= s <= segments[k].extent[1] + allowed]
            if inside:
                found = min(inside)
                break
        if found is None:
            continue
        lam, k, s = found
        cos_inc = abs(float(d @ segments[k].normal))
        radius = _radius(blob, lam / horizontal, cos_inc, camera.focal)
        per_segment[k].append(SegmentBlob(blob.color, s, radius, blob.cut_sides, i))
    return per_segment


def _face_pose(match: FaceMatch, seg: LineSegment) -> np.ndarray:
    centre = seg.point + match.delta * seg.tangent - FACE_HALF_DEPTH[match.face] * seg.normal
    yaw = wrap(math.atan2(seg.normal[1], seg.normal[0]) - FACE_NORMAL_ANGLE[match.face])
    return np.array([centre[0], centre[1], yaw])


def _combine(views: list[FaceView], cfg: EstimateConfig) -> np.ndarray:
    best = max(views, key=lambda v: len(v.segment.points))
    agree = [v for v in views if np.hypot(*(v.pose[:2] - best.pose[:2])) <= cfg.agreement_distance
             and abs(wrap(v.pose[2] - best.pose[2])) <= cfg.agreement_yaw]
    w = np.array([len(v.segment.points) for v in agree], dtype=float)
    xy = (w[:, None] * np.array([v.pose[:2] for v in agree])).sum(0) / w.sum()
    yaw = best.pose[2] + float(np.average([wrap(v.pose[2] - best.pose[2]) for v in agree], weights=w))
    return np.array([xy[0], xy[1], wrap(yaw)])


def estimate_box(blobs: list[ImageBlob], ranges: np.ndarray, camera: CameraModel, laser: LaserModel,
                 floor_height: float, config: EstimateConfig = EstimateConfig()) -> BoxObservation:
    """The box pose in the robot frame from one image's blobs and one laser scan.

    Args:
        blobs: The image's blobs (``blobs.detect_blobs``).
        ranges: (n_beams,) laser ranges [m].
        camera: The camera's pinhole model in the robot frame.
        laser: The laser's geometry in the robot frame.
        floor_height: Height of the floor in the robot frame [m].
        config: Settings.
    """
    points, beams = laser.points(ranges)
    segments = extract_segments(points, beams, laser.origin, config.lines, len(laser.directions), laser.max_range)
    if not blobs:
        return BoxObservation(False, None, (), tuple(blobs), tuple(segments), "no blob in the image")
    placed = _place_blobs(blobs, camera, segments, config.bearing_margin, config.bearing_reach)
    views = []
    for seg, seg_blobs in zip(segments, placed):
        if not seg_blobs:
            continue
        match = identify_face(seg_blobs, seg.extent, seg.edges, _in_view(camera, seg, floor_height),
                              config.faces)
        if match is not None:
            views.append(FaceView(match, seg, _face_pose(match, seg)))
    if not views:
        reason = ("no blob on a laser segment" if not any(placed) else "no face pattern fits the blobs")
        return BoxObservation(False, None, (), tuple(blobs), tuple(segments), reason)
    return BoxObservation(True, _combine(views, config), tuple(views), tuple(blobs), tuple(segments), "")


def to_world(pose_in_robot: np.ndarray, robot_pose: np.ndarray) -> np.ndarray:
    """A pose (x [m], y [m], yaw [rad]) in the frame of a robot at ``robot_pose`` (x, y, θ) in the world."""
    x, y, th = (float(v) for v in robot_pose)
    c, s = math.cos(th), math.sin(th)
    px, py, pyaw = (float(v) for v in pose_in_robot)
    return np.array([x + c * px - s * py, y + s * px + c * py, wrap(th + pyaw)])
