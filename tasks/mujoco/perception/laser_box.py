"""The box from the robots' lasers alone: their docked start fixes it, their face lines keep track of it.

**Start.** A round starts with every robot docked at a pushing location it knows (the round's start
locations), its dead reckoning at its surveyed pose. A robot docked at location L stands at a known pose
in the box frame (``BoxPushing.pushing_pose`` of a box at the origin), so its own pose estimate puts the
box at ``pose ∘ docked⁻¹``. A robot's claim counts only when its laser confirms it: one of its laser
segments must lie along a face of the box it puts there (``tracking.track_faces``), so that robots
placed anywhere else (a scripted layout) claim nothing. The start estimate is the fit of the confirmed
claims (each a full pose, weight ``dock_weight``) and of the face lines they see.

**Tracking.** From then on, each look fits the lines of the faces that the robots' lasers find near
where the last estimate puts them (``tracking.track_faces``: the faces' normals give the yaw, their lines
the centre along them, a whole face between two edges the centre along it), with the last estimate as a
weak prior for what no line fixes (``tracking.fit_box``). Looks must come often enough that a pushed box
stays within the tracking gates (``TrackingConfig.max_offset``) between two of them.

**Alignment.** Each robot's own face lines also give its own view of the box; the rigid motion that
carries that view onto the team's estimate (``alignment``) takes the robot's dead-reckoning drift out of
what it maps relative to the box (its laser returns, for the obstacle map).

Only the robots' own data enter: their laser ranges, pose estimates and start locations.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from tasks.mujoco.perception.box_estimate import wrap
from tasks.mujoco.perception.laser_lines import LaserModel, LineConfig, extract_segments
from tasks.mujoco.perception.tracking import LineMeasurement, TrackingConfig, fit_box, track_faces

__all__ = ["align", "alignment", "docked_box", "laser_segments", "start_estimate", "track_box"]


def laser_segments(laser: LaserModel, ranges: np.ndarray, config: LineConfig | None = None) -> list:
    """The straight segments of one scan (``laser_lines.extract_segments``) in the robot frame."""
    points, beams = laser.points(ranges)
    return extract_segments(points, beams, laser.origin, config or LineConfig(), len(laser.directions), laser.max_range)


def docked_box(robot_pose: np.ndarray, docked: Sequence[float]) -> np.ndarray:
    """The box pose (3,) in the world of a robot at ``robot_pose`` (x, y, θ) that stands at ``docked``
    (its pose (x, y, θ) in the box frame)."""
    dx, dy, dth = (float(v) for v in docked)
    yaw = float(robot_pose[2]) - dth
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([float(robot_pose[0]) - (c * dx - s * dy), float(robot_pose[1]) - (s * dx + c * dy), wrap(yaw)])


def start_estimate(poses: Sequence[np.ndarray], docked: Sequence[Sequence[float] | None],
                   segments: Sequence[list], config: TrackingConfig | None = None,
                   dock_weight: float = 20.0) -> tuple[np.ndarray | None, list[bool]]:
    """The box at a round's start from the robots' docked claims that their lasers confirm.

    Args:
        poses: Each robot's pose estimate (3,), world frame.
        docked: Each robot's start pose in the box frame (None: no claim).
        segments: Each robot's laser segments (robot frame).
        config: Tracking gates and weights.
        dock_weight: Weight of a confirmed claim's full pose (a laser line's weight is its returns).

    Returns:
        The estimate (None when no claim is confirmed) and which claims were confirmed.
    """
    config = config or TrackingConfig()
    claims, lines, confirmed = [], [], []
    for pose, start, segs in zip(poses, docked, segments):
        ok = False
        if start is not None:
            box = docked_box(pose, start)
            own = track_faces(segs, box, pose, config)
            ok = bool(own)
            if ok:
                claims.append((box, dock_weight))
        confirmed.append(ok)
    if not claims:
        return None, confirmed
    prior = _mean_pose([c for c, _ in claims])
    for pose, segs in zip(poses, segments):
        lines += track_faces(segs, prior, pose, config)
    return fit_box(prior, claims, lines, config), confirmed


def track_box(estimate: np.ndarray, poses: Sequence[np.ndarray], segments: Sequence[list],
              config: TrackingConfig | None = None) -> tuple[np.ndarray, list[list[LineMeasurement]]]:
    """The box re-fitted to the face lines the robots' lasers find near ``estimate`` (3,), and those lines
    per robot; the estimate itself where none is found."""
    config = config or TrackingConfig()
    per_robot = [track_faces(segs, estimate, pose, config) for pose, segs in zip(poses, segments)]
    lines = [m for own in per_robot for m in own]
    if not lines:
        return np.asarray(estimate, dtype=float).copy(), per_robot
    return fit_box(estimate, [], lines, config), per_robot


def alignment(team: np.ndarray, lines: list[LineMeasurement], config: TrackingConfig | None = None
              ) -> np.ndarray | None:
    """The shift of one robot's frame onto the team's box estimate: its own box estimate is the team's
    re-fitted to its own face lines alone (what they do not fix stays the team's), and the rigid motion
    (dx [m], dy [m], dθ [rad]) that carries its own estimate onto the team's is returned (``align`` applies
    it); None without lines. A robot whose dead reckoning drifted sees the box where the drift puts it:
    the alignment takes the drift out of what it maps relative to the box."""
    if not lines:
        return None
    own = fit_box(team, [], lines, config or TrackingConfig())
    dth = wrap(float(team[2] - own[2]))
    c, s = math.cos(dth), math.sin(dth)
    # p -> R(dth) (p - own) + team, as a rotation about the origin followed by a shift.
    shift = np.asarray(team[:2], dtype=float) - np.array([c * own[0] - s * own[1], s * own[0] + c * own[1]])
    return np.array([shift[0], shift[1], dth])


def align(pose: np.ndarray, shift: np.ndarray | None) -> np.ndarray:
    """``pose`` (x, y, θ) carried by an ``alignment`` (None: unchanged)."""
    pose = np.asarray(pose, dtype=float)
    if shift is None:
        return pose.copy()
    c, s = math.cos(shift[2]), math.sin(shift[2])
    return np.array([c * pose[0] - s * pose[1] + shift[0], s * pose[0] + c * pose[1] + shift[1],
                     wrap(float(pose[2] + shift[2]))])


def _mean_pose(poses: Sequence[np.ndarray]) -> np.ndarray:
    p = np.array(poses, dtype=float).reshape(-1, 3)
    return np.array([p[:, 0].mean(), p[:, 1].mean(), math.atan2(np.sin(p[:, 2]).mean(), np.cos(p[:, 2]).mean())])
