"""The approach geometry and grid planner as first written in numpy and scipy, kept as the reference that the
compiled kernels (``geometry_kernels``, ``grid_search``) are tested against: one shape at a time in numpy,
the grid as a scipy sparse graph rebuilt at every call, and scipy's Dijkstra search over it."""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra


def _corners(rect) -> np.ndarray:
    cx, cy, yaw, hx, hy = rect
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    return local @ np.array([[c, s], [-s, c]]) + (cx, cy)


def _point_rect_distance(points, rect) -> np.ndarray:
    """Distance (k,) from points (k, 2) to a rectangle; 0 inside."""
    cx, cy, yaw, hx, hy = rect
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = points[:, 0] - cx, points[:, 1] - cy
    qx, qy = np.abs(c * dx + s * dy) - hx, np.abs(-s * dx + c * dy) - hy
    return np.hypot(np.maximum(qx, 0.0), np.maximum(qy, 0.0))


def rectangles_overlap(a, b) -> bool:
    """Whether two oriented rectangles overlap (separating axis test)."""
    ca, cb = _corners(a), _corners(b)
    for yaw in (a[2], a[2] + math.pi / 2, b[2], b[2] + math.pi / 2):
        axis = np.array([math.cos(yaw), math.sin(yaw)])
        pa, pb = ca @ axis, cb @ axis
        if pa.max() < pb.min() or pb.max() < pa.min():
            return False
    return True


def rectangle_distance(a, b) -> float:
    """Least distance between two oriented rectangles [m]; 0 where they overlap."""
    if rectangles_overlap(a, b):
        return 0.0
    return float(min(_point_rect_distance(_corners(a), b).min(), _point_rect_distance(_corners(b), a).min()))


class ReferenceScene:
    """The shapes a robot avoids, as it knows them.

    Args:
        arena_half: Half the arena's side: walls at x, y = ±arena_half [m].
        discs: (k, 3) discs (x, y, radius) [m].
        rectangles: (k, 5) oriented rectangles (cx, cy, yaw, half_length, half_width) [m, rad].
    """

    def __init__(self, arena_half: float, discs=(), rectangles=()):
        self.arena_half = float(arena_half)
        self.discs = np.asarray(discs, dtype=float).reshape(-1, 3)
        self.rectangles = np.asarray(rectangles, dtype=float).reshape(-1, 5)

    def clearance(self, points) -> np.ndarray:
        """Distance (k,) from each point (k, 2) to the nearest shape or wall [m] (≤ 0 inside one)."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        out = self.arena_half - np.abs(p).max(axis=1)
        for x, y, r in self.discs:
            out = np.minimum(out, np.hypot(p[:, 0] - x, p[:, 1] - y) - r)
        for rect in self.rectangles:
            out = np.minimum(out, _point_rect_distance(p, rect))
        return out

    def rectangle_clearance(self, rect) -> float:
        """Least distance from an oriented rectangle to every shape and wall [m] (0 on overlap)."""
        corners = _corners(rect)
        best = float(self.arena_half - np.abs(corners).max())
        for x, y, r in self.discs:
            best = min(best, float(_point_rect_distance(np.array([[x, y]]), rect)[0]) - r)
        for other in self.rectangles:
            best = min(best, rectangle_distance(rect, other))
        return best


_CHECK_STEP = 0.02  # spacing of the exact clearance checks along a segment [m]
_SHORT_LEG = 0.15  # [m]


def segment_clear(scene, a, b, clearance: float) -> bool:
    """Whether every point of the segment a–b keeps ``clearance`` [m] from the scene's shapes."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    n = max(2, int(math.ceil(np.linalg.norm(b - a) / _CHECK_STEP)) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    return bool(np.all(scene.clearance(a + t * (b - a)) >= clearance))


class ReferencePlanner:
    """Shortest paths with clearance over a square grid covering the arena.

    Args:
        arena_half: Half the arena's side [m].
        resolution: Cell size [m].
        clearance_weight: Extra cost per metre near obstacles: a step costs length · (1 + w · exp(−c / 0.2 m))
            with c the clearance beyond the required one [-].
    """

    def __init__(self, arena_half: float, resolution: float = 0.05, clearance_weight: float = 2.0):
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

    def _costs(self, scene, clearance: float):
        clear = scene.clearance(self.cells)
        free = clear >= clearance
        keep = free[self._src] & free[self._dst]
        extra = self.clearance_weight * np.exp(-(clear[self._dst[keep]] - clearance) / 0.2)
        graph = csr_matrix((self._len[keep] * (1.0 + extra), (self._src[keep], self._dst[keep])),
                           shape=(len(self.cells),) * 2)
        return graph, free

    def _entry(self, scene, point, free, clearance: float) -> int | None:
        """The nearest free cell that a straight clear segment joins to ``point``."""
        d = np.linalg.norm(self.cells - point, axis=1)
        near = np.flatnonzero(free & (d < 4 * self.resolution))
        for k in near[np.argsort(d[near])]:
            if segment_clear(scene, point, self.cells[k], clearance):
                return int(k)
        return None

    def _start_clearance(self, scene, start, clearance: float) -> float:
        """The clearance the first few centimetres from ``start`` must keep: ``clearance``, or a little less
        than the start's own where the robot starts closer to something (it then moves away)."""
        own = float(scene.clearance(np.asarray(start, dtype=float)[None, :2])[0])
        return min(clearance, own - 0.005)

    def plan(self, scene, start, goal, clearance: float) -> np.ndarray | None:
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

    def reachable(self, scene, start, clearance: float) -> tuple[np.ndarray, np.ndarray]:
        """Path costs (n_cells,) from ``start`` to every cell (inf where unreachable) and the predecessor of
        each cell, for choosing a place to wait."""
        graph, free = self._costs(scene, clearance)
        s = self._entry(scene, np.asarray(start, dtype=float)[:2], free, self._start_clearance(scene, start, clearance))
        if s is None:
            return np.full(len(self.cells), np.inf), np.full(len(self.cells), -9999)
        return dijkstra(graph, indices=s, return_predecessors=True)

    def path_to_cell(self, scene, start, cell: int, pred: np.ndarray, clearance: float) -> np.ndarray:
        """The shortcut path from ``start`` to cell ``cell`` along the predecessors of ``reachable``."""
        cells = [int(cell)]
        while pred[cells[-1]] >= 0:
            cells.append(int(pred[cells[-1]]))
        path = np.vstack([np.asarray(start, dtype=float)[:2], self.cells[cells[::-1]]])
        return self._shortcut(scene, path, clearance)

    @staticmethod
    def _shortcut(scene, path: np.ndarray, clearance: float) -> np.ndarray:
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
