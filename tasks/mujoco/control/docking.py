"""Docking onto a box face with the laser: the face's distance and direction relative to the robot.

The dead-reckoned pose drifts by about a centimetre per metre driven, and a compass bias turns that into a
sideways error; a robot that docked on dead reckoning alone could touch the face or stop short. So during the
final, straight leg the robot measures the face it drives at: the laser beams within ``window`` of straight
ahead that hit something closer than the maximum range are fitted with a line (least squares, twice, the
second time without the points more than ``outlier`` from the first line: a peer's bumper beside the face).
The line gives the perpendicular distance from the robot's origin to the face and the direction of the face's
normal in the robot's frame. The docking leg is re-aimed on each fresh scan (``Leg.retarget``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

__all__ = ["FaceFix", "LaserMount", "fit_face", "laser_mount"]


class LaserMount(NamedTuple):
    """Where a robot's laser sits and how it reads.

    Attributes:
        x: Robot frame x of the laser [m].
        y: Robot frame y of the laser [m].
        yaw: Laser heading in the robot frame [rad].
        max_range: Range read where nothing is hit [m].
    """

    x: float
    y: float
    yaw: float
    max_range: float


class FaceFix(NamedTuple):
    """A face seen by the laser, in the robot's frame.

    Attributes:
        distance: Perpendicular distance from the robot's origin to the face's line [m].
        normal: Direction of the face's inward normal (from the robot toward the face) in the robot's
            frame [rad]; 0 when the robot faces the face squarely.
        points: Beams the fit used.
    """

    distance: float
    normal: float
    points: int


def laser_mount(physics, robot, max_range: float) -> LaserMount:
    """The laser mount of ``robot`` (an entity of the task) from its ``laser`` site."""
    site = physics.bind(robot.mjcf_model.find("site", "laser"))
    x, y, yaw = robot.true_pose(physics)
    dx, dy = np.asarray(site.xpos[:2]) - (x, y)
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.asarray(site.xmat).reshape(3, 3)
    return LaserMount(float(c * dx + s * dy), float(-s * dx + c * dy),
                      float(math.remainder(math.atan2(rot[1, 0], rot[0, 0]) - yaw, 2 * math.pi)), float(max_range))


def fit_face(ranges, mount: LaserMount, window: float = math.radians(30.0), outlier: float = 0.02,
             min_points: int = 8) -> FaceFix | None:
    """Fit the face ahead of the robot in one laser scan.

    Args:
        ranges: (n_beams,) ranges [m], right (−90°) to left (+90°).
        mount: The laser's mount.
        window: Half-width of the cone ahead that is fitted [rad].
        outlier: Points farther than this from the first fit are dropped before the second [m].
        min_points: Fewer beams on the face than this give no fix.

    Returns:
        The face, or None where too few beams hit it.
    """
    r = np.asarray(ranges, dtype=float)
    angles = mount.yaw + np.linspace(-math.pi / 2, math.pi / 2, len(r))
    keep = (np.abs(angles) <= window) & (r < mount.max_range - 1e-3) & np.isfinite(r)
    if keep.sum() < min_points:
        return None
    x = mount.x + r[keep] * np.cos(angles[keep])
    y = mount.y + r[keep] * np.sin(angles[keep])
    # The face as x = a + b y; the nearest points ahead first, so that a far wall cannot win.
    near = x <= np.median(x) + 0.1
    x, y = x[near], y[near]
    for _ in range(2):
        if len(x) < min_points:
            return None
        b, a = np.polyfit(y, x, 1)
        resid = np.abs(x - (a + b * y)) / math.sqrt(1 + b * b)
        good = resid <= outlier
        x, y = x[good], y[good]
    if len(x) < min_points:
        return None
    b, a = np.polyfit(y, x, 1)
    return FaceFix(float(a / math.sqrt(1 + b * b)), float(-math.atan(b)), int(len(x)))
