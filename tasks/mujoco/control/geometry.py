"""Planar geometry of the approach: robot footprints, the shapes robots must avoid, and distances to them.

Everything lies in the floor plane of the world frame. A pose is (x [m], y [m], yaw [rad]). The shapes a
robot avoids are discs (bins, and crates by their circumscribed circle), oriented rectangles (the box, the
peers' footprints) and the arena's walls. Distances are signed only in that they are ≤ 0 on contact.
The arithmetic is compiled (``geometry_kernels``); the docstrings below give the formulas it follows.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from tasks.mujoco.control import geometry_kernels as _kernels

__all__ = ["Footprint", "Scene", "footprint_of", "rectangle", "rectangles", "rectangles_overlap",
           "rectangle_distance"]

_NO_DISCS = np.zeros((0, 3))


class Footprint(NamedTuple):
    """A robot's outline in its own frame: the rectangle x in [rear, front], y in [-half_width, half_width].

    Attributes:
        rear: Rearmost point, robot frame x [m] (negative).
        front: Foremost point (the bumper), robot frame x [m].
        half_width: Half the widest extent across [m].
    """

    rear: float
    front: float
    half_width: float

    @property
    def radius(self) -> float:
        """Radius of the smallest disc about the robot's origin that holds the footprint [m]: what the robot
        sweeps when it turns in place."""
        return math.hypot(max(-self.rear, self.front), self.half_width)

    @property
    def centre(self) -> float:
        """Robot frame x of the rectangle's centre [m]."""
        return 0.5 * (self.front + self.rear)

    @property
    def half_length(self) -> float:
        return 0.5 * (self.front - self.rear)


def footprint_of(physics, robot) -> Footprint:
    """The footprint of ``robot`` (an entity of the task) from its collision geoms' bounding boxes, measured
    in the robot's own frame at its current pose."""
    m, d = physics.model.ptr, physics.data.ptr
    ids = np.atleast_1d(physics.bind(robot.mjcf_model.find_all("geom")).element_id)
    x, y, yaw = robot.true_pose(physics)  # the robot's own frame, for its static shape only
    rot = np.array([[math.cos(yaw), math.sin(yaw)], [-math.sin(yaw), math.cos(yaw)]])
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    points = []
    for g in ids:
        if m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0:
            continue
        centre, half = m.geom_aabb[g, :3], m.geom_aabb[g, 3:]
        world = d.geom_xpos[g] + (centre + corners * half) @ d.geom_xmat[g].reshape(3, 3).T
        points.append((world[:, :2] - (x, y)) @ rot.T)
    p = np.concatenate(points)
    return Footprint(float(p[:, 0].min()), float(p[:, 0].max()), float(np.abs(p[:, 1]).max()))


def rectangle(pose, footprint: Footprint, inflate: float = 0.0) -> np.ndarray:
    """The oriented rectangle (cx, cy, yaw, half_length, half_width) of a footprint at ``pose``, grown by
    ``inflate`` [m] on every side."""
    x, y, yaw = (float(v) for v in pose)
    c = footprint.centre
    return np.array([x + c * math.cos(yaw), y + c * math.sin(yaw), yaw,
                     footprint.half_length + inflate, footprint.half_width + inflate])


def rectangles(poses, footprint: Footprint, inflate: float = 0.0) -> np.ndarray:
    """``rectangle`` at each pose (k, 3), as one (k, 5) array: for checking a swept footprint in one call
    (``Scene.rectangles_clearance``)."""
    p = np.ascontiguousarray(poses, dtype=float).reshape(-1, 3)
    return _kernels.footprint_rectangles(p, footprint.centre, footprint.half_length + inflate,
                                         footprint.half_width + inflate)


def _rect_array(rect) -> np.ndarray:
    return np.ascontiguousarray(rect, dtype=float).reshape(5)


def _corners(rect) -> np.ndarray:
    """(4, 2) corners of an oriented rectangle: local (±half_length, ±half_width) rotated by yaw, shifted."""
    return _kernels._corners(_rect_array(rect))


def _point_rect_distance(points, rect) -> np.ndarray:
    """Distance (k,) from points (k, 2) to a rectangle; 0 inside: with (dx, dy) the offset from its centre,
    qx = |c dx + s dy| − half_length, qy = |−s dx + c dy| − half_width, the distance is hypot(qx⁺, qy⁺)."""
    p = np.ascontiguousarray(points, dtype=float).reshape(-1, 2)
    return _kernels.points_clearance(p, np.inf, _NO_DISCS, _rect_array(rect)[None])


def rectangles_overlap(a, b) -> bool:
    """Whether two oriented rectangles overlap (separating axis test on both rectangles' axes)."""
    return bool(_kernels.rectangles_overlap(_rect_array(a), _rect_array(b)))


def rectangle_distance(a, b) -> float:
    """Least distance between two oriented rectangles [m]; 0 where they overlap, else the least distance of a
    corner of either to the other."""
    return float(_kernels.rectangle_distance(_rect_array(a), _rect_array(b)))


class Scene:
    """The shapes a robot avoids, as it knows them.

    Args:
        arena_half: Half the arena's side: walls at x, y = ±arena_half [m].
        discs: (k, 3) discs (x, y, radius) [m].
        rectangles: (k, 5) oriented rectangles (cx, cy, yaw, half_length, half_width) [m, rad].
    """

    def __init__(self, arena_half: float, discs=(), rectangles=()):
        self.arena_half = float(arena_half)
        self.discs = np.ascontiguousarray(np.asarray(discs, dtype=float).reshape(-1, 3))
        self.rectangles = np.ascontiguousarray(np.asarray(rectangles, dtype=float).reshape(-1, 5))

    @property
    def key(self) -> tuple:
        """The scene's content, hashable: equal keys, equal distances (the planner caches by it)."""
        return self.arena_half, self.discs.tobytes(), self.rectangles.tobytes()

    def clearance(self, points) -> np.ndarray:
        """Distance (k,) from each point (k, 2) to the nearest shape or wall [m] (≤ 0 inside one): the least of
        arena_half − max(|x|, |y|), each disc's hypot(x − xd, y − yd) − radius and each rectangle's distance."""
        p = np.ascontiguousarray(points, dtype=float).reshape(-1, 2)
        return _kernels.points_clearance(p, self.arena_half, self.discs, self.rectangles)

    def rectangle_clearance(self, rect) -> float:
        """Least distance from an oriented rectangle to every shape and wall [m] (0 on overlap)."""
        return float(_kernels.rectangle_clearance(_rect_array(rect), self.arena_half, self.discs, self.rectangles))

    def rectangles_clearance(self, rects) -> np.ndarray:
        """``rectangle_clearance`` of each oriented rectangle (k, 5), in one call [m]."""
        q = np.ascontiguousarray(rects, dtype=float).reshape(-1, 5)
        return _kernels.rectangles_clearance(q, self.arena_half, self.discs, self.rectangles)
