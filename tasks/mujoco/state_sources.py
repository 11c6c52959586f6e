"""Where the decision-level MuJoCo world takes the world state from: the box pose and the known obstacles.

The state s (``tasks.state_encoding``) and the drive controllers' obstacle avoidance both need the box pose
and the obstacles. A *source* supplies them:

==============  ============================================================================================
``privileged``  ground truth: the box's simulated pose and every obstacle of the layout (as its footprint
                disc), known from the start.
``sensed``      what the robots sensed: obstacles exist only once some robot's laser has hit them within
                its 1.5 m range. Each hit that is not the box, a peer or a wall is put into the world frame
                from the robot's own dead-reckoned pose and kept on a 5 cm grid; the kept cells are
                clustered (cells within 15 cm join) into discs; a robot's pose includes the drive
                controllers' relocalization at its face. The robots dead-reckon; the box pose is given
                in their frame (see below).
==============  ============================================================================================

**The box pose of ``sensed``.** The laser sees at most two faces of the box, mostly hidden behind the
robots pushing it, and a rectangle fit from those points is the job of camera perception, which comes as a
third source, ``perceived``. Until then ``sensed`` gives the box as a perfect relative sensor would place
it in the team's dead-reckoned frame: the simulated pose shifted by the robots' mean pose-estimate error
(position and heading). The robots plan and dock in that frame; each one's own drift from the team mean
remains. ``privileged`` runs the robots on ground-truth localization (``localization="ground_truth"``), so
that its box pose and robot poses agree.

**Plug-in point.** A new source subclasses :class:`WorldStateSource` and is added to :data:`SOURCES` under
its name; ``--state NAME`` and :func:`make_state_source` then accept it.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable

import numpy as np

from models.specs import OBSTACLES
from sqkf.errors import ConfigError
from tasks.mujoco.control.docking import laser_mount
from tasks.mujoco.control.geometry import footprint_of

__all__ = ["WorldStateSource", "PrivilegedState", "SensedState", "SOURCES", "STATE_SOURCES",
           "make_state_source"]

_CELL = 0.05  # grid of kept laser hits [m]
_LINK = 0.15  # cells closer than this belong to the same obstacle [m]
_MIN_CELLS = 3  # smaller clusters are dropped as noise
_BOX_MARGIN = 0.2  # hits this close to the box's rectangle are the box (dead reckoning drifts 0.1-0.26 m) [m]
_PEER_MARGIN = 0.15  # hits this close to a peer's footprint disc are the peer [m]
_WALL_MARGIN = 0.1  # hits this close to a wall are the wall [m]
_MIN_RADIUS = float(OBSTACLES.bin_radius)  # the smallest obstacle kind's footprint radius [m]


class WorldStateSource(ABC):
    """The box pose and the known obstacles of one MuJoCo round.

    Args:
        env: The MuJoCo world's environment (compiled).
    """

    name = "source"

    def __init__(self, env) -> None:
        self.env = env

    def reset(self) -> None:
        """Forget what earlier rounds knew (called after each ``env.reset()``); ground truth keeps nothing."""
        return None

    def observe(self, observation, corrections=None) -> None:
        """Take in one control step's observation (one dict per robot); `corrections` (n, 2) [m] are the drive
        controllers' shifts of each robot's position estimate from relocalizing at its face (None: none)."""
        del observation, corrections

    def box_pose(self) -> np.ndarray:
        """The box pose (x [m], y [m], yaw [rad]), shape (3,)."""
        return self.env.task.box_pose(self.env.physics)

    @abstractmethod
    def obstacles(self) -> np.ndarray:
        """The known obstacles as discs (k, 3): x [m], y [m], radius [m]."""


class PrivilegedState(WorldStateSource):
    """Ground truth: the simulated box pose and every obstacle of the layout."""

    name = "privileged"

    def obstacles(self) -> np.ndarray:
        placed = self.env.task.episode_parameters.get("obstacles", [])
        return np.array([(x, y, r) for _, x, y, r in placed], dtype=float).reshape(-1, 3)


class SensedState(WorldStateSource):
    """Obstacles from the robots' laser scans, put into the world frame from their dead-reckoned poses."""

    name = "sensed"

    def box_pose(self) -> np.ndarray:
        """The simulated box pose shifted by the robots' mean pose-estimate error (x, y [m], yaw [rad])."""
        task, physics = self.env.task, self.env.physics
        errors = task.pose_errors(physics)
        box = task.box_pose(physics)
        box[:2] += errors[:, :2].mean(axis=0)
        box[2] += math.atan2(np.sin(errors[:, 2]).mean(), np.cos(errors[:, 2]).mean())
        return box

    def __init__(self, env) -> None:
        super().__init__(env)
        task, physics = env.task, env.physics
        max_range = float(task.config.sensing.laser_max_range)
        self._mounts = [laser_mount(physics, rb, max_range) for rb in task.robots]
        self._radii = np.array([footprint_of(physics, rb).radius for rb in task.robots])
        d = task.config.definition
        self._half_arena = d.arena_size / 2
        self._half_box = (d.box_length / 2 + _BOX_MARGIN, d.box_width / 2 + _BOX_MARGIN)
        self._cells: set[tuple[int, int]] = set()
        self._last: list[np.ndarray | None] = [None] * len(task.robots)
        self._discs: np.ndarray | None = None

    def reset(self) -> None:
        self._cells.clear()
        self._last = [None] * len(self._mounts)
        self._discs = None

    def observe(self, observation, corrections=None) -> None:
        box = None
        for i, obs in enumerate(observation):
            ranges = np.asarray(obs["laser"], dtype=float)
            if self._last[i] is not None and np.array_equal(ranges, self._last[i]):
                continue  # no new scan this control step
            self._last[i] = ranges
            if box is None:
                box = self.box_pose()
            pose = np.asarray(obs["pose_estimate"], dtype=float)
            if corrections is not None:
                pose = pose + (*corrections[i], 0.0)
            points = self._hits(ranges, self._mounts[i], pose)
            peers = np.asarray(obs["peer_pose_estimates"], dtype=float).reshape(-1, 3)
            points = self._unexplained(points, box, peers, np.delete(self._radii, i))
            if len(points):
                before = len(self._cells)
                self._cells.update(map(tuple, np.floor(points / _CELL).astype(np.int64).tolist()))
                if len(self._cells) != before:
                    self._discs = None

    @staticmethod
    def _hits(ranges: np.ndarray, mount, pose: np.ndarray) -> np.ndarray:
        """World points (k, 2) [m] of the beams that returned, from the robot's pose estimate."""
        angles = mount.yaw + np.linspace(-math.pi / 2, math.pi / 2, len(ranges))
        hit = np.isfinite(ranges) & (ranges < mount.max_range - 1e-3)
        r, a = ranges[hit], angles[hit]
        x, y = mount.x + r * np.cos(a), mount.y + r * np.sin(a)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        return np.stack([pose[0] + c * x - s * y, pose[1] + s * x + c * y], axis=1)

    def _unexplained(self, points: np.ndarray, box: np.ndarray, peers: np.ndarray, radii: np.ndarray) -> np.ndarray:
        """The points that are neither the box, a peer nor a wall."""
        if not len(points):
            return points
        c, s = math.cos(box[2]), math.sin(box[2])
        dx, dy = points[:, 0] - box[0], points[:, 1] - box[1]
        on_box = (np.abs(c * dx + s * dy) <= self._half_box[0]) & (np.abs(c * dy - s * dx) <= self._half_box[1])
        near_wall = np.max(np.abs(points), axis=1) >= self._half_arena - _WALL_MARGIN
        keep = ~(on_box | near_wall)
        for (px, py, _), r in zip(peers, radii):
            keep &= np.hypot(points[:, 0] - px, points[:, 1] - py) > r + _PEER_MARGIN
        return points[keep]

    def obstacles(self) -> np.ndarray:
        if self._discs is None:
            self._discs = _cluster_discs(np.array(sorted(self._cells), dtype=float).reshape(-1, 2))
        return self._discs.copy()


def _cluster_discs(cells: np.ndarray) -> np.ndarray:
    """Discs (k, 3) around the clusters of grid cells (m, 2) (cell indices): centroid and covering radius."""
    if not len(cells):
        return np.zeros((0, 3))
    points = (cells + 0.5) * _CELL
    linked = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1)) <= _LINK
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
        if len(members) < _MIN_CELLS:
            continue
        group = points[members]
        centre = group.mean(axis=0)
        radius = max(float(np.max(np.hypot(*(group - centre).T))) + _CELL, _MIN_RADIUS)
        discs.append((centre[0], centre[1], radius))
    return np.array(discs, dtype=float).reshape(-1, 3)


#: Accepted world-state sources by name (the plug-in point: a ``perceived`` source joins here).
def _perceived(env) -> WorldStateSource:
    # Imported when chosen: the camera source subclasses SensedState, so a module-level import would be circular.
    from tasks.mujoco.perception.state_source import PerceivedState

    return PerceivedState(env)


#: Name -> factory (a source class, or a function of the environment). ``perceived`` raises
#: ``tasks.mujoco.perception.state_source.BoxNotFoundError`` when the robots' bounded search never finds the box.
SOURCES: dict[str, Callable[..., WorldStateSource]] = {"privileged": PrivilegedState, "sensed": SensedState,
                                                       "perceived": _perceived}
STATE_SOURCES = tuple(SOURCES)


def make_state_source(name: str, env) -> WorldStateSource:
    """The source called `name` for `env`.

    Raises:
        ConfigError: `name` is not one of :data:`STATE_SOURCES`.
    """
    if name not in SOURCES:
        raise ConfigError(f"unknown state source {name!r}; accepted: {', '.join(STATE_SOURCES)}")
    return SOURCES[name](env)
