"""Where the decision-level MuJoCo world takes the world state from: the box pose and the known obstacles.

The state s (``tasks.state_encoding``) and the drive controllers' obstacle avoidance both need the box pose
and the obstacles. A *source* supplies them:

==============  ============================================================================================
``privileged``  ground truth: the box's simulated pose and every obstacle of the layout (as its footprint
                disc), known from the start.
``sensed``      the robots' lasers alone: the box from the robots' docked start and the face lines their
                lasers track from then on (``perception.laser_box``); obstacles exist only once some
                robot's laser has hit them within its 1.5 m range (``perception.obstacle_map``: the
                returns that neither the box estimate, a peer nor a wall explains, put into the world
                frame from the robot's own dead-reckoned pose, aligned onto the team's box estimate by
                the face lines it sees (``laser_box.alignment``), kept on a grid, cleared where later
                beams pass, and clustered into discs of the obstacle kinds' sizes; straight runs longer
                than any obstacle, walls and box faces, are never obstacles; the box and the peers
                explain a robot's returns ``MapConfig.drift_margin`` farther along a box axis its last
                alignment did not fix, and a robot whose long runs lie where neither the box nor a wall
                is keeps its scans off the map until it is aligned again). A robot's pose
                includes the drive controllers' relocalization at its face.
``perceived``   the robots' cameras and lasers (``perception.state_source``): camera blobs identify the
                faces, the lasers place them; obstacles as ``sensed``.
==============  ============================================================================================

``sensed`` and ``perceived`` read only what the robots have: their laser ranges, pose estimates (their
own and their peers' shared ones), their start locations, and, for ``perceived``, renders of their onboard
cameras. No simulator box pose or obstacle enters either. ``privileged`` runs the robots on ground-truth
localization (``localization="ground_truth"``), so that its box pose and robot poses agree.

**When the box is not found.** ``box_pose()`` of ``sensed`` and ``perceived`` raises
:class:`tasks.mujoco.perception.state_source.BoxNotFoundError` when the robots have no estimate of the box:
``sensed`` when no robot's laser confirmed its docked start, ``perceived`` when in addition the robots'
bounded search found nothing. The round then fails: the decision world's caller ends it as failed.

**Plug-in point.** A new source subclasses :class:`WorldStateSource` and is added to :data:`SOURCES` under
its name; ``--state NAME`` and :func:`make_state_source` then accept it.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable

import numpy as np

from sqkf.errors import ConfigError
from tasks.mujoco.control.geometry import footprint_of
from tasks.mujoco.perception.laser_box import align, alignment, start_estimate, track_box
from tasks.mujoco.perception.laser_lines import LaserModel, LineConfig, extract_segments
from tasks.mujoco.perception.obstacle_map import (
    LONGEST_OBSTACLE,
    MapConfig,
    ObstacleMap,
    drift_slack,
    fixed_axes,
    points_to_world,
)
from tasks.mujoco.perception.tracking import TrackingConfig
from tasks.mujoco.validation import check_number

__all__ = ["WorldStateSource", "PrivilegedState", "SensedState", "SOURCES", "STATE_SOURCES",
           "make_state_source"]

#: After a round's start, the robots keep trying to confirm their docked start for this long [s].
_START_WINDOW = 1.0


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

    @abstractmethod
    def box_pose(self) -> np.ndarray:
        """The box pose (x [m], y [m], yaw [rad]), shape (3,)."""

    @abstractmethod
    def obstacles(self) -> np.ndarray:
        """The known obstacles as discs (k, 3): x [m], y [m], radius [m]."""


class PrivilegedState(WorldStateSource):
    """Ground truth: the simulated box pose and every obstacle of the layout."""

    name = "privileged"

    def box_pose(self) -> np.ndarray:
        return self.env.task.box_pose(self.env.physics)

    def obstacles(self) -> np.ndarray:
        placed = self.env.task.episode_parameters.get("obstacles", [])
        return np.array([(x, y, r) for _, x, y, r in placed], dtype=float).reshape(-1, 3)


class SensedState(WorldStateSource):
    """The box and the obstacles from the robots' laser scans, in the frame of their dead-reckoned poses.

    Args:
        env: The MuJoCo world's environment (compiled).
        tracking: Gates and weights of the laser tracking of the box (default ``TrackingConfig()``).
        refresh: Between decisions, the robots re-fit the box to their lasers after this much simulated
            time, so that a pushed box stays tracked and its returns are told from obstacles [s].
        obstacles: Obstacle map settings (default ``MapConfig()``).
        lines: Laser line extraction (default ``LineConfig()``).
    """

    name = "sensed"

    def __init__(self, env, tracking: TrackingConfig | None = None, refresh: float = 0.5,
                 obstacles: MapConfig | None = None, lines: LineConfig | None = None) -> None:
        check_number("refresh", refresh, 0.0, low_open=True, unit=" [s]")
        super().__init__(env)
        task, physics = env.task, env.physics
        data = physics.data.ptr
        self.lasers = [LaserModel.from_site(data, int(physics.bind(rb.mjcf_model.find("site", "laser")).element_id),
                                            int(rb.root_body_id), rb.sensing.laser_beams, rb.sensing.laser_max_range)
                       for rb in task.robots]
        self._radii = np.array([footprint_of(physics, rb).radius for rb in task.robots])
        d = task.config.definition
        self.map = ObstacleMap(d.arena_size / 2, (d.box_length / 2, d.box_width / 2), obstacles or MapConfig())
        self.tracking = tracking or TrackingConfig()
        self.lines = lines or LineConfig()
        self.refresh = float(refresh)
        self._n = len(task.robots)
        #: Per robot, its peers' indices and their footprint radii (m,) [m], in world robot order.
        self._others = [[j for j in range(self._n) if j != i] for i in range(self._n)]
        self._other_radii = [self._radii[others] for others in self._others]
        self.reset()

    def reset(self) -> None:
        self.map.clear()
        self._last: list[np.ndarray | None] = [None] * self._n
        self._segment_cache: list[tuple[np.ndarray, list] | None] = [None] * self._n
        self._points_cache: list[tuple[np.ndarray, np.ndarray, np.ndarray] | None] = [None] * self._n
        self._observation = None
        self._corrections = None
        self._estimate: np.ndarray | None = None
        self._looked_at = -math.inf
        self._reset_at: float | None = None
        #: Which robots' lasers confirmed their docked start this round.
        self.confirmed = [False] * self._n
        #: Laser measurements of known faces in the last look (``tracking.track_faces``).
        self.tracked = 0
        #: Each robot's alignment onto the team's box estimate (``laser_box.alignment``; None: none yet).
        self.alignments: list[np.ndarray | None] = [None] * self._n
        self._aligned_corrections = [np.zeros(2) for _ in range(self._n)]
        #: Each robot's box axes (long, short) that its last alignment fixed (None: none yet), and how far it
        #: has driven since by its dead reckoning [m] (``obstacle_map.drift_slack``).
        self.fixed_axes: list[tuple[bool, bool] | None] = [None] * self._n
        self.travel = np.zeros(self._n)
        #: Which robots saw a wall or a box face where their aligned pose puts neither (``_misplaced``); such a
        #: robot's scans stay off the obstacle map until it is aligned onto the box again.
        self.lost = [False] * self._n
        self._last_pose: list[np.ndarray | None] = [None] * self._n

    def _now(self) -> float:
        return float(self.env.physics.data.time)

    def observe(self, observation, corrections=None) -> None:
        self._observation, self._corrections = observation, corrections
        self._drive(observation)
        now = self._now()
        if self._reset_at is None:
            self._reset_at = now
        if self._estimate is None and now - self._reset_at <= _START_WINDOW:
            self._start()
        elif self._estimate is not None and now - self._looked_at >= self.refresh:
            self._look()
        if self._estimate is not None:
            self._map_scans(observation)

    def _drive(self, observation) -> None:
        """Add each robot's dead-reckoned travel since the last control step to ``travel``."""
        for i, obs in enumerate(observation):
            pose = np.asarray(obs["pose_estimate"], dtype=float)
            last = self._last_pose[i]
            if last is not None:
                self.travel[i] += math.hypot(pose[0] - last[0], pose[1] - last[1])
            self._last_pose[i] = pose[:2].copy()

    def _pose(self, i: int) -> np.ndarray:
        """Robot ``i``'s pose estimate, its position shifted by the drive controllers' correction where given."""
        pose = np.asarray(self._observation[i]["pose_estimate"], dtype=float).copy()
        if self._corrections is not None:
            pose[:2] += np.asarray(self._corrections[i], dtype=float)
        return pose

    def _segments(self, i: int) -> list:
        return self._scan_segments(i, np.asarray(self._observation[i]["laser"], dtype=float))

    def _scan_segments(self, i: int, ranges: np.ndarray) -> list:
        """The segments of robot ``i``'s scan ``ranges``, kept for its latest scan: the laser scans at half the
        control rate and a look and the map read the same scan, so each scan is segmented once."""
        cached = self._segment_cache[i]
        if cached is not None and _same(cached[0], ranges):
            return cached[1]
        laser = self.lasers[i]
        points, beams = self._scan_points(i, ranges)
        # ``laser_box.laser_segments`` of the scan, with the returns the map already put into the world.
        segments = extract_segments(points, beams, laser.origin, self.lines, len(laser.directions), laser.max_range)
        self._segment_cache[i] = (ranges.copy(), segments)
        return segments

    def _scan_points(self, i: int, ranges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Robot ``i``'s returns of the scan ``ranges`` (``LaserModel.points``: robot frame (k, 2) [m] and beam
        indices (k,)), kept for its latest scan: the map and the segmentation read the same returns."""
        cached = self._points_cache[i]
        if cached is not None and _same(cached[0], ranges):
            return cached[1], cached[2]
        points, beams = self.lasers[i].points(ranges)
        self._points_cache[i] = (ranges.copy(), points, beams)
        return points, beams

    def _start(self) -> None:
        """The box from the robots' docked start, where their lasers confirm it (``laser_box.start_estimate``)."""
        task = self.env.task
        locations = (getattr(task, "episode_parameters", None) or {}).get("pushing_locations")
        if locations is None:
            return
        docked = [task.pushing_pose((0.0, 0.0, 0.0), i, int(loc)) for i, loc in enumerate(locations)]
        poses = [self._pose(i) for i in range(self._n)]
        estimate, self.confirmed = start_estimate(poses, docked, [self._segments(i) for i in range(self._n)],
                                                  self.tracking)
        if estimate is not None:
            self._estimate = estimate
            self._looked_at = self._now()

    def _look(self) -> bool:
        """Re-fit the box to the face lines the robots' lasers find; returns whether any was found."""
        self._looked_at = self._now()
        self._estimate, per_robot = track_box(self._estimate, [self._pose(i) for i in range(self._n)],
                                              [self._segments(i) for i in range(self._n)], self.tracking)
        self._align(per_robot)
        self.tracked = sum(len(own) for own in per_robot)
        return bool(self.tracked)

    def _align(self, per_robot) -> None:
        """Each robot's alignment onto the team's box estimate from its own face lines (kept from its last
        look at the box while it sees none)."""
        for i, own in enumerate(per_robot):
            shift = alignment(self._estimate, own, self.tracking)
            if shift is not None:
                self.alignments[i] = shift
                self.fixed_axes[i] = fixed_axes(float(self._estimate[2]), [m.direction for m in own])
                self.travel[i] = 0.0
                self.lost[i] = False
                # The alignment holds for the pose it was found with; a later relocalization would count twice.
                self._aligned_corrections[i] = (np.zeros(2) if self._corrections is None
                                                else np.asarray(self._corrections[i], dtype=float).copy())

    def _map_scans(self, observation) -> None:
        """Put each robot's new scan's unexplained returns on the obstacle map."""
        slacks = None  # every robot's drift slack, once per control step that brings a new scan
        for i, obs in enumerate(observation):
            ranges = np.asarray(obs["laser"], dtype=float)
            if self._last[i] is not None and _same(ranges, self._last[i]):
                continue  # no new scan this control step
            self._last[i] = ranges
            others, radii = self._others[i], self._other_radii[i]
            peers = np.asarray(obs["peer_pose_estimates"], dtype=float).reshape(-1, 3)
            peers = np.array([self._aligned(p, j) for p, j in zip(peers, others)]).reshape(-1, 3)
            pose = self._aligned(obs["pose_estimate"], i)
            points, beams = self._scan_points(i, ranges)
            hits = points_to_world(points, pose)
            if slacks is None:
                slacks = [self._slack(j) for j in range(self._n)]
            slack = slacks[i]
            peer_slack = np.array([np.maximum(slack, slacks[j]) for j in others]).reshape(-1, 2)
            explained = self.map.explained(hits, self._estimate, peers, radii, slack, peer_slack)
            # Leaving the straight runs out only removes returns: where the box, the peers and the walls explain
            # every return, the map keeps none either way, and the scan need not be segmented.
            if explained.all():
                hits, explained = hits[:0], explained[:0]
            else:
                keep = self._off_structure(ranges, beams, i)
                if self.fixed_axes[i] is not None and self._misplaced(hits[~keep], slack):
                    self.lost[i] = True
                hits, explained = hits[keep], explained[keep]
            if self.lost[i]:
                continue  # its pose is no guide to where its returns lie: they neither add nor clear
            self.map.clear_free(self.lasers[i], ranges, pose)
            self.map.add(hits, self._estimate, peers, radii, pose[:2], explained)

    def _misplaced(self, runs: np.ndarray, slack: np.ndarray) -> bool:
        """Whether the returns (k, 2) [m] of a scan's long straight runs, put into the world from the robot's
        aligned pose, lie where neither the box (with the robot's ``slack`` (2,) [m]) nor a wall explains
        at least ``_MISPLACED_RETURNS`` of them: the robot's aligned pose is wrong by more than its slack."""
        if len(runs) < _MISPLACED_RETURNS:
            return False
        explained = self.map.explained(runs, self._estimate, np.zeros((0, 3)), np.zeros(0), slack)
        return int(np.count_nonzero(~explained)) >= _MISPLACED_RETURNS

    def _slack(self, i: int) -> np.ndarray:
        """Robot ``i``'s drift slack (2,) along the box's axes [m] (``obstacle_map.drift_slack``)."""
        return drift_slack(self.fixed_axes[i], float(self.travel[i]), self.map.config)

    def _off_structure(self, ranges: np.ndarray, beams: np.ndarray, i: int) -> np.ndarray:
        """Which of the scan's returns (on ``beams``) lie on no straight run longer than any obstacle (a
        wall, a box face): those runs are no obstacle wherever the robot's pose estimate puts them
        (``obstacle_map.LONGEST_OBSTACLE``)."""
        long = [seg.beams for seg in self._scan_segments(i, ranges) if seg.length > LONGEST_OBSTACLE]
        if not long:
            return np.ones(len(beams), dtype=bool)
        on_run = np.zeros(len(self.lasers[i].directions), dtype=bool)  # ``np.isin`` by a mask of the beams
        for run in long:
            on_run[run] = True
        return ~on_run[beams]

    def _aligned(self, raw_pose, i: int) -> np.ndarray:
        """Robot ``i``'s pose estimate (as it reads or shares it, ``raw_pose``) in the frame of the team's box
        estimate: with the correction and alignment of its last look at the box (``_align``), else with the
        drive controllers' current correction."""
        pose = np.asarray(raw_pose, dtype=float).copy()
        if self.alignments[i] is not None:
            pose[:2] += self._aligned_corrections[i]
            return align(pose, self.alignments[i])
        if self._corrections is not None:
            pose[:2] += np.asarray(self._corrections[i], dtype=float)
        return pose

    def _not_found(self) -> Exception:
        from tasks.mujoco.perception.state_source import BoxNotFoundError  # it subclasses this module's source

        return BoxNotFoundError("no box estimate: no robot's laser confirmed its docked start this round")

    def box_pose(self) -> np.ndarray:
        """The box estimate (x [m], y [m], yaw [rad]), re-fitted to the lasers when time moved.

        Raises:
            BoxNotFoundError: no robot's laser confirmed its docked start this round
                (``tasks.mujoco.perception.state_source``).
        """
        if self._observation is None:
            raise RuntimeError("observe() the round's first observation before asking for the box pose")
        if self._estimate is not None and self._now() != self._looked_at:
            self._look()
        if self._estimate is None:
            raise self._not_found()
        return self._estimate.copy()

    def obstacles(self) -> np.ndarray:
        return self.map.discs()


#: A scan whose straight runs longer than any obstacle hold at least this many returns that neither the box
#: (with the robot's slack) nor a wall explains was taken from a pose that the robot's alignment does not
#: hold: a run that long is a wall or a box face, never an obstacle or a robot (a crate's diagonal is
#: 0.64 m), and it lies where neither is (8 returns: about 8 cm of face at 1 m).
_MISPLACED_RETURNS = 8


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """``np.array_equal(a, b)`` for two float arrays (same shapes, every element equal; NaN equals nothing),
    without its call overhead: it runs for every robot at every control step."""
    return a.shape == b.shape and bool((a == b).all())


def _perceived(env) -> WorldStateSource:
    # Imported when chosen: the camera source subclasses SensedState, so a module-level import would be circular.
    from tasks.mujoco.perception.state_source import PerceivedState

    return PerceivedState(env)


#: Name -> factory (a source class, or a function of the environment). ``sensed`` and ``perceived`` raise
#: ``tasks.mujoco.perception.state_source.BoxNotFoundError`` from ``box_pose()`` when the robots have no
#: estimate of the box (see the module docstring).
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
