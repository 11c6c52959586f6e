"""Collision-free paths for a robot in the floor plane: a grid search in configuration space, then shortcuts.

The robot is the disc that holds its footprint about its origin (``Footprint.radius``), so any pose along the
path, at any heading, is free: the robot may turn in place at every corner. A cell of the grid is free where
the distance to the nearest shape (``geometry.Scene``) is at least the disc's radius plus a safety margin
that absorbs the error of the robots' dead-reckoned poses. Dijkstra's search (scipy) over the 8-connected
free cells, with each step's cost raised near obstacles, gives a path that keeps its distance where it can;
greedy line-of-sight shortcuts, checked exactly on the shapes every 2 cm, turn it into a few straight legs.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from sqkf.errors import ConfigError
from tasks.mujoco.control.geometry import Scene

__all__ = ["GridPlanner", "points_polyline_distance", "polyline_distance", "segment_clear"]

_CHECK_STEP = 0.02  # spacing of the exact clearance checks along a segment [m]
_SHORT_LEG = 0.15  # [m]


def segment_clear(scene: Scene, a, b, clearance: float) -> bool:
    """Whether every point of the segment a–b keeps ``clearance`` [m] from the scene's shapes."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    n = max(2, int(math.ceil(np.linalg.norm(b - a) / _CHECK_STEP)) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    return bool(np.all(scene.clearance(a + t * (b - a)) >= clearance))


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
        src, dst, length = [], [], []
        index = np.arange(n * n).reshape(n, n)
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                if di == dj == 0:
                    continue
                a = index[max(0, -di):n - max(0, di), max(0, -dj):n - max(0, dj)]
                b = index[max(0, di):n - max(0, -di), max(0, dj):n - max(0, -dj)]
                src.append(a.ravel())
                dst.append(b.ravel())
                length.append(np.full(a.size, math.hypot(di, dj) * resolution))
        self._src, self._dst, self._len = np.concatenate(src), np.concatenate(dst), np.concatenate(length)

    def _costs(self, scene: Scene, clearance: float):
        clear = scene.clearance(self.cells)
        free = clear >= clearance
        keep = free[self._src] & free[self._dst]
        extra = self.clearance_weight * np.exp(-(clear[self._dst[keep]] - clearance) / 0.2)
        graph = csr_matrix((self._len[keep] * (1.0 + extra), (self._src[keep], self._dst[keep])),
                           shape=(len(self.cells),) * 2)
        return graph, free

    def _entry(self, scene: Scene, point, free, clearance: float) -> int | None:
        """The nearest free cell that a straight clear segment joins to ``point``."""
        d = np.linalg.norm(self.cells - point, axis=1)
        near = np.flatnonzero(free & (d < 4 * self.resolution))
        for k in near[np.argsort(d[near])]:
            if segment_clear(scene, point, self.cells[k], clearance):
                return int(k)
        return None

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
        graph, free = self._costs(scene, clearance)
        s = self._entry(scene, start, free, self._start_clearance(scene, start, clearance))
        g = self._entry(scene, goal, free, clearance)
        if s is None or g is None:
            return None
        _, pred = dijkstra(graph, indices=s, return_predecessors=True)
        if g != s and pred[g] < 0:
            return None
        cells = [g]
        while cells[-1] != s:
            cells.append(int(pred[cells[-1]]))
        path = np.vstack([start, self.cells[cells[::-1]], goal])
        return self._shortcut(scene, path, clearance)

    def reachable(self, scene: Scene, start, clearance: float) -> tuple[np.ndarray, np.ndarray]:
        """Path costs (n_cells,) from ``start`` to every cell (inf where unreachable) and the predecessor of
        each cell, for choosing a place to wait."""
        graph, free = self._costs(scene, clearance)
        s = self._entry(scene, np.asarray(start, dtype=float)[:2], free, self._start_clearance(scene, start, clearance))
        if s is None:
            return np.full(len(self.cells), np.inf), np.full(len(self.cells), -9999)
        return dijkstra(graph, indices=s, return_predecessors=True)

    def path_to_cell(self, scene: Scene, start, cell: int, pred: np.ndarray, clearance: float) -> np.ndarray:
        """The shortcut path from ``start`` to cell ``cell`` along the predecessors of ``reachable``."""
        cells = [int(cell)]
        while pred[cells[-1]] >= 0:
            cells.append(int(pred[cells[-1]]))
        path = np.vstack([np.asarray(start, dtype=float)[:2], self.cells[cells[::-1]]])
        return self._shortcut(scene, path, clearance)

    @staticmethod
    def _shortcut(scene: Scene, path: np.ndarray, clearance: float) -> np.ndarray:
        out, i = [path[0]], 0
        while i < len(path) - 1:
            j = len(path) - 1
            while j > i + 1 and not segment_clear(scene, path[i], path[j], clearance):
                j -= 1
            out.append(path[j])
            i = j
        # Drop corners that make legs shorter than _SHORT_LEG where the leg that replaces them stays clear
        # (a robot turns in place at every corner, which costs more than the few centimetres). The start may
        # keep less than ``clearance`` (see ``plan``), so a first leg is merged at the start's own.
        k = 1
        while k < len(out) - 1:
            short = min(np.linalg.norm(out[k] - out[k - 1]), np.linalg.norm(out[k + 1] - out[k])) < _SHORT_LEG
            need = clearance if k > 1 else min(clearance, float(scene.clearance(out[0][None])[0]) - 0.005)
            if short and segment_clear(scene, out[k - 1], out[k + 1], need):
                out.pop(k)
            else:
                k += 1
        return np.array(out)
