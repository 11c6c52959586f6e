"""Laser obstacles: the laser returns that neither the box, a peer nor a wall explains, kept on a grid and
clustered into discs.

Each scan's returns are put into the world frame from the scanning robot's pose estimate. A return is
explained by

- the box when it lies within ``box_margin`` of the estimated box's rectangle,
- a peer when it lies within ``peer_margin`` of the peer's footprint disc (at the peer's shared pose),
- a wall when it lies within ``wall_margin`` of the arena's walls;

the rest are kept on a ``cell`` grid. The kept cells are clustered (cells within ``link`` join); a cluster of
fewer than ``min_cells`` cells is dropped as noise, and each other becomes a disc around it: its centroid,
its covering radius, at least the smallest obstacle's footprint radius.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from models.specs import OBSTACLES
from tasks.mujoco.perception.laser_lines import LaserModel
from tasks.mujoco.validation import check_integer, check_number

__all__ = ["MapConfig", "ObstacleMap", "cluster_discs", "world_hits"]

#: The smallest obstacle kind's footprint radius [m].
MIN_RADIUS = float(OBSTACLES.bin_radius)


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
    """

    cell: float = 0.05
    link: float = 0.15
    min_cells: int = 3
    box_margin: float = 0.2
    peer_margin: float = 0.15
    wall_margin: float = 0.1

    def __post_init__(self) -> None:
        for name in ("cell", "link"):
            check_number(name, getattr(self, name), 0.0, low_open=True, unit=" [m]")
        for name in ("box_margin", "peer_margin", "wall_margin"):
            check_number(name, getattr(self, name), 0.0, unit=" [m]")
        check_integer("min_cells", self.min_cells, 1)


def world_hits(laser: LaserModel, ranges: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """The returns (k, 2) of one scan in the world frame [m], from the robot's pose estimate (x, y, θ)."""
    points, _ = laser.points(ranges)
    c, s = math.cos(float(pose[2])), math.sin(float(pose[2]))
    return np.stack([pose[0] + c * points[:, 0] - s * points[:, 1], pose[1] + s * points[:, 0] + c * points[:, 1]],
                    axis=1)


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
        self._cells: set[tuple[int, int]] = set()
        self._discs: np.ndarray | None = None

    def clear(self) -> None:
        """Forget every obstacle."""
        self._cells.clear()
        self._discs = None

    def explained(self, points: np.ndarray, box: np.ndarray, peers: np.ndarray, radii: np.ndarray) -> np.ndarray:
        """Whether each point (k, 2) is the box at ``box`` (3,), a peer (m, 3) of footprint ``radii`` (m,) or a
        wall."""
        cfg = self.config
        c, s = math.cos(box[2]), math.sin(box[2])
        dx, dy = points[:, 0] - box[0], points[:, 1] - box[1]
        on_box = ((np.abs(c * dx + s * dy) <= self.half_box[0] + cfg.box_margin)
                  & (np.abs(c * dy - s * dx) <= self.half_box[1] + cfg.box_margin))
        out = on_box | (np.max(np.abs(points), axis=1) >= self.half_arena - cfg.wall_margin)
        for (px, py, _), r in zip(peers, radii):
            out |= np.hypot(points[:, 0] - px, points[:, 1] - py) <= r + cfg.peer_margin
        return out

    def add(self, points: np.ndarray, box: np.ndarray, peers: np.ndarray, radii: np.ndarray) -> None:
        """Keep the points (k, 2) of one scan that nothing explains."""
        if not len(points):
            return
        points = points[~self.explained(points, box, peers, radii)]
        if len(points):
            before = len(self._cells)
            self._cells.update(map(tuple, np.floor(points / self.config.cell).astype(np.int64).tolist()))
            if len(self._cells) != before:
                self._discs = None

    def discs(self) -> np.ndarray:
        """The obstacles as discs (k, 3): x [m], y [m], radius [m]."""
        if self._discs is None:
            cells = np.array(sorted(self._cells), dtype=float).reshape(-1, 2)
            self._discs = cluster_discs(cells, self.config)
        return self._discs.copy()


def cluster_discs(cells: np.ndarray, config: MapConfig = MapConfig()) -> np.ndarray:
    """Discs (k, 3) around the clusters of grid cells (m, 2) (cell indices): centroid and covering radius."""
    if not len(cells):
        return np.zeros((0, 3))
    points = (cells + 0.5) * config.cell
    linked = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1)) <= config.link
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
        centre = group.mean(axis=0)
        radius = max(float(np.max(np.hypot(*(group - centre).T))) + config.cell, MIN_RADIUS)
        discs.append((centre[0], centre[1], radius))
    return np.array(discs, dtype=float).reshape(-1, 3)
