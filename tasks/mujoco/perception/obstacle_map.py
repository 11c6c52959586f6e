"""Laser obstacles: the laser returns that neither the box, a peer nor a wall explains, kept on a grid and
clustered into discs.

Each scan's returns are put into the world frame from the scanning robot's pose estimate. A return is
explained by

- the box when it lies within ``box_margin`` of the estimated box's rectangle,
- a peer when it lies within ``peer_margin`` of the peer's footprint disc (at the peer's shared pose),
- a wall when it lies within ``wall_margin`` of the arena's walls (obstacles keep the task's
  ``wall_clearance``, 0.3 m, from them, so the margin can absorb the robots' localization error);

**Drift along an unfixed box axis.** A robot's returns are put into the box's frame by its alignment
onto the team's box estimate (``laser_box.alignment``), and that alignment fixes only the box axes along
which the robot's face lines lie: a robot that sees one face (docked, pushing) knows its distance from
that face, not where along the face it stands, and its wheels slip along the face while it pushes (over
20 randomized rounds the returns of the box that such robots left unexplained lay 0.3-0.8 m off along
the unfixed axis). So each robot's returns come with a ``slack`` (2,) per box axis: zero along an axis
its last alignment fixed, ``drift_margin`` along one it did not, and ``drift_margin`` along both once
the robot has driven ``stale_travel`` since that alignment. The box's rectangle and each peer's disc
explain the robot's returns that far farther along those axes (a peer's slack is the larger of its own
and the scanning robot's); a robot never aligned keeps no slack (its pose is not tied to the box at all).

the rest are kept on a ``cell`` grid, each cell with the place of the robot that saw it last. The kept cells
are clustered (cells within ``link`` join); a cluster of fewer than ``min_cells`` cells is dropped as noise.
A kept cell goes again when a later beam passes through it (``clear_free``: what stood there has moved,
like a pushed box or a peer, or was a return misplaced by a pose error) or when the box now covers it.

**Known shapes.** The laser sees an obstacle's near side only, so a cluster's centroid lies in front of
the obstacle's centre. Each cluster is fitted with the obstacle kinds' footprint circles
(``tasks.layout.footprint_radius``: a bin's 0.25 m, a crate's circumscribed 0.32 m), smallest first: the
cells' smallest enclosing circle spans the chord of the footprint that the laser saw, so the footprint's
centre lies behind that circle's centre (away from where the cells were seen from) by what the kind's
radius leaves; a bin must also put the cells on its circle. The disc is then the kind's footprint circle,
as the privileged state gives the obstacle. A cluster at most ``SMEAR`` wider than the largest kind is
one obstacle whose returns the robots' pose errors spread: it gets the largest kind's footprint at the
centre of its enclosing circle. A larger cluster (a smear of returns) keeps its covering disc around its
centroid, at least the smallest kind's radius.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from models.specs import OBSTACLES
from tasks.layout import OBSTACLE_KINDS, footprint_radius
from tasks.mujoco.perception.laser_lines import LaserModel
from tasks.mujoco.validation import check_integer, check_number

__all__ = ["KIND_RADII", "LONGEST_OBSTACLE", "MapConfig", "ObstacleMap", "cluster_discs", "drift_slack", "fixed_axes",
           "points_to_world", "world_hits"]

#: The smallest obstacle kind's footprint radius [m].
MIN_RADIUS = float(OBSTACLES.bin_radius)
#: The obstacle kinds' footprint radii, smallest first [m].
KIND_RADII = tuple(sorted({footprint_radius(k) for k in OBSTACLE_KINDS}))
#: A cluster up to this much wider than the largest kind is one obstacle spread by pose errors [m].
SMEAR = 0.25
#: A straight run of laser returns longer than this is no obstacle (a crate's longest side is 0.5 m, its
#: diagonal 0.64 m) but a wall or a box face [m].
LONGEST_OBSTACLE = 2.0 * max(KIND_RADII) + 0.1


@dataclass(frozen=True)
class MapConfig:
    """Settings of the obstacle map (see the module docstring).

    Attributes:
        cell: Grid of kept returns [m].
        link: Cells closer than this belong to one obstacle [m].
        min_cells: Least cells of an obstacle.
        box_margin: Returns this close to the box's rectangle are the box [m].
        peer_margin: Returns this close to a peer's footprint disc are the peer [m].
        wall_margin: Returns this close to a wall are the wall [m].
        free_margin: A kept cell is cleared by a beam that returned from this far beyond it [m].
        drift_margin: A robot's returns are explained by the box and its peers this much farther along a
            box axis that the robot's last alignment onto the box did not fix [m].
        stale_travel: A robot that has driven this far since its last alignment counts as unaligned along
            both box axes [m].
    """

    cell: float = 0.05
    link: float = 0.15
    min_cells: int = 3
    box_margin: float = 0.2
    peer_margin: float = 0.15
    wall_margin: float = 0.25
    free_margin: float = 0.1
    drift_margin: float = 0.6
    stale_travel: float = 1.0

    def __post_init__(self) -> None:
        for name in ("cell", "link", "stale_travel"):
            check_number(name, getattr(self, name), 0.0, low_open=True, unit=" [m]")
        for name in ("box_margin", "peer_margin", "wall_margin", "free_margin", "drift_margin"):
            check_number(name, getattr(self, name), 0.0, unit=" [m]")
        check_integer("min_cells", self.min_cells, 1)


@njit(cache=True)
def _explained(points, bx, by, c, s, reach_long, reach_short, wall, peers, limits, swept):
    """``ObstacleMap.explained`` compiled, each expression as the numpy form wrote it, element by element:
    the box's rectangle (``reach_long``, ``reach_short``: its half sides plus margin and slack [m]), the walls
    (``wall``: the arena's half side less the margin [m]), each peer (m, 2) within ``limits`` (m,) [m],
    swept by its slack (m, 2) [m] along the box's axes (c, s: the box yaw's cosine and sine) where nonzero."""
    out = np.empty(points.shape[0], dtype=np.bool_)
    for k in range(points.shape[0]):
        x, y = points[k, 0], points[k, 1]
        dx, dy = x - bx, y - by
        hit = (abs(c * dx + s * dy) <= reach_long) and (abs(c * dy - s * dx) <= reach_short)
        ax, ay = abs(x), abs(y)
        hit = hit or (ax == ax and ay == ay and max(ax, ay) >= wall)  # np.maximum: NaN if either is
        for m in range(peers.shape[0]):
            if hit:
                break
            u, v = x - peers[m, 0], y - peers[m, 1]
            if swept[m, 0] == 0.0 and swept[m, 1] == 0.0:
                hit = math.hypot(u, v) <= limits[m]
            else:
                along = abs(c * u + s * v) - swept[m, 0]
                across = abs(c * v - s * u) - swept[m, 1]
                along = along if along > 0.0 or along != along else 0.0  # np.maximum(·, 0): NaN stays
                across = across if across > 0.0 or across != across else 0.0
                hit = math.hypot(along, across) <= limits[m]
        out[k] = hit
    return out


def fixed_axes(box_yaw: float, directions) -> tuple[bool, bool]:
    """Which of the box's axes (long, short) a robot's alignment fixes: those along which one of its
    measurements' unit directions (world frame; face normals, or a whole face's tangent) lies (within
    45°). The box is at yaw ``box_yaw`` [rad]."""
    c, s = math.cos(box_yaw), math.sin(box_yaw)
    long = short = False
    for d in directions:
        along = abs(c * float(d[0]) + s * float(d[1]))
        long |= along >= math.sqrt(0.5)
        short |= along < math.sqrt(0.5)
    return long, short


def drift_slack(fixed: tuple[bool, bool] | None, travel: float, config: MapConfig = MapConfig()) -> np.ndarray:
    """A robot's slack (2,) along the box's long and short axes [m] (module docstring): ``fixed``, the axes
    its last alignment fixed (None: never aligned, no slack), ``travel``, how far it has driven since [m]."""
    if fixed is None:
        return np.zeros(2)
    if travel >= config.stale_travel:
        return np.full(2, config.drift_margin)
    return np.array([0.0 if fixed[0] else config.drift_margin, 0.0 if fixed[1] else config.drift_margin])


def world_hits(laser: LaserModel, ranges: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """The returns (k, 2) of one scan in the world frame [m], from the robot's pose estimate (x, y, θ)."""
    return points_to_world(laser.points(ranges)[0], pose)


def points_to_world(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Points (k, 2) in the robot frame [m] in the world frame [m], from the robot's pose (x, y, θ)."""
    c, s = math.cos(float(pose[2])), math.sin(float(pose[2]))
    return _to_world(np.ascontiguousarray(points, dtype=float).reshape(-1, 2), float(pose[0]), float(pose[1]), c, s)


@njit(cache=True)
def _to_world(points, x, y, c, s):
    """``points_to_world`` compiled: x + c·px − s·py and y + s·px + c·py, evaluated left to right as numpy did."""
    out = np.empty((points.shape[0], 2))
    for k in range(points.shape[0]):
        px, py = points[k, 0], points[k, 1]
        out[k, 0] = x + c * px - s * py
        out[k, 1] = y + s * px + c * py
    return out


@njit(cache=True)
def _to_laser(centres, x, y, c, s, ox, oy):
    """Cell centres (k, 2) [m] in the frame of a laser at (ox, oy) on a robot at (x, y) with heading cosine c and
    sine s, and their distances (k,) from it [m] (``ObstacleMap.clear_free``'s numpy form, element by element)."""
    local = np.empty((centres.shape[0], 2))
    dist = np.empty(centres.shape[0])
    for k in range(centres.shape[0]):
        dx, dy = centres[k, 0] - x, centres[k, 1] - y
        local[k, 0] = c * dx + s * dy - ox
        local[k, 1] = -s * dx + c * dy - oy
        dist[k] = math.hypot(local[k, 0], local[k, 1])
    return local, dist


@njit(cache=True)
def _seen_through(dist, bearing, first, step, n, ranges, returned_below, margin):
    """Which cells (distances (k,) [m], bearings (k,) [rad] from the laser) a beam of the scan ``ranges`` passed:
    the beam nearest the bearing (a fan of ``n`` beams from ``first`` by ``step`` [rad]) returned (below
    ``returned_below``) from farther than the cell by more than ``margin`` [m]."""
    out = np.zeros(dist.shape[0], dtype=np.bool_)
    for k in range(dist.shape[0]):
        beam = int(np.rint((bearing[k] - first) / step))
        if beam < 0 or beam >= n:
            continue
        measured = ranges[beam]
        out[k] = measured < returned_below and dist[k] + margin < measured
    return out


class ObstacleMap:
    """The obstacles the robots' lasers found in one round.

    Args:
        half_arena: Half the arena's side [m].
        half_box: (half length, half width) of the box [m].
        config: Settings.
    """

    def __init__(self, half_arena: float, half_box: tuple[float, float], config: MapConfig = MapConfig()) -> None:
        self.config = config
        self.half_arena = float(half_arena)
        self.half_box = (float(half_box[0]), float(half_box[1]))
        self._cells: dict[tuple[int, int], tuple[float, float]] = {}
        self._discs: np.ndarray | None = None
        self._key_cache: tuple[list, np.ndarray] | None = None  # _keys() until the set of cells changes
        self._fans: dict[int, tuple] = {}  # per laser: (laser, beam bearings, step) (_beam_angles)
        self._fits: dict[bytes, tuple] = {}  # a cluster's cells and observers -> its disc (cluster_discs)

    def clear(self) -> None:
        """Forget every obstacle."""
        self._cells.clear()
        self._discs = None
        self._key_cache = None
        self._fits.clear()

    def explained(self, points: np.ndarray, box: np.ndarray, peers: np.ndarray, radii: np.ndarray,
                  slack: np.ndarray | None = None, peer_slack: np.ndarray | None = None) -> np.ndarray:
        """Whether each point (k, 2) is the box at ``box`` (3,), a peer (m, 3) of footprint ``radii`` (m,) or a
        wall.

        Args:
            points: (k, 2) returns, world frame [m].
            box: (3,) the box estimate (x [m], y [m], yaw [rad]).
            peers: (m, 3) the peers' poses [m, m, rad].
            radii: (m,) the peers' footprint radii [m].
            slack: (2,) how much farther along the box's long and short axes the box explains the points
                (the scanning robot's drift along axes its alignment did not fix, module docstring) [m];
                None: none.
            peer_slack: (m, 2) the same for each peer's disc, along the box's axes [m]; None: none.
        """
        cfg = self.config
        sx, sy = (0.0, 0.0) if slack is None else (float(slack[0]), float(slack[1]))
        c, s = math.cos(box[2]), math.sin(box[2])
        peers = np.asarray(peers, dtype=float).reshape(-1, 3)
        limits = np.array([float(r) + cfg.peer_margin for r in radii]).reshape(len(peers))
        swept = np.zeros((len(peers), 2)) if peer_slack is None else np.asarray(peer_slack, dtype=float).reshape(-1, 2)
        swept = np.ascontiguousarray(swept)
        return _explained(np.ascontiguousarray(points, dtype=float).reshape(-1, 2), float(box[0]), float(box[1]), c, s,
                          self.half_box[0] + cfg.box_margin + sx, self.half_box[1] + cfg.box_margin + sy,
                          self.half_arena - cfg.wall_margin, np.ascontiguousarray(peers[:, :2]), limits, swept)

    def add(self, points: np.ndarray, box: np.ndarray, peers: np.ndarray, radii: np.ndarray,
            observer: np.ndarray | None = None, explained: np.ndarray | None = None) -> None:
        """Keep the points (k, 2) of one scan that nothing explains; ``observer`` (2,): where the scanning
        robot stood (None: at the points' centroid, no side known); ``explained`` (k,): what
        :meth:`explained` says of the points, where already known (None: asked here). Kept cells that the
        box now covers are dropped (nothing else can stand there)."""
        self._drop_under_box(box)
        if not len(points):
            return
        points = points[~(self.explained(points, box, peers, radii) if explained is None else explained)]
        if len(points):
            seen_from = tuple(float(v) for v in (points.mean(axis=0) if observer is None else observer[:2]))
            before = len(self._cells)
            for cell in map(tuple, np.floor(points / self.config.cell).astype(np.int64).tolist()):
                self._cells[cell] = seen_from
            if len(self._cells) != before:
                self._discs = None
                self._key_cache = None

    def _keys(self) -> tuple[list, np.ndarray]:
        """The kept cells' keys, in the map's order, and their centres (k, 2) [m]."""
        if self._key_cache is None:
            keys = list(self._cells)
            self._key_cache = keys, (np.array(keys, dtype=float).reshape(-1, 2) + 0.5) * self.config.cell
        return self._key_cache

    def _drop(self, keys: list, gone: np.ndarray) -> None:
        if gone.any():
            for k in np.flatnonzero(gone):
                del self._cells[keys[k]]
            self._discs = None
            self._key_cache = None

    def _drop_under_box(self, box: np.ndarray) -> None:
        if not self._cells:
            return
        keys, centres = self._keys()
        c, s = math.cos(box[2]), math.sin(box[2])
        dx, dy = centres[:, 0] - box[0], centres[:, 1] - box[1]
        self._drop(keys, (np.abs(c * dx + s * dy) < self.half_box[0] - self.config.cell)
                   & (np.abs(c * dy - s * dx) < self.half_box[1] - self.config.cell))

    def clear_free(self, laser: LaserModel, ranges: np.ndarray, pose: np.ndarray) -> None:
        """Drop the kept cells that one scan sees through: a beam that returned from beyond a cell (by more
        than ``free_margin``) passed where the cell is, so whatever was there has gone (a pushed box, a
        peer that drove on) or was never there (a return misplaced by a pose error). Beams that read the
        laser's range (nothing, or a dropout) clear nothing."""
        if not self._cells:
            return
        keys, centres = self._keys()
        c, s = math.cos(float(pose[2])), math.sin(float(pose[2]))
        # The robot frame, from the laser (compiled; numpy's arctan2 rounds by the arrays' layout, so it stays
        # numpy's on the same (k, 2) columns).
        local, dist = _to_laser(centres, float(pose[0]), float(pose[1]), c, s, float(laser.origin[0]),
                                float(laser.origin[1]))
        bearing = np.arctan2(local[:, 1], local[:, 0])
        beam_angles, step = self._beam_angles(laser)
        ranges = np.ascontiguousarray(ranges, dtype=float)
        if len(ranges) < len(beam_angles):
            raise IndexError(f"a scan of {len(ranges)} ranges for a laser of {len(beam_angles)} beams")
        self._drop(keys, _seen_through(dist, bearing, float(beam_angles[0]), float(step), len(beam_angles), ranges,
                                       laser.max_range * (1.0 - 1e-6), self.config.free_margin))

    def _beam_angles(self, laser: LaserModel) -> tuple[np.ndarray, float]:
        """The laser's beam bearings (n_beams,) [rad] and the step between them, kept per laser."""
        kept = self._fans.get(id(laser))
        if kept is None or kept[0] is not laser:
            angles = np.arctan2(laser.directions[:, 1], laser.directions[:, 0])
            kept = self._fans[id(laser)] = laser, angles, (angles[-1] - angles[0]) / max(len(angles) - 1, 1)
        return kept[1], kept[2]

    def discs(self) -> np.ndarray:
        """The obstacles as discs (k, 3): x [m], y [m], radius [m]."""
        if self._discs is None:
            keys = sorted(self._cells)
            cells = np.array(keys, dtype=float).reshape(-1, 2)
            observers = np.array([self._cells[k] for k in keys], dtype=float).reshape(-1, 2)
            fits: dict[bytes, tuple] = {}
            self._discs = cluster_discs(cells, self.config, observers, (self._fits, fits))
            self._fits = fits  # only the clusters of now: the memo stays as large as the map
        return self._discs.copy()


def cluster_discs(cells: np.ndarray, config: MapConfig = MapConfig(), observers: np.ndarray | None = None,
                  memo: tuple[dict, dict] | None = None) -> np.ndarray:
    """Discs (k, 3) of the clusters of grid cells (m, 2) (cell indices): the fitted kind's circle where
    ``observers`` (m, 2) (where each cell was seen from) are given and a kind fits (module docstring),
    else the centroid and covering radius.

    ``memo`` (earlier, now): a cluster whose cells and observers (in order, bit for bit) are a key of
    ``earlier`` gets that disc without a new fit; every cluster's disc is put into ``now`` under its key.
    A disc is a function of exactly those values, so the memo changes no result."""
    if not len(cells):
        return np.zeros((0, 3))
    points = (cells + 0.5) * config.cell
    linked = _linked(cells, points, config)
    label = np.full(len(points), -1)
    discs = []
    for seed in range(len(points)):
        if label[seed] >= 0:
            continue
        members, frontier = [seed], [seed]
        label[seed] = seed
        while frontier:
            nxt = np.flatnonzero(linked[frontier].any(axis=0) & (label < 0))
            label[nxt] = seed
            members.extend(nxt.tolist())
            frontier = nxt.tolist()
        if len(members) < config.min_cells:
            continue
        group = points[members]
        seen = None if observers is None else observers[members]
        key = None if memo is None else group.tobytes() + (b"" if seen is None else b"|" + seen.tobytes())
        disc = None if memo is None else memo[0].get(key)
        if disc is None:
            disc = _cluster_disc(group, seen, config)
        if memo is not None:
            memo[1][key] = disc
        discs.append(disc)
    return np.array(discs, dtype=float).reshape(-1, 3)


def _linked(cells: np.ndarray, points: np.ndarray, config: MapConfig) -> np.ndarray:
    """Which cells (m, 2) (cell indices, centres ``points`` (m, 2) [m]) lie within ``config.link`` of each
    other (m, m). Only the pairs a few columns apart are measured: cells more than ``reach`` columns apart
    are farther than the link by at least a cell, so they would never pass the same test."""
    m = len(cells)
    reach = int(config.link / config.cell) + 2
    order = np.argsort(cells[:, 0], kind="stable")
    column = cells[order, 0]
    lo = np.searchsorted(column, cells[:, 0] - reach, "left")
    counts = np.searchsorted(column, cells[:, 0] + reach, "right") - lo
    a = np.repeat(np.arange(m), counts)
    b = order[np.repeat(lo - (np.cumsum(counts) - counts), counts) + np.arange(int(counts.sum()))]
    near = np.hypot(points[a, 0] - points[b, 0], points[a, 1] - points[b, 1]) <= config.link
    linked = np.zeros((m, m), dtype=bool)
    linked[a[near], b[near]] = True
    return linked


def _cluster_disc(group: np.ndarray, seen: np.ndarray | None, config: MapConfig) -> tuple:
    """The disc (x [m], y [m], radius [m]) of one cluster's cell centres (k, 2) [m], seen from ``seen``
    (k, 2) [m] (None: no side known)."""
    fitted = None if seen is None else _fit_kind(group, seen.mean(axis=0), config.cell)
    if fitted is not None:
        return fitted
    centre = group.mean(axis=0)
    radius = max(float(np.max(np.hypot(*(group - centre).T))) + config.cell, MIN_RADIUS)
    return centre[0], centre[1], radius


def _fit_kind(points: np.ndarray, observer: np.ndarray, cell: float) -> tuple[float, float, float] | None:
    """The footprint circle of the smallest kind that fits the points (k, 2) seen from ``observer`` (2,), or
    None (module docstring). The laser sees a chord of the footprint: the points' smallest enclosing circle
    (centre c0, radius r0) spans it, so a footprint of radius R has its centre sqrt(R² − r0²) behind c0. A
    bin must also put the points on its circle (mean deviation within ``cell``); a crate's sides lie
    inside its circumscribed circle, so only its size is checked."""
    c0, r0 = _enclosing_circle(points)
    away = c0 - observer
    norm = float(np.hypot(*away))
    away = away / norm if norm > 1e-9 else np.zeros(2)
    for i, radius in enumerate(KIND_RADII):
        if r0 > radius + cell:
            continue
        centre = c0 + away * math.sqrt(max(radius * radius - r0 * r0, 0.0))
        round_kind = i == 0  # the bin: a circle
        if round_kind and float(np.mean(np.abs(np.hypot(*(points - centre).T) - radius))) > cell:
            continue
        return float(centre[0]), float(centre[1]), float(radius)
    if r0 <= KIND_RADII[-1] + SMEAR:
        # A little larger than every kind: one obstacle whose returns the robots' pose errors spread; the
        # spread is no size of it, so it keeps the largest kind's footprint at the spread's centre.
        return float(c0[0]), float(c0[1]), float(KIND_RADII[-1])
    return None


def _enclosing_circle(points: np.ndarray) -> tuple[np.ndarray, float]:
    """The smallest circle (centre (2,), radius) holding every point (k, 2) (Welzl's incremental form)."""
    pts = points[np.random.default_rng(0).permutation(len(points))]  # a fixed order: deterministic
    # The incremental form point by point, each run of "is the point inside the circle so far" checks done
    # at once: the first point outside is where the circle grows.
    c, r = pts[0].copy(), 0.0
    i = _first_outside(pts, 1, len(pts), c, r)
    while i < len(pts):
        c, r = pts[i].copy(), 0.0
        j = _first_outside(pts, 0, i, c, r)
        while j < i:
            c, r = 0.5 * (pts[i] + pts[j]), 0.5 * float(np.hypot(*(pts[i] - pts[j])))
            k = _first_outside(pts, 0, j, c, r)
            while k < j:
                c, r = _circumcircle(pts[i], pts[j], pts[k])
                k = _first_outside(pts, k + 1, j, c, r)
            j = _first_outside(pts, j + 1, i, c, r)
        i = _first_outside(pts, i + 1, len(pts), c, r)
    return c, r


def _first_outside(pts: np.ndarray, start: int, stop: int, c: np.ndarray, r: float) -> int:
    """The index of the first of ``pts[start:stop]`` (k, 2) [m] farther than ``r`` (+1e-9) [m] from ``c``
    (2,) [m], or ``stop`` when none is."""
    if start >= stop:
        return stop
    outside = np.hypot(pts[start:stop, 0] - c[0], pts[start:stop, 1] - c[1]) > r + 1e-9
    k = int(np.argmax(outside))
    return start + k if outside[k] else stop


def _circumcircle(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, float]:
    """The circle through three points; for (nearly) collinear ones, the circle on the farthest pair."""
    d = 2.0 * float(a[0] * (b[1] - c[1]) + b[0] * (c[1] - a[1]) + c[0] * (a[1] - b[1]))
    if abs(d) < 1e-12:
        p, q = max(((a, b), (a, c), (b, c)), key=lambda pq: float(np.hypot(*(pq[0] - pq[1]))))
        return 0.5 * (p + q), 0.5 * float(np.hypot(*(p - q)))
    sa, sb, sc = float(a @ a), float(b @ b), float(c @ c)
    centre = np.array([sa * (b[1] - c[1]) + sb * (c[1] - a[1]) + sc * (a[1] - b[1]),
                       sa * (c[0] - b[0]) + sb * (a[0] - c[0]) + sc * (b[0] - a[0])]) / d
    return centre, float(np.hypot(*(a - centre)))
