"""The planar distance arithmetic of the approach, compiled (numba, cached next to the sources).

``geometry.Scene`` and the path search (``grid_search``) call these kernels; the planner and the approach ask
for thousands of distances per decision step, and numpy's per-call overhead on arrays of a few points was most
of the approach's cost. Each kernel repeats, operation for operation, the numpy expressions it replaces
(written out in ``geometry``'s docstrings), so point distances agree with them to the last bit; only corner
positions may differ in the last bit, where numpy's small matrix product rounds differently.

Shapes: ``discs`` is (k, 3) (x, y, radius) [m]; ``rects`` is (k, 5) oriented rectangles (cx, cy, yaw,
half_length, half_width) [m, rad]; the walls are the square |x|, |y| = ``arena_half``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["axes", "clearance_with_axes", "footprint_rectangles", "point_clearance", "points_clearance",
           "rectangle_clearance", "rectangle_distance", "rectangles_clearance", "rectangles_overlap",
           "segment_clear", "segment_clear_spaced"]


@njit(cache=True)
def _point_rect(px, py, cx, cy, c, s, hx, hy):
    """Distance from (px, py) to the rectangle centred at (cx, cy) with axes (c, s), half-sides hx, hy."""
    dx, dy = px - cx, py - cy
    qx = abs(c * dx + s * dy) - hx
    qy = abs(-s * dx + c * dy) - hy
    return math.hypot(max(qx, 0.0), max(qy, 0.0))


@njit(cache=True)
def axes(rects):
    """(k, 6) rectangles with their axes: (cx, cy, cos yaw, sin yaw, half_length, half_width)."""
    out = np.empty((rects.shape[0], 6))
    for k in range(rects.shape[0]):
        out[k, 0], out[k, 1] = rects[k, 0], rects[k, 1]
        out[k, 2], out[k, 3] = math.cos(rects[k, 2]), math.sin(rects[k, 2])
        out[k, 4], out[k, 5] = rects[k, 3], rects[k, 4]
    return out


@njit(cache=True)
def clearance_with_axes(px, py, arena_half, discs, ax):
    """Distance from one point to the nearest wall, disc or rectangle [m] (≤ 0 inside one); the rectangles
    as ``axes`` gives them."""
    best = arena_half - max(abs(px), abs(py))
    for k in range(discs.shape[0]):
        d = math.hypot(px - discs[k, 0], py - discs[k, 1]) - discs[k, 2]
        if d < best:
            best = d
    for k in range(ax.shape[0]):
        d = _point_rect(px, py, ax[k, 0], ax[k, 1], ax[k, 2], ax[k, 3], ax[k, 4], ax[k, 5])
        if d < best:
            best = d
    return best


@njit(cache=True)
def point_clearance(px, py, arena_half, discs, rects):
    """Distance from one point to the nearest wall, disc or rectangle [m] (≤ 0 inside one)."""
    return clearance_with_axes(px, py, arena_half, discs, axes(rects))


@njit(cache=True)
def points_clearance(points, arena_half, discs, rects):
    """``point_clearance`` of each point (k, 2)."""
    ax = axes(rects)
    out = np.empty(points.shape[0])
    for k in range(points.shape[0]):
        out[k] = clearance_with_axes(points[k, 0], points[k, 1], arena_half, discs, ax)
    return out


@njit(cache=True)
def segment_clear(ax, ay, bx, by, t, clearance, arena_half, discs, rects):
    """Whether every point a + t_k (b − a), for the fractions ``t`` (k,), keeps ``clearance`` [m]."""
    dx, dy = bx - ax, by - ay
    prepared = axes(rects)
    for k in range(t.shape[0]):
        if clearance_with_axes(ax + t[k] * dx, ay + t[k] * dy, arena_half, discs, prepared) < clearance:
            return False
    return True


@njit(cache=True)
def _corners(rect):
    """(4, 2) corners of an oriented rectangle, in the order of ``geometry._corners``."""
    cx, cy, yaw, hx, hy = rect[0], rect[1], rect[2], rect[3], rect[4]
    c, s = math.cos(yaw), math.sin(yaw)
    out = np.empty((4, 2))
    for k in range(4):
        lx = hx if k == 0 or k == 3 else -hx
        ly = hy if k < 2 else -hy
        out[k, 0] = lx * c + ly * -s + cx
        out[k, 1] = lx * s + ly * c + cy
    return out


@njit(cache=True)
def _overlap(ca, cb, a_yaw, b_yaw):
    for m in range(4):
        yaw = (a_yaw, a_yaw + math.pi / 2, b_yaw, b_yaw + math.pi / 2)[m]
        ux, uy = math.cos(yaw), math.sin(yaw)
        a_lo, a_hi, b_lo, b_hi = np.inf, -np.inf, np.inf, -np.inf
        for k in range(4):
            pa = ca[k, 0] * ux + ca[k, 1] * uy
            pb = cb[k, 0] * ux + cb[k, 1] * uy
            a_lo, a_hi = min(a_lo, pa), max(a_hi, pa)
            b_lo, b_hi = min(b_lo, pb), max(b_hi, pb)
        if a_hi < b_lo or b_hi < a_lo:
            return False
    return True


@njit(cache=True)
def rectangles_overlap(a, b):
    """Whether two oriented rectangles (5,) overlap (separating axis test)."""
    return _overlap(_corners(a), _corners(b), a[2], b[2])


@njit(cache=True)
def _corners_to_rect(corners, rect):
    c, s = math.cos(rect[2]), math.sin(rect[2])
    best = np.inf
    for k in range(4):
        best = min(best, _point_rect(corners[k, 0], corners[k, 1], rect[0], rect[1], c, s, rect[3], rect[4]))
    return best


@njit(cache=True)
def _rect_distance(a, ca, b):
    cb = _corners(b)
    if _overlap(ca, cb, a[2], b[2]):
        return 0.0
    return min(_corners_to_rect(ca, b), _corners_to_rect(cb, a))


@njit(cache=True)
def rectangle_distance(a, b):
    """Least distance between two oriented rectangles (5,) [m]; 0 where they overlap."""
    return _rect_distance(a, _corners(a), b)


@njit(cache=True)
def rectangle_clearance(rect, arena_half, discs, rects):
    """Least distance from an oriented rectangle (5,) to every wall, disc and rectangle [m] (0 on overlap)."""
    ca = _corners(rect)
    reach = 0.0
    for k in range(4):
        reach = max(reach, abs(ca[k, 0]), abs(ca[k, 1]))
    best = arena_half - reach
    c, s = math.cos(rect[2]), math.sin(rect[2])
    for k in range(discs.shape[0]):
        best = min(best, _point_rect(discs[k, 0], discs[k, 1], rect[0], rect[1], c, s, rect[3], rect[4])
                   - discs[k, 2])
    for k in range(rects.shape[0]):
        best = min(best, _rect_distance(rect, ca, rects[k]))
    return best


@njit(cache=True)
def rectangles_clearance(queries, arena_half, discs, rects):
    """``rectangle_clearance`` of each rectangle (m, 5)."""
    out = np.empty(queries.shape[0])
    for k in range(queries.shape[0]):
        out[k] = rectangle_clearance(queries[k], arena_half, discs, rects)
    return out


@njit(cache=True)
def segment_clear_spaced(ax, ay, bx, by, step, clearance, arena_half, discs, ax_rects):
    """Whether the segment a–b keeps ``clearance`` [m], checked at n = max(2, ⌈|b − a| / step⌉ + 1) points
    evenly spaced from a to b (the fractions of ``np.linspace(0, 1, n)``); rectangles as ``axes`` gives them."""
    dx, dy = bx - ax, by - ay
    n = max(2, int(math.ceil(math.sqrt(dx * dx + dy * dy) / step)) + 1)
    fraction = 1.0 / (n - 1)
    for k in range(n):
        t = k * fraction if k < n - 1 else 1.0
        if clearance_with_axes(ax + t * dx, ay + t * dy, arena_half, discs, ax_rects) < clearance:
            return False
    return True


@njit(cache=True)
def footprint_rectangles(poses, centre, half_length, half_width):
    """(k, 5) oriented rectangles of a footprint (its centre at robot frame x = ``centre``) at poses (k, 3)."""
    out = np.empty((poses.shape[0], 5))
    for k in range(poses.shape[0]):
        x, y, yaw = poses[k, 0], poses[k, 1], poses[k, 2]
        out[k, 0] = x + centre * math.cos(yaw)
        out[k, 1] = y + centre * math.sin(yaw)
        out[k, 2], out[k, 3], out[k, 4] = yaw, half_length, half_width
    return out
