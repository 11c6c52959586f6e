"""The team's box estimate: the robots' shared estimates, and the lasers' tracking of a known box for
robots too close to it to see its blobs (docked, pushing).

Each robot that sees the box shares its estimate in the world frame (its own box estimate put there from
its dead-reckoned pose); a robot that does not uses the team's estimate, as in the paper.

Given the team's last estimate (the prior), each robot predicts where the box's faces lie in its own frame
(from its dead-reckoned pose). A laser segment that lies along a predicted face (normals within
``max_angle``, lines within ``max_offset``, the segment within the face's span) measures that face: its
normal gives the box's yaw, its line the box centre's coordinate along the normal; a segment that covers
the whole face between two edges also gives the coordinate along the face.

The team's estimate is then the weighted least-squares fit of all the measurements: the camera views'
full poses (weight: their laser support), the laser-tracked faces' lines (weight: their returns), and the
prior, weakly (``prior_weight``), so that a direction no measurement fixes keeps its last value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from tasks.mujoco.perception.box_estimate import wrap
from tasks.mujoco.perception.faces import FACE_HALF_DEPTH, FACE_HALF_WIDTH, FACE_NORMAL_ANGLE
from tasks.mujoco.perception.laser_lines import LineSegment
from tasks.mujoco.validation import check_integer, check_number

__all__ = ["LineMeasurement", "TrackingConfig", "fit_box", "track_faces"]


@dataclass(frozen=True)
class TrackingConfig:
    """Gates and weights of the laser tracking.

    Attributes:
        max_angle: Largest angle between a segment's normal and a predicted face's [rad].
        max_offset: Largest distance between their lines [m].
        min_points: Least returns of a segment that tracks a face.
        prior_weight: Weight of the prior in the fit, per coordinate (a segment's weight is its returns).
    """

    max_angle: float = math.radians(15.0)
    max_offset: float = 0.25
    min_points: int = 6
    prior_weight: float = 1.0

    def __post_init__(self) -> None:
        check_number("max_angle", self.max_angle, 0.0, math.pi / 4, low_open=True, unit=" [rad]")
        check_number("max_offset", self.max_offset, 0.0, low_open=True, unit=" [m]")
        check_integer("min_points", self.min_points, 2)
        check_number("prior_weight", self.prior_weight, 0.0, low_open=True)


class LineMeasurement(NamedTuple):
    """A linear measurement of the box centre, ``direction · centre = value``, and of its yaw.

    Attributes:
        direction: (2,) unit direction in the world frame.
        value: The centre's coordinate along it [m].
        yaw: The box yaw the face's normal gives [rad] (nan: none).
        weight: The measurement's weight (its laser returns).
    """

    direction: np.ndarray
    value: float
    yaw: float
    weight: float


def track_faces(segments: list[LineSegment], prior: np.ndarray, robot_pose: np.ndarray,
                config: TrackingConfig = TrackingConfig()) -> list[LineMeasurement]:
    """The measurements of one robot's laser segments that lie along faces of the prior box.

    Args:
        segments: The robot's laser segments (robot frame).
        prior: (3,) the team's last box estimate, world frame.
        robot_pose: (3,) the robot's pose estimate, world frame.
        config: Gates.
    """
    x, y, th = (float(v) for v in robot_pose)
    c, s = math.cos(th), math.sin(th)
    rot = np.array([[c, -s], [s, c]])
    dx, dy = prior[0] - x, prior[1] - y
    centre = np.array([c * dx + s * dy, -s * dx + c * dy])  # prior centre in the robot frame
    yaw = float(prior[2]) - th
    out = []
    for seg in segments:
        if len(seg.points) < config.min_points:
            continue
        seg_angle = math.atan2(seg.normal[1], seg.normal[0])
        for face, angle in FACE_NORMAL_ANGLE.items():
            if abs(wrap(seg_angle - yaw - angle)) > config.max_angle:
                continue
            n = np.array([math.cos(yaw + angle), math.sin(yaw + angle)])
            face_centre = centre + FACE_HALF_DEPTH[face] * n
            if abs(float((seg.point - face_centre) @ n)) > config.max_offset:
                continue
            t = np.array([-n[1], n[0]])
            ends = [float((seg.point + e * seg.tangent - face_centre) @ t) for e in seg.extent]
            if max(abs(e) for e in ends) > FACE_HALF_WIDTH[face] + config.max_offset:
                continue
            value = float(seg.point @ seg.normal) - FACE_HALF_DEPTH[face]
            world_n = rot @ seg.normal
            box_yaw = wrap(seg_angle - angle + th)
            w = float(len(seg.points))
            out.append(LineMeasurement(world_n, value + float(world_n @ robot_pose[:2]), box_yaw, w))
            if all(seg.edges) and abs(seg.length - 2 * FACE_HALF_WIDTH[face]) < 0.08:
                mid = seg.point + 0.5 * (seg.extent[0] + seg.extent[1]) * seg.tangent
                world_t = rot @ seg.tangent
                out.append(LineMeasurement(world_t, float(mid @ seg.tangent) + float(world_t @ robot_pose[:2]),
                                           math.nan, w))
            break
    return out


def fit_box(prior: np.ndarray | None, views: list[tuple[np.ndarray, float]], lines: list[LineMeasurement],
            config: TrackingConfig = TrackingConfig()) -> np.ndarray | None:
    """The weighted least-squares box pose (3,) from full pose estimates ``views`` ((pose, weight) pairs,
    world frame), line measurements and the prior; None with nothing to fit.

    The centre solves the 2 x 2 normal equations (in plain floats: a handful of rows, where array calls
    would cost more than the arithmetic); where they leave a direction unfixed, the least-norm solution.
    The yaw is the weighted circular mean about the best weighted yaw (the first of equal weights)."""
    rows: list[tuple[float, float, float, float]] = []  # (a0, a1, value, weight)
    yaws: list[tuple[float, float]] = []  # (yaw, weight)
    for pose, w in views:
        px, py, pyaw = (float(v) for v in pose[:3])
        rows += [(1.0, 0.0, px, float(w)), (0.0, 1.0, py, float(w))]
        yaws.append((pyaw, float(w)))
    for m in lines:
        rows.append((float(m.direction[0]), float(m.direction[1]), float(m.value), float(m.weight)))
        if not math.isnan(m.yaw):
            yaws.append((float(m.yaw), float(m.weight)))
    if prior is not None:
        px, py, pyaw = (float(v) for v in prior[:3])
        rows += [(1.0, 0.0, px, config.prior_weight), (0.0, 1.0, py, config.prior_weight)]
        yaws.append((pyaw, config.prior_weight))
    if not rows or (prior is None and not views and len(rows) < 2):
        return None
    n00 = n01 = n11 = r0 = r1 = 0.0
    for a0, a1, b, w in rows:
        n00 += w * a0 * a0
        n01 += w * a0 * a1
        n11 += w * a1 * a1
        r0 += w * a0 * b
        r1 += w * a1 * b
    det = n00 * n11 - n01 * n01
    if abs(det) > 1e-9 * max(n00 + n11, 1e-12) ** 2:
        x, y = (n11 * r0 - n01 * r1) / det, (n00 * r1 - n01 * r0) / det
    else:  # one direction unfixed: the least-norm solution
        a = np.array([(a0, a1) for a0, a1, _, _ in rows])
        sw = np.sqrt(np.array([w for *_, w in rows]))
        (x, y), *_ = np.linalg.lstsq(a * sw[:, None], np.array([b for _, _, b, _ in rows]) * sw, rcond=None)
    ref = max(yaws, key=lambda t: t[1])[0]
    total = sum(w for _, w in yaws)
    yaw = ref + sum(wrap(v - ref) * w for v, w in yaws) / total
    return np.array([float(x), float(y), wrap(yaw)])
