"""Relocalization against the arena's walls: the laser's returns from a known wall fix one coordinate.

Dead reckoning drifts without bound (the pushes' wheel slip alone moved estimates by 0.3-0.7 m per push,
measured under ``realistic``), and relocalizing at a box face only makes a robot agree with the team's box
estimate, itself placed from the robots' drifting poses. The walls are the one absolute reference the robots
know: the inner faces of the 8 m arena lie at x = ±h and y = ±h. A robot whose scan, put into the world from
its own pose estimate, has a run of returns near one of those lines (within ``window``, away from the box
estimate and the peers) fits a line to them; where the fit is straight (residuals within ``outlier``), long
enough (``min_span``) and nearly parallel to the wall (the compass keeps the heading within a few degrees),
the line's offset at the robot's own place along the wall is its position error across the wall. The
correction shifts the estimate across that wall only; a corner corrects both coordinates (its returns within
the window of both walls are left out).
"""

from __future__ import annotations

import math

import numpy as np

from tasks.mujoco.control.docking import LaserMount, line_fit
from tasks.mujoco.control.geometry import Scene

__all__ = ["wall_correction"]


def _world_hits(ranges, mount: LaserMount, pose) -> np.ndarray:
    r = np.asarray(ranges, dtype=float)
    _, cos, sin = mount.beam_fan(len(r))
    hit = np.isfinite(r) & (r < mount.max_range - 1e-3)
    lx, ly = mount.x + r[hit] * cos[hit], mount.y + r[hit] * sin[hit]
    c, s = math.cos(float(pose[2])), math.sin(float(pose[2]))
    return np.column_stack([pose[0] + c * lx - s * ly, pose[1] + s * lx + c * ly])


def wall_correction(ranges, mount: LaserMount, pose, arena_half: float, box_rect=None, peers=(),
                    peer_radius: float = 0.35, window: float = 0.5, outlier: float = 0.03, min_points: int = 10,
                    min_span: float = 0.4, max_tilt: float = math.radians(6.0)) -> np.ndarray:
    """The shift (2,) [m] to add to the position estimate ``pose`` (x, y, θ) from the walls in one scan.

    Args:
        ranges: The scan (n_beams,) [m], right to left.
        mount: The laser's mount.
        pose: The robot's pose estimate.
        arena_half: The walls' inner faces lie at ±arena_half [m].
        box_rect: The box estimate (cx, cy, yaw, half_length, half_width), whose returns are left out (None:
            none).
        peers: (k, 2) the peers' positions, whose returns (within ``peer_radius``) are left out.
        window: Returns this close to a wall's line, by the estimate, are taken for that wall [m].
        outlier: Largest residual of a return kept in the line fit [m].
        min_points: Fewest returns on a wall for a fix.
        min_span: Shortest stretch of wall the returns must cover [m].
        max_tilt: Largest angle between the fitted line and the wall [rad].

    Returns:
        (dx, dy) [m]; zero along a wall that was not seen.
    """
    shift = np.zeros(2)
    reach = math.hypot(mount.x, mount.y) + mount.max_range  # no return lies farther from the robot
    if max(abs(float(pose[0])), abs(float(pose[1]))) + reach < arena_half - window - 1e-9:
        return shift  # no wall within the laser's reach
    points = _world_hits(ranges, mount, pose)
    if len(points) < min_points:
        return shift
    # Leaving returns out only removes candidates: a scan with too few returns near every wall fixes nothing.
    if not any(np.count_nonzero(np.abs(points[:, axis] - side * arena_half) <= window) >= min_points
               for axis in (0, 1) for side in (-1.0, 1.0)):
        return shift
    keep = np.ones(len(points), dtype=bool)
    if box_rect is not None:
        keep &= Scene(arena_half, (), [box_rect]).clearance(points) > window
    for p in np.asarray(peers, dtype=float).reshape(-1, 2):
        keep &= np.hypot(*(points - p).T) > peer_radius + 0.1
    points = points[keep]
    # Near a corner a return lies within the window of both walls: it is left out, as it fits neither line.
    by_wall = [np.abs(np.abs(points[:, axis]) - arena_half) <= window for axis in (0, 1)]
    points = points[~(by_wall[0] & by_wall[1])]
    for axis in (0, 1):
        for side in (-1.0, 1.0):
            wall = side * arena_half
            across, along = points[:, axis], points[:, 1 - axis]
            near = np.abs(across - wall) <= window
            if near.sum() < min_points:
                continue
            a, u = across[near], along[near]
            for _ in range(2):  # the line across = c0 + c1·along, refitted without the outliers
                c1, c0 = line_fit(u, a)
                good = np.abs(a - (c0 + c1 * u)) <= outlier
                a, u = a[good], u[good]
                if len(a) < min_points:
                    break
            if len(a) < min_points or np.ptp(u) < min_span:
                continue
            c1, c0 = line_fit(u, a)
            if abs(math.atan(c1)) > max_tilt:
                continue
            shift[axis] = wall - (c0 + c1 * float(pose[1 - axis]))
    return shift
