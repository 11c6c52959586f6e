"""Collision-free paths for a robot in the floor plane: a grid search in configuration space, then shortcuts.

The robot is the disc that holds its footprint about its origin (``Footprint.radius``), so any pose along the
path, at any heading, is free: the robot may turn in place at every corner. A cell of the grid is free where
the distance to the nearest shape (``geometry.Scene``) is at least the disc's radius plus a safety margin
that absorbs the error of the robots' dead-reckoned poses. A shortest-path search over the 8-connected
free cells (``grid_search``: A* to the goal, compiled, on the implicit grid), with each step's cost raised
near obstacles, gives a path that keeps its distance where it can; greedy line-of-sight shortcuts, checked
exactly on the shapes every 2 cm (``geometry_kernels.segment_clear``), turn it into a few straight legs.

The search gives the paths that scipy's Dijkstra search over the same costs gave (the numpy/scipy planner is
kept as the tests' reference, ``tests/tasks/mujoco/control/reference_planning.py``): step costs are the same
sums in the same order, so paths can differ only where two cost exactly the same.
"""

from __future__ import annotations

import math

import numpy as np

from sqkf.errors import ConfigError
from tasks.mujoco.control import geometry_kernels
from tasks.mujoco.control.geometry import Scene
from tasks.mujoco.control.grid_search import NO_PREDECESSOR, entry, search, shortcut

__all__ = ["GridPlanner", "points_polyline_distance", "polyline_distance", "polyline_within", "segment_clear"]

_CHECK_STEP = 0.02  # spacing of the exact clearance checks along a segment [m]
_SHORT_LEG = 0.15  # [m]


_FRACTIONS: dict[int, np.ndarray] = {}


def _fractions(n: int) -> np.ndarray:
    """``np.linspace(0, 1, n)``, kept (segments of the same length share it)."""
    t = _FRACTIONS.get(n)
    if t is None:
        t = _FRACTIONS[n] = np.linspace(0.0, 1.0, n)
    return t


def segment_clear(scene: Scene, a, b, clearance: float) -> bool:
    """Whether every point of the segment a–b keeps ``clearance`` [m] from the scene's shapes (checked at
    ``_CHECK_STEP`` spacing, ends included)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    n = max(2, int(math.ceil(np.linalg.norm(b - a) / _CHECK_STEP)) + 1)
    return bool(geometry_kernels.segment_clear(float(a[0]), float(a[1]), float(b[0]), float(b[1]), _fractions(n),
                                               float(clearance), scene.arena_half, scene.discs, scene.rectangles))


def _segment_distance(p, q, r, s) -> float:
    """Least distance between the segments p–q and r–s in the plane [m]."""
    def point_segment(x, a, b):
        ab = b - a
        t = 0.0 if not ab.any() else float(np.clip((x - a) @ ab / (ab @ ab), 0.0, 1.0))
        return float(np.linalg.norm(x - (a + t * ab)))

    d1, d2 = q - p, s - r
    cross = d1[0] * d2[1] - d1[1] * d2[0]
    if abs(cross) > 1e-12:  # proper crossing?
        t = ((r - p)[0] * d2[1] - (r - p)[1] * d2[0]) / cross
        u = ((r - p)[0] * d1[1] - (r - p)[1] * d1[0]) / cross
        if 0.0 <= t <= 1.0 and 0.0 <= u <= 1.0:
            return 0.0
    return min(point_segment(p, r, s), point_segment(q, r, s), point_segment(r, p, q), point_segment(s, p, q))


def polyline_distance(a, b) -> float:
    """Least distance between two polylines (k, 2) and (m, 2) [m] (a single point is a polyline too)."""
    a, b = np.asarray(a, dtype=float).reshape(-1, 2), np.asarray(b, dtype=float).reshape(-1, 2)
    a = a if len(a) > 1 else np.repeat(a, 2, axis=0)
    b = b if len(b) > 1 else np.repeat(b, 2, axis=0)
    return min(_segment_distance(a[i], a[i + 1], b[j], b[j + 1])
               for i in range(len(a) - 1) for j in range(len(b) - 1))


def polyline_within(a, b, limit: float) -> bool:
    """Whether ``polyline_distance(a, b) < limit`` [m], from the same pair distances: a pair of segments whose
    bounding boxes lie ``limit`` (and 1e-9 m for the rounding) or more apart cannot come closer than
    ``limit`` and is not measured, and the first pair closer than ``limit`` answers. The approach asks this
    of every waiting robot's route against every mover's at every admission, so most pairs lie far apart."""
    a, b = np.asarray(a, dtype=float).reshape(-1, 2), np.asarray(b, dtype=float).reshape(-1, 2)
    a = a if len(a) > 1 else np.repeat(a, 2, axis=0)
    b = b if len(b) > 1 else np.repeat(b, 2, axis=0)
    reach = float(limit) + 1e-9
    boxes_a, boxes_b = _segment_boxes(a), _segment_boxes(b)
    for i, (ax0, ax1, ay0, ay1) in enumerate(boxes_a):
        for j, (bx0, bx1, by0, by1) in enumerate(boxes_b):
            if math.hypot(max(bx0 - ax1, ax0 - bx1, 0.0), max(by0 - ay1, ay0 - by1, 0.0)) >= reach:
                continue
            if _segment_distance(a[i], a[i + 1], b[j], b[j + 1]) < limit:
                return True
    return False


def _segment_boxes(line: np.ndarray) -> list[tuple[float, float, float, float]]:
    """The bounding box (x_min, x_max, y_min, y_max) [m] of each segment of a polyline (k, 2)."""
    xs, ys = line[:, 0].tolist(), line[:, 1].tolist()
    return [(min(xs[k], xs[k + 1]), max(xs[k], xs[k + 1]), min(ys[k], ys[k + 1]), max(ys[k], ys[k + 1]))
            for k in range(len(xs) - 1)]


def points_polyline_distance(points, polyline) -> np.ndarray:
    """Distance (k,) from each point (k, 2) to a polyline (m, 2) [m]."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    line = np.asarray(polyline, dtype=float).reshape(-1, 2)
    if len(line) == 1:
        return np.linalg.norm(p - line[0], axis=1)
    a, b = line[:-1], line[1:]  # (m-1, 2)
    ab = b - a
    denom = np.maximum((ab * ab).sum(axis=1), 1e-18)
    t = np.clip(((p[:, None, :] - a[None]) * ab[None]).sum(axis=2) / denom, 0.0, 1.0)  # (k, m-1)
    closest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(p[:, None, :] - closest, axis=2).min(axis=1)


class GridPlanner:
    """Shortest paths with clearance over a square grid covering the arena.

    The search is compiled (``grid_search``): A* to a goal, Dijkstra's search for ``reachable``, on the
    implicit grid, with each cell's clearance computed when first needed and kept for the next searches of
    the same scene (``Scene.key``), so that the planner's many calls within one decision step share it.

    Args:
        arena_half: Half the arena's side [m].
        resolution: Cell size [m].
        clearance_weight: Extra cost per metre near obstacles: a step costs length · (1 + w · exp(−c / 0.2 m))
            with c the clearance beyond the required one [-].
    """

    def __init__(self, arena_half: float, resolution: float = 0.05, clearance_weight: float = 2.0):
        if not (math.isfinite(resolution) and 0.0 < resolution <= arena_half):
            raise ConfigError(f"planner resolution must lie in (0, arena_half = {arena_half}] m, got {resolution!r}")
        self.arena_half = float(arena_half)
        self.resolution = float(resolution)
        self.clearance_weight = float(clearance_weight)
        n = int(math.ceil(2 * arena_half / resolution))
        self._n = n
        axis = -arena_half + (np.arange(n) + 0.5) * resolution
        gx, gy = np.meshgrid(axis, axis, indexing="ij")
        self.cells = np.column_stack([gx.ravel(), gy.ravel()])  # (n², 2) cell centres [m]
        self._lengths = np.array([math.hypot(di, dj) * resolution
                                  for di in (-1, 0, 1) for dj in (-1, 0, 1) if (di, dj) != (0, 0)])
        self._memo_key: tuple | None = None
        self._memo = np.full(n * n, np.nan)
        self._entries: dict = {}
        self._components: dict = {}

    def _clearances(self, scene: Scene) -> np.ndarray:
        """The memo of cell clearances for ``scene`` (NaN where not computed yet), shared while it is the same."""
        key = scene.key
        if key != self._memo_key:
            self._memo_key = key
            self._memo = np.full(self._n * self._n, np.nan)
            self._entries.clear()
            self._components.clear()
        return self._memo

    def _search(self, scene: Scene, clearance: float, start: int, goal: int):
        return search(self._n, self.cells, self._clearances(scene), scene.arena_half, scene.discs, scene.rectangles,
                      float(clearance), self.clearance_weight, self._lengths, int(start), int(goal), self.resolution)

    def _entry(self, scene: Scene, point, clearance: float, free_clearance: float) -> int | None:
        """The nearest cell whose clearance is at least ``free_clearance`` and that a straight segment keeping
        ``clearance`` joins to ``point``, within 4 cells (``grid_search.entry``); kept for the scene, since the
        approach asks for the same start at several goals and margins."""
        point = np.asarray(point, dtype=float)
        memo = self._clearances(scene)  # clears the kept entries when the scene changed
        key = (float(point[0]), float(point[1]), float(clearance), float(free_clearance))
        if key not in self._entries:
            k = entry(self._n, self.cells, memo, scene.arena_half, scene.discs, scene.rectangles, self.resolution,
                      key[0], key[1], key[2], key[3], _CHECK_STEP)
            self._entries[key] = None if k < 0 else int(k)
        return self._entries[key]

    def _start_clearance(self, scene: Scene, start, clearance: float) -> float:
        """The clearance the first few centimetres from ``start`` must keep: ``clearance``, or a little less
        than the start's own where the robot starts closer to something (it then moves away)."""
        own = float(scene.clearance(np.asarray(start, dtype=float)[None, :2])[0])
        return min(clearance, own - 0.005)

    def plan(self, scene: Scene, start, goal, clearance: float) -> np.ndarray | None:
        """A path from ``start`` to ``goal`` (points (x, y) [m]) whose every point keeps ``clearance`` [m]
        from the shapes, as its corners (k, 2) from start to goal; None if there is none. A start closer
        than ``clearance`` to a shape is left along a segment that keeps the start's own clearance."""
        start, goal = np.asarray(start, dtype=float)[:2], np.asarray(goal, dtype=float)[:2]
        if segment_clear(scene, start, goal, clearance):
            return np.array([start, goal])
        s = self._entry(scene, start, self._start_clearance(scene, start, clearance), clearance)
        g = None if s is None else self._entry(scene, goal, clearance, clearance)
        if s is None or g is None:
            return None
        # A search that found no path settled every cell the start reaches: that set answers the next goals
        # from the same start at the same clearance in this scene (the approach tries several).
        component = self._components.get((float(clearance), s))
        if component is not None and not component[g]:
            return None
        dist, pred = self._search(scene, clearance, s, g)
        if g != s and pred[g] < 0:
            self._components[float(clearance), s] = np.isfinite(dist)
            return None
        cells = [g]
        while cells[-1] != s:
            cells.append(int(pred[cells[-1]]))
        path = np.vstack([start, self.cells[cells[::-1]], goal])
        return self._shortcut(scene, path, clearance)

    def reachable(self, scene: Scene, start, clearance: float) -> tuple[np.ndarray, np.ndarray]:
        """Path costs (n_cells,) from ``start`` to every cell (inf where unreachable) and the predecessor of
        each cell, for choosing a place to wait."""
        s = self._entry(scene, np.asarray(start, dtype=float)[:2], self._start_clearance(scene, start, clearance),
                        clearance)
        if s is None:
            return np.full(len(self.cells), np.inf), np.full(len(self.cells), NO_PREDECESSOR)
        return self._search(scene, clearance, s, -1)

    def path_to_cell(self, scene: Scene, start, cell: int, pred: np.ndarray, clearance: float) -> np.ndarray:
        """The shortcut path from ``start`` to cell ``cell`` along the predecessors of ``reachable``."""
        cells = [int(cell)]
        while pred[cells[-1]] >= 0:
            cells.append(int(pred[cells[-1]]))
        path = np.vstack([np.asarray(start, dtype=float)[:2], self.cells[cells[::-1]]])
        return self._shortcut(scene, path, clearance)

    @staticmethod
    def _shortcut(scene: Scene, path: np.ndarray, clearance: float) -> np.ndarray:
        """Greedy line-of-sight shortcuts of ``path``, then corners that make legs shorter than ``_SHORT_LEG``
        dropped where the leg that replaces them stays clear (a robot turns in place at every corner, which
        costs more than the few centimetres). The start may keep less than ``clearance`` (see ``plan``), so a
        first leg is merged at the start's own (``grid_search.shortcut``)."""
        path = np.ascontiguousarray(path, dtype=float)
        own = min(clearance, float(scene.clearance(path[0][None])[0]) - 0.005)
        return shortcut(path, float(clearance), own, _CHECK_STEP, _SHORT_LEG, scene.arena_half, scene.discs,
                        scene.rectangles)
