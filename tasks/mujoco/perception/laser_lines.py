"""Laser geometry and line extraction: a scan's returns as points in the robot frame, split into straight
segments (the box's faces, walls, crates) by split-and-merge.

**Clusters.** Consecutive returns (beam order, right to left) belong to one cluster while they lie within
``jump`` + ``jump_per_meter`` × range of each other; a dropout (a max-range reading) between two returns
does not break a cluster.

**Split.** A cluster is split recursively at the point farthest from the chord of its ends while that
distance exceeds ``split_distance`` (4 cm by default: four times the ``realistic`` preset's 1 cm range
noise). The split point, a corner, is left out of both halves' fits; their extents reach it. Segments
with fewer than ``min_points`` returns are dropped; each kept segment is fitted by total least squares.

**Merge.** Range noise can put one return of a long straight run farther from its chord than
``split_distance``; where the two halves of a split bend by less than 8° and all their returns (the split
point aside) lie within ``split_distance`` of one line, they are merged back into one run.

**Grazing faces.** Along a face seen at a grazing angle the range grows from beam to beam by more than
the jump allows, so the cluster breaks although the face goes on. Where the returns on the next beams
beyond a segment's end lie on its line (within ``split_distance``), the end is no edge: the object may go
on there (``open_ends``), and the extent covers those returns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np
from numba import njit

from tasks.mujoco.sensors.ranging import LASER_FOV, fan_directions
from tasks.mujoco.validation import check_integer, check_number

__all__ = ["LaserModel", "LineConfig", "LineSegment", "extract_segments"]

#: A run that ends with nothing beyond it within this of the laser's range may go on unseen [m].
_OPEN_MARGIN = 0.35
#: Two runs split apart whose lines bend by less than this are one (the split was range noise) [rad].
_MERGE_ANGLE = math.radians(8.0)


class LaserModel(NamedTuple):
    """The laser's geometry in the robot frame (x forward, y left).

    Attributes:
        origin: (2,) the scan centre [m].
        directions: (n_beams, 2) unit beam directions, right (−90°) to left (+90°).
        max_range: Range read when nothing is hit [m].
    """

    origin: np.ndarray
    directions: np.ndarray
    max_range: float

    @classmethod
    def from_site(cls, data: mujoco.MjData, site: int, root_body: int, n_beams: int,
                  max_range: float) -> LaserModel:
        """The laser of a robot whose scan site is ``site`` and whose frame is body ``root_body`` (the mount
        is rigid, so the poses in ``data`` fix it)."""
        root_rot = data.xmat[root_body].reshape(3, 3)
        origin = root_rot.T @ (data.site_xpos[site] - data.xpos[root_body])
        rot = root_rot.T @ data.site_xmat[site].reshape(3, 3)
        dirs = fan_directions(n_beams, LASER_FOV) @ rot.T
        dirs = dirs[:, :2] / np.linalg.norm(dirs[:, :2], axis=1, keepdims=True)
        return cls(origin[:2].copy(), dirs, float(max_range))

    def points(self, ranges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The returns of a scan: points (k, 2) in the robot frame [m] and their beam indices (k,)."""
        ranges = np.ascontiguousarray(ranges, dtype=float)
        if ranges.ndim != 1 or len(ranges) > len(self.directions):
            raise IndexError(f"a scan of shape {ranges.shape} for a laser of {len(self.directions)} beams")
        return _points(ranges, self.max_range * (1.0 - 1e-6), np.ascontiguousarray(self.origin, dtype=float),
                       np.ascontiguousarray(self.directions, dtype=float))


@njit(cache=True)
def _points(ranges, below, origin, directions):
    """``LaserModel.points`` compiled: the beams reading less than ``below`` [m] and origin + range · direction
    of each, element by element as numpy computed them."""
    beams = np.flatnonzero(ranges < below)
    points = np.empty((beams.shape[0], 2))
    for k in range(beams.shape[0]):
        b = beams[k]
        points[k, 0] = origin[0] + ranges[b] * directions[b, 0]
        points[k, 1] = origin[1] + ranges[b] * directions[b, 1]
    return points, beams


@dataclass(frozen=True)
class LineConfig:
    """Line extraction thresholds (see the module docstring).

    Attributes:
        jump: Gap between consecutive returns that starts a new cluster [m].
        jump_per_meter: Extra gap allowed per metre of range [m/m].
        split_distance: Largest distance from a segment's chord [m].
        min_points: Least returns of a segment.
    """

    jump: float = 0.08
    jump_per_meter: float = 0.05
    split_distance: float = 0.04
    min_points: int = 4

    def __post_init__(self) -> None:
        for name in ("jump", "split_distance"):
            check_number(name, getattr(self, name), 0.0, low_open=True, unit=" [m]")
        check_number("jump_per_meter", self.jump_per_meter, 0.0)
        check_integer("min_points", self.min_points, 2)


class LineSegment(NamedTuple):
    """A straight run of laser returns, fitted by total least squares.

    Attributes:
        point: (2,) the returns' centroid, on the line [m].
        normal: (2,) unit normal, pointing to the laser's side.
        tangent: (2,) unit tangent, the normal turned +90°: left to right as the laser sees it.
        extent: (s0, s1) the returns' span along the tangent from ``point`` [m].
        points: (k, 2) the returns [m].
        beams: (k,) their beam indices.
        rms: Root-mean-square distance of the returns from the line [m].
        edges: (at s0, at s1) whether the object ends there: a corner, or the next beam beyond that end
            sees farther, or nothing while the object is well within range).
        open_ends: (at s0, at s1) whether the object may go on unseen there (nothing seen beyond, near the
            range's limit).
    """

    point: np.ndarray
    normal: np.ndarray
    tangent: np.ndarray
    extent: tuple[float, float]
    points: np.ndarray
    beams: np.ndarray
    rms: float
    edges: tuple[bool, bool] = (False, False)
    open_ends: tuple[bool, bool] = (False, False)

    @property
    def length(self) -> float:
        """Span of the returns [m]."""
        return self.extent[1] - self.extent[0]

    def intersect(self, origin: np.ndarray, direction: np.ndarray) -> tuple[float, float]:
        """Where a ray from ``origin`` (2,) along ``direction`` (2,) meets the line: (distance along the ray,
        coordinate s along the tangent from ``point``); (inf, nan) for a ray parallel to or away from it."""
        denom = float(direction @ self.normal)
        if abs(denom) < 1e-9:
            return math.inf, math.nan
        lam = float((self.point - origin) @ self.normal) / denom
        if lam <= 0.0:
            return math.inf, math.nan
        return lam, float((origin + lam * direction - self.point) @ self.tangent)


def _fit(points: np.ndarray, beams: np.ndarray, origin: np.ndarray, first: int = 0, last: int = 0,
         corners: np.ndarray | None = None) -> LineSegment:
    """The line through ``points``; its extent also covers the ``corners`` (k, 2) ending it (split points,
    left out of the fit)."""
    centroid = _mean(points)
    d = points - centroid
    # The principal direction of the 2 x 2 scatter matrix, in closed form.
    sxx, syy, sxy = float(d[:, 0] @ d[:, 0]), float(d[:, 1] @ d[:, 1]), float(d[:, 0] @ d[:, 1])
    theta = 0.5 * math.atan2(2.0 * sxy, sxx - syy)
    normal = np.array([-math.sin(theta), math.cos(theta)])
    if normal @ (origin - centroid) < 0.0:
        normal = -normal
    tangent = np.array([-normal[1], normal[0]])
    s = d @ tangent
    rms = float(np.sqrt(_mean((d @ normal) ** 2)))
    rightmost_high = s[0] >= s[-1]  # the first return (lowest beam) is the rightmost
    if corners is not None and len(corners):
        s = np.concatenate([s, (corners - centroid) @ tangent])
    # The first return (lowest beam, rightmost) has the larger s: tangent runs left to right.
    kinds = (last, first) if rightmost_high else (first, last)
    return LineSegment(centroid, normal, tangent, (float(s.min()), float(s.max())), points, beams, rms,
                       (kinds[0] == 2, kinds[1] == 2), (kinds[0] == 1, kinds[1] == 1))


def _mean(values: np.ndarray) -> np.ndarray:
    """``values.mean(axis=0)``, the same sum divided by the count, without ``numpy.mean``'s call overhead."""
    return np.add.reduce(values, axis=0) / len(values)


def _split(points: np.ndarray, lo: int, hi: int, threshold: float, out: list) -> None:
    """Split points[lo:hi] recursively; append (lo, hi) index ranges of the straight runs to ``out``."""
    if hi - lo < 3:
        out.append((lo, hi))
        return
    a, b = points[lo], points[hi - 1]
    chord = b - a
    norm = math.hypot(chord[0], chord[1])
    rel = points[lo:hi] - a
    if norm < 1e-9:
        dist = np.hypot(rel[:, 0], rel[:, 1])
    else:
        dist = np.abs(rel[:, 0] * chord[1] - rel[:, 1] * chord[0]) / norm
    k = int(np.argmax(dist))
    if dist[k] <= threshold or k in (0, hi - lo - 1):
        out.append((lo, hi))
        return
    _split(points, lo, lo + k, threshold, out)
    out.append((lo + k, lo + k))  # the corner: an edge of both neighbours
    _split(points, lo + k + 1, hi, threshold, out)


def _end_kind(end: int, step: int, points, beams, ranges, n_beams: int, max_range: float, jump) -> int:
    """What lies beyond the return ``end`` that ends a run, looking at the beams beyond it (``step`` −1:
    lower beams, +1: higher): 2 the object ends there (the next beam sees farther, or nothing while the
    object is well within range), 1 the object may go on unseen (nothing seen beyond, near the range's
    limit), 0 neither (a nearer object, the field of view's end, a single dropout)."""
    nxt = end + step
    beam = beams[end] + step
    if beam < 0 or beam >= n_beams:
        return 0
    if 0 <= nxt < len(points) and beams[nxt] == beam:
        return 2 if ranges[nxt] > ranges[end] + jump else 0
    if 0 <= nxt < len(points) and beams[nxt] == beam + step or not 0 <= beam + step < n_beams:
        return 0  # a single dropout, or the field of view's end
    # A receding face leaves the range within a few beams: only well within range is nothing an edge.
    return 2 if ranges[end] < max_range - _OPEN_MARGIN else 1


def extract_segments(points: np.ndarray, beams: np.ndarray, origin: np.ndarray,
                     config: LineConfig = LineConfig(), n_beams: int | None = None,
                     max_range: float = math.inf) -> list[LineSegment]:
    """Straight segments of a scan's returns.

    Args:
        points: (k, 2) returns in the robot frame, in beam order [m].
        beams: (k,) their beam indices.
        origin: (2,) the laser's position in the robot frame [m].
        config: Thresholds.
        n_beams: Beams of the scan (None: no end of a run at the scan's ends is an edge).
        max_range: The laser's range [m] (no end of a run near it is an edge).

    Returns:
        The segments with at least ``config.min_points`` returns, in beam order.
    """
    if len(points) < config.min_points:
        return []
    gaps = np.hypot(*(np.diff(points, axis=0).T))
    ranges = np.hypot(*((points - origin).T))
    breaks = np.nonzero(gaps > config.jump + config.jump_per_meter * ranges[1:])[0] + 1
    bounds = np.concatenate([[0], breaks, [len(points)]])
    runs: list[tuple[int, int]] = []
    for lo, hi in zip(bounds[:-1], bounds[1:]):
        _split(points, int(lo), int(hi), config.split_distance, runs)
    runs = _merge(points, runs, config)
    n = int(beams[-1]) + 1 if n_beams is None else n_beams
    out = []
    for j, (lo, hi) in enumerate(runs):
        if hi - lo < config.min_points:
            continue
        corner_before = j > 0 and runs[j - 1][0] == runs[j - 1][1]
        corner_after = j + 1 < len(runs) and runs[j + 1][0] == runs[j + 1][1]
        corners = points[[k for k, flag in ((lo - 1, corner_before), (hi, corner_after)) if flag]]
        jump = config.jump + config.jump_per_meter * ranges[lo]
        first = 2 if corner_before else _end_kind(lo, -1, points, beams, ranges, n, max_range, jump)
        last = 2 if corner_after else _end_kind(hi - 1, 1, points, beams, ranges, n, max_range, jump)
        seg = _fit(points[lo:hi], beams[lo:hi], origin, first, last, corners)
        # A face seen at a grazing angle recedes faster from beam to beam than the jump allows: where the
        # returns beyond an end go on along the segment's line, the object goes on there (no edge).
        more = []
        if first == 2 and not corner_before:
            more += _along(seg, points, beams, lo, -1, config.split_distance)
        if last == 2 and not corner_after:
            more += _along(seg, points, beams, hi - 1, 1, config.split_distance)
        if more:
            first = 1 if first == 2 and not corner_before and any(k < lo for k in more) else first
            last = 1 if last == 2 and not corner_after and any(k >= hi for k in more) else last
            seg = _fit(points[lo:hi], beams[lo:hi], origin, first, last, np.vstack([corners, points[more]]))
        out.append(seg)
    return out


def _line_angle_and_residual(points: np.ndarray) -> tuple[float, float]:
    """The direction [rad, mod π] of the total-least-squares line through ``points`` and their largest
    distance from it [m]."""
    d = points - _mean(points)
    sxx, syy, sxy = float(d[:, 0] @ d[:, 0]), float(d[:, 1] @ d[:, 1]), float(d[:, 0] @ d[:, 1])
    theta = 0.5 * math.atan2(2.0 * sxy, sxx - syy)
    normal = np.array([-math.sin(theta), math.cos(theta)])
    return theta, float(np.maximum.reduce(np.abs(d @ normal)))


def _merge(points: np.ndarray, runs: list, config: LineConfig) -> list:
    """Merge the neighbours of a split point back into one run where the split was noise: both sides have
    ``min_points`` returns, their lines differ by less than ``_MERGE_ANGLE``, and every return of both
    (the split point aside: the noisy return itself) lies within ``split_distance`` of one line."""
    runs = list(runs)
    j = 0
    while j + 2 < len(runs):
        (a0, a1), (c0, c1), (b0, b1) = runs[j], runs[j + 1], runs[j + 2]
        if not (c0 == c1 == a1 and b0 == c0 + 1 and a1 - a0 >= config.min_points and b1 - b0 >= config.min_points):
            j += 1
            continue
        ta, _ = _line_angle_and_residual(points[a0:a1])
        tb, _ = _line_angle_and_residual(points[b0:b1])
        _, worst = _line_angle_and_residual(np.vstack([points[a0:a1], points[b0:b1]]))  # the split point aside
        bend = abs((ta - tb + math.pi / 2) % math.pi - math.pi / 2)
        if bend < _MERGE_ANGLE and worst <= config.split_distance:
            runs[j:j + 3] = [(a0, b1)]
        else:
            j += 1
    return runs


def _along(seg: LineSegment, points: np.ndarray, beams: np.ndarray, end: int, step: int,
           tolerance: float) -> list[int]:
    """Indices of the returns beyond ``end`` (``step`` −1: lower beams, +1: higher), on consecutive beams,
    that lie within ``tolerance`` of the segment's line."""
    out = []
    k = end + step
    while 0 <= k < len(points) and beams[k] == beams[k - step] + step:
        if abs(float((points[k] - seg.point) @ seg.normal)) > tolerance:
            break
        out.append(k)
        k += step
    return out
