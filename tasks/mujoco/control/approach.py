"""Approach: each robot whose pushing location changed drives to its new face and docks onto it.

Every robot plans with what it knows: its own dead-reckoned pose, the poses its peers share
(``peer_pose_estimates``), the box pose estimate and the obstacles it knows of; never the ground truth.
A moving robot's manoeuvre has three parts:

1. **Undock.** A robot standing at a face backs straight out (its swept footprint checked against the box,
   its peers and the obstacles) until the disc that holds its footprint is clear of everything by the safety
   margin, so it may turn. All movers undock together: at distinct faces they back away from each other.
   Each keeps clear of the footprints that the robots before it (in priority order) sweep as they back out
   at the same time. A robot that the push left against a peer or the box backs out as long as it comes no
   closer to them;
   where still nobody can start, the robots that cannot turn yet back out again from where all stand now
   (``undock_retries``). A robot whose new location proves unreachable (the push left it against a wall
   or an obstacle) goes back to the location it came from where no robot takes it now, before it gives up.
2. **Travel.** A collision-free path (``planner.GridPlanner``) for that disc to the *approach pose*, which lies
   ``approach_distances[0]`` out along the face normal from the pushing pose (farther or shorter, in the
   order of ``approach_distances``, where an obstacle, a wall or a docked peer leaves no room; with the
   clearances ``margin``, ``min_margin`` and ``last_margin``, the largest that leaves a path). The robot
   follows the legs, turning in place at sharp corners and rolling through gentle ones.
3. **Dock.** It turns to the face and looks at it with the laser (``docking``). The executor relocalizes it
   there from the face (``DecisionStepExecutor``: its distance, and both corners for its place along the
   face), since after a long route its dead-reckoned pose can be off by more than the docking leg's laser
   fix trusts. If it then stands more than ``realign_threshold`` off its docking line, it first steps
   sideways onto it, where that step keeps its turning disc ``min_margin`` clear of everything. Then it
   drives straight in, slowly, to the pushing pose, the laser re-aiming the leg at every scan, and turns
   square to the face. Its swept footprint along this leg was checked against the docked peers beside it and
   the obstacles.

Why not mink's differential IK with ``CollisionAvoidanceLimit``: its velocity solution has a sideways part
that a differential drive cannot follow, so once projected onto (v, ω) its collision guarantee is gone, and
the limit acts only within its detection distance, so a robot can be led into a dead end behind the box.
A path planned for the turning disc, followed with turns in place, keeps the guarantee exactly, and the
margins absorb the pose estimates' error. mink does serve as a safety net on the travel legs
(``collision_filter``): each requested twist that drives (v ≠ 0) passes through ``CollisionFilter``, one
differential-IK step on the unicycle's own (ω, v) joints, so its solution is a twist the robot can follow and
no footprint closes on the box, an obstacle, a wall or a peer inside the filter's margin, whatever the pose
estimates did to the path.

**Order (priority rule).** Moving robots never cross. A waiting robot starts only when its whole route,
docking leg included, keeps ``pair_margin`` beyond the two discs from what every moving robot still has to
drive (its pose and the ends of its remaining legs); it plans with every other robot where it stands, so it
also avoids the docked and the waiting ones. The waiting robots are tried in the team's decision order after
the undocking, whenever a robot arrives, and every ``admit_every`` control steps. If nobody moves and nobody
can start (robots swapping faces block each other's targets), a robot that blocks another's route moves out
of the way, to the reachable place nearest it that is clear of that route and of every mover's target, and
plans again later. Where that fails too, a robot that has docked in this step and closes a waiting robot's
only way backs out of its face and waits until that robot has started (once per step), before anyone falls
back. Robots that keep their location do not move.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from sqkf.errors import ConfigError
from tasks.mujoco.control.collision_filter import CollisionFilter
from tasks.mujoco.control.docking import LaserMount, dock_target, face_ends, fit_face
from tasks.mujoco.control.geometry import Footprint, Scene, rectangle, rectangles
from tasks.mujoco.control.maneuvers import Leg, MotionLimits, Turn, wrap
from tasks.mujoco.control.planner import GridPlanner, points_polyline_distance, polyline_within, segment_clear

__all__ = ["ApproachConfig", "RobotPlan", "TeamApproach", "approach_point"]

#: A corner-based docking target farther than this from the planned one is taken for a misreading (a peer's
#: edge seen as the face's corner) and only the face's distance and direction are used [m].
_SIDEWAYS_TRUST = 0.08
#: Farthest a robot steps sideways onto its docking line at the approach pose [m] (only where the step keeps
#: clear of everything it knows of).
_MAX_SIDESTEP = 0.5


@dataclass(frozen=True)
class ApproachConfig:
    """Settings of the approach (all chosen).

    Attributes:
        approach_distances: Distances of the approach pose from the pushing pose, out along the face normal,
            tried in order until one is clear [m].
        margin: Clearance the travel path keeps from every shape beyond the robot's disc [m]; it absorbs the
            error of the pose estimates (about 1 cm per metre driven under ``realistic`` noise).
        min_margin: Smaller clearance tried where ``margin`` leaves no path [m].
        last_margin: Smallest clearance, tried where ``min_margin`` leaves no path either (a robot that a push
            left between the box and an obstacle or a wall) [m]; the collision filter still keeps its own
            margin on the travel legs.
        pair_margin: Gap between the discs of two robots whose paths share a wave [m].
        dock_margin: Clearance of the swept footprint while undocking and docking [m].
        max_undock: Farthest a robot backs out of a face [m].
        dock_speed: Speed of the docking leg [m/s].
        motion: Speeds, gains and tolerances of the turns and legs.
        resolution: Cell size of the path search [m].
        laser_docking: Fix the face with the laser while docking.
        timeout: A robot that has not docked this long after the step began gives up [s].
        realign_threshold: A robot more than this off its docking line at the approach pose, by the laser,
            steps sideways onto it first [m].
        lateral_fix_until: The laser corrects the sideways place only while more than this is left of the
            docking leg [m].
        admit_every: Control steps between attempts to start a waiting robot (also whenever one arrives).
        collision_filter: Pass the twists of the travel legs (not the undocking, the docking or the push)
            through mink's collision filter (``collision_filter.CollisionFilter``).
        undock_retries: Where nobody can start or make way, the robots still too close to turn back out again
            from where all stand now, at most this many times per step, before they give up.
    """

    approach_distances: tuple[float, ...] = (0.6, 0.8, 1.0, 0.45, 0.3, 0.2, 0.15, 0.1)
    margin: float = 0.12
    min_margin: float = 0.06
    last_margin: float = 0.03
    pair_margin: float = 0.15
    dock_margin: float = 0.03
    max_undock: float = 1.2
    dock_speed: float = 0.15
    motion: MotionLimits = field(default_factory=MotionLimits)
    resolution: float = 0.05
    laser_docking: bool = True
    timeout: float = 180.0
    realign_threshold: float = 0.015
    lateral_fix_until: float = 0.25
    admit_every: int = 5
    collision_filter: bool = True
    undock_retries: int = 3

    def __post_init__(self) -> None:
        if not self.approach_distances or not all(
                isinstance(d, (int, float)) and math.isfinite(d) and d > 0 for d in self.approach_distances):
            raise ConfigError(f"approach_distances must be a non-empty tuple of numbers > 0 [m], "
                              f"got {self.approach_distances!r}")
        for name in ("margin", "min_margin", "last_margin", "pair_margin", "dock_margin", "max_undock", "dock_speed",
                     "resolution", "timeout", "lateral_fix_until", "realign_threshold"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError(f"ApproachConfig.{name} must be a finite number > 0, got {value!r}")
        if isinstance(self.undock_retries, bool) or not (isinstance(self.undock_retries, int)
                                                          and self.undock_retries >= 0):
            raise ConfigError(f"ApproachConfig.undock_retries must be an integer >= 0, got {self.undock_retries!r}")
        if not (isinstance(self.admit_every, int) and self.admit_every >= 1):
            raise ConfigError(f"ApproachConfig.admit_every must be an integer >= 1, got {self.admit_every!r}")
        if not isinstance(self.collision_filter, bool):
            raise ConfigError(f"ApproachConfig.collision_filter must be a bool, got {self.collision_filter!r}")


def approach_point(pushing_pose, distance: float) -> np.ndarray:
    """The point ``distance`` [m] out from a pushing pose (x, y, yaw) along the face normal."""
    x, y, yaw = (float(v) for v in pushing_pose)
    return np.array([x - distance * math.cos(yaw), y - distance * math.sin(yaw)])


@dataclass
class RobotPlan:
    """One robot's planned approach.

    Attributes:
        path: Corners (k, 2) from the robot's position to the approach pose [m].
        target: The pushing pose (x, y, yaw) [m, rad].
        approach: The approach pose's position (x, y) [m].
        tight: The approach pose has no room to turn freely: the robot reaches it on a straight leg and turns
            there only through the angle that was checked (no sideways step).
    """

    path: np.ndarray
    target: np.ndarray
    approach: np.ndarray
    tight: bool = False

    @property
    def corridor(self) -> np.ndarray:
        """The whole route (k + 1, 2), docking leg included [m]."""
        return np.vstack([self.path, self.target[:2]])


class _Observe:
    """Stand still at the approach pose until the laser has looked at the face (a few control steps at most)."""

    def __init__(self, patience: int = 5):
        self.done = False
        self.patience = patience

    def step(self, pose) -> tuple[float, float]:
        del pose
        self.patience -= 1
        self.done = self.done or self.patience <= 0
        return 0.0, 0.0


class _Mover:
    def __init__(self):
        self.queue: list = []
        self.dock: Leg | None = None
        self.align: Turn | None = None  # the last turn onto the face, aimed by the laser
        self.observe: _Observe | None = None  # the look at the face from the approach pose
        self.tight = False  # no sideways step at the approach pose
        self.state = "undock"  # undock, waiting, moving, parked, docked, failed
        self.transit: list = []  # the travel legs, whose twists pass through the collision filter


class TeamApproach:
    """Plans and runs the approach of the whole team, one control step at a time.

    Args:
        footprints: One ``Footprint`` per robot.
        arena_half: Half the arena's side [m].
        config: Approach settings.
        lasers: One ``LaserMount`` per robot (None: dock on dead reckoning).
        standoff: Gap between the bumper and the face at the pushing pose [m].
        dt: The control period [s]; the collision filter needs it (None: no filter).
    """

    def __init__(self, footprints: list[Footprint], arena_half: float, config: ApproachConfig | None = None,
                 lasers: list[LaserMount] | None = None, standoff: float = 0.05, dt: float | None = None):
        self.footprints = list(footprints)
        self.config = config or ApproachConfig()
        self.arena_half = float(arena_half)
        self.lasers = lasers
        self.standoff = float(standoff)
        self.face_spans: dict = {}
        self.fallbacks: dict = {}
        self.fell_back: set[int] = set()
        self.planner = GridPlanner(arena_half, self.config.resolution)
        self._movers: dict[int, _Mover] = {}
        self._order: list[int] = []
        self._undocking = False
        self._retries = 0
        self._steps = 0
        self.launches = 0
        self.dt = dt
        self._views = None
        self.filter = (CollisionFilter(self.footprints, self.arena_half, dt)
                       if self.config.collision_filter and dt is not None else None)

    # --- set-up --------------------------------------------------------------------------------------------

    def start(self, targets: dict[int, np.ndarray], order, box_rect, obstacles, views, face_spans=None,
              fallbacks=None) -> None:
        """Begin the approach.

        Args:
            targets: Pushing pose (x, y, yaw) of each moving robot, by robot index.
            order: Robot indices in priority order (the team's decision order).
            box_rect: The box as an oriented rectangle (cx, cy, yaw, half_length, half_width) [m, rad].
            obstacles: (k, 3) discs (x, y, radius) [m] the robots know of.
            views: (n, n, 3) poses: row i holds what robot i believes of every robot's pose.
            face_spans: Per moving robot, the (right, left) offsets of its face's ends from its contact point
                along the face toward the robot's left [m] (``dock_target``); None: no sideways fix.
            fallbacks: Per moving robot, a (pushing pose, face span) to go to instead where its target proves
                unreachable (the location it came from); ``fell_back`` then holds it. None: none.
        """
        self.face_spans = dict(face_spans or {})
        self.fallbacks = dict(fallbacks or {})
        self.fell_back: set[int] = set()
        self.targets = {int(i): np.asarray(p, dtype=float) for i, p in targets.items()}
        self._order = [int(i) for i in order if int(i) in self.targets]
        self.box_rect = np.asarray(box_rect, dtype=float)
        self.obstacles = np.asarray(obstacles, dtype=float).reshape(-1, 3)
        self._refused: set[tuple] = set()
        self._planned: dict[tuple, RobotPlan] = {}
        if self.filter is not None and len(self.obstacles) > self.filter.config.max_obstacles:
            self.filter = CollisionFilter(self.footprints, self.arena_half, self.dt,
                                          replace(self.filter.config, max_obstacles=len(self.obstacles)))
        self._movers = {i: _Mover() for i in self._order}
        self.launches = 0
        self._steps = 0
        self._undocking = True
        self._retries = 0
        self._yield_to: dict[int, int] = {}  # robot that made way -> the robot it waits for
        self._undock_all(self._order, views)

    def _undock_all(self, robots, views) -> bool:
        """Plan the undocking of ``robots`` in priority order: each one's swept footprint keeps clear of where
        the robots before it will sweep as they back out at the same time. Returns whether any will move."""
        swept: list[np.ndarray] = []
        moved = False
        for i in robots:
            legs = self._undock(i, views[i], swept)
            self._movers[i].queue = legs
            for leg in legs:
                moved = True
                for t in np.linspace(0.0, 1.0, max(2, int(np.linalg.norm(leg.end - leg.start) / 0.05) + 1)):
                    swept.append(rectangle((*(leg.start + t * (leg.end - leg.start)), views[i][i][2]),
                                           self.footprints[i]))
        return moved

    def update_obstacles(self, obstacles) -> list[int]:
        """Take in the obstacles known now (k, 3) discs [m]: a robot whose remaining travel legs come closer to
        a newly known one than its disc and the smallest margin stops and plans again (an obstacle that the lasers
        find during the approach). Returns the robots that stopped."""
        obstacles = np.asarray(obstacles, dtype=float).reshape(-1, 3)
        if obstacles.shape == self.obstacles.shape and np.array_equal(obstacles, self.obstacles):
            return []
        self.obstacles = obstacles
        if self.filter is not None and len(obstacles) > self.filter.config.max_obstacles:
            self.filter = CollisionFilter(self.footprints, self.arena_half, self.dt,
                                          replace(self.filter.config, max_obstacles=len(obstacles)))
        scene = Scene(self.arena_half, obstacles[obstacles[:, 2] > 0], [])
        stopped = []
        for i, mover in self._movers.items():
            legs = [m for m in mover.queue if any(m is leg for leg in mover.transit)]
            if mover.state != "moving" or not legs:
                continue
            need = self.footprints[i].radius + min(self.config.min_margin, self.config.last_margin)
            if not all(segment_clear(scene, leg.start, leg.end, need) for leg in legs):
                mover.queue, mover.transit, mover.dock = [], [], None
                mover.state = "waiting"
                stopped.append(i)
        return stopped

    @property
    def finished(self) -> bool:
        return all(m.state in ("docked", "failed") for m in self._movers.values())

    def docked(self, i: int) -> bool:
        return i in self._movers and self._movers[i].state == "docked"

    def phase(self, i: int) -> str:
        """What robot ``i`` is doing now, in words: ``kept`` (not moving this step), ``undock``, ``travel``,
        ``turn`` (to the face at the approach pose), ``observe``, ``sidestep`` (onto the laser's docking line),
        ``dock``, ``square`` (the last turn onto the face), ``park`` (out of another's way), or its state where
        it has nothing left to drive (``waiting``, ``parked``, ``docked``, ``failed``)."""
        mover = self._movers.get(int(i))
        if mover is None:
            return "kept"
        if not mover.queue:
            return mover.state
        head = mover.queue[0]
        if head is mover.dock:
            return "dock"
        if head is mover.align:
            return "square"
        if head is mover.observe:
            return "observe"
        if any(head is leg for leg in mover.transit):
            return "travel" if mover.dock is not None else "park"
        if mover.state in ("undock", "waiting"):
            return "undock"
        if isinstance(head, Turn) and mover.observe is not None and not mover.observe.done:
            return "turn"
        return "sidestep"

    def give_up(self) -> None:
        """Stop every robot that has not docked (the approach timed out): they count as failed."""
        for m in self._movers.values():
            if m.state != "docked":
                m.state, m.queue, m.dock = "failed", [], None

    def _scene(self, i: int, view, box: bool = True, skip=()) -> Scene:
        rects = [self.box_rect] if box else []
        rects += [rectangle(view[j], self.footprints[j]) for j in range(len(view)) if j != i and j not in skip]
        return Scene(self.arena_half, self.obstacles, rects)

    def _undock(self, i: int, view, swept=()) -> list:
        """Back out (or drive out) straight until the robot may turn: its disc clear of the box, the obstacles
        and the walls by the margin, and not overlapping a peer's footprint; ``swept``: footprints (k, 5) that
        robots backing out at the same time will pass through, kept clear like the peers."""
        cfg, fp = self.config, self.footprints[i]
        static, others = self._scene(i, view, skip=range(len(view))), self._scene(i, view, box=False)
        if len(swept):
            others = Scene(self.arena_half, others.discs, np.vstack([others.rectangles, np.asarray(swept)]))
        pose = np.asarray(view[i], dtype=float)

        def turnable(q) -> bool:
            q = np.asarray(q)[None, :2]
            return bool(static.clearance(q)[0] >= fp.radius + cfg.margin and others.clearance(q)[0] >= fp.radius)

        if turnable(pose):
            return []
        heading = np.array([math.cos(pose[2]), math.sin(pose[2])])
        farthest = (-1.0, 0.0)
        box_only = Scene(self.arena_half, (), [self.box_rect])
        # A robot that has just pushed touches the box: backing away it must not come closer than it is.
        box_need = min(cfg.dock_margin, box_only.rectangle_clearance(rectangle(pose, fp))) - 1e-6
        # Likewise a robot the push left against a peer backs out as long as it comes no closer to it.
        peer_need = min(cfg.dock_margin, others.rectangle_clearance(rectangle(pose, fp))) - 1e-6
        for sign in (-1.0, 1.0):
            for s in np.arange(0.05, cfg.max_undock + 1e-9, 0.05):
                q = pose[:2] + sign * s * heading
                rect = rectangle((*q, pose[2]), fp)
                if others.rectangle_clearance(rect) < peer_need or box_only.rectangle_clearance(rect) < box_need:
                    break
                if sign < 0 and s > farthest[1]:
                    farthest = (sign, s)
                if turnable(q):
                    return [Leg(pose[:2], q, cfg.motion, reverse=sign < 0)]
        if farthest[1] == 0.0:
            return []
        end = pose[:2] + farthest[0] * farthest[1] * heading
        return [Leg(pose[:2], end, cfg.motion, reverse=True)]

    # --- planning ------------------------------------------------------------------------------------------

    def plan(self, i: int, view, skip=(), tight: bool = False) -> RobotPlan | None:
        """Robot ``i``'s approach to its target as it sees the scene in ``view`` (n, 3), ignoring the robots in
        ``skip``; None where it has none. ``tight``: where no approach pose has room to turn freely, try one
        reached on a straight leg (``_tight_plan``; costlier, so only when nothing else moves).

        A refusal is remembered until something it depends on changes (the view, the target, the box, the
        obstacles): a waiting robot asks again every few control steps while it and its peers stand still.
        A plan found is remembered the same way (a robot whose plan crossed a mover's route asks again with the
        same view while the peers' shared poses have not changed): the plan is a function of exactly those
        inputs (the planner's memos only keep values it would compute again), so the copy changes no result."""
        key = (int(i), tuple(sorted(int(k) for k in skip)), bool(tight), np.asarray(view, dtype=float).tobytes(),
               self.targets[i].tobytes(), self.box_rect.tobytes(), self.obstacles.tobytes())
        if key in self._refused:
            return None
        kept = self._planned.get(key)
        if kept is not None:
            return RobotPlan(kept.path.copy(), self.targets[i], kept.approach.copy(), kept.tight)
        plan = self._plan(i, view, skip, tight)
        if plan is None:
            self._refused.add(key)
        else:
            self._planned[key] = RobotPlan(plan.path.copy(), plan.target, plan.approach.copy(), plan.tight)
        return plan

    def _plan(self, i: int, view, skip, tight: bool) -> RobotPlan | None:
        cfg, fp = self.config, self.footprints[i]
        target = self.targets[i]
        scene = self._scene(i, view, skip=skip)
        free_of_box = self._scene(i, view, box=False, skip=skip)
        start = np.asarray(view[i][:2], dtype=float)
        swept_ok: dict[float, bool] = {}

        def dock_clear(d: float) -> bool:  # the docking leg from distance d, footprint swept (cached)
            if d not in swept_ok:
                a = approach_point(target, d)
                steps = np.linspace(0.0, 1.0, max(2, int(d / 0.02) + 1))
                poses = np.column_stack([a + steps[:, None] * (target[:2] - a), np.full(len(steps), target[2])])
                swept_ok[d] = bool(free_of_box.rectangles_clearance(rectangles(poses, fp)).min() >= cfg.dock_margin)
            return swept_ok[d]

        for margin in dict.fromkeys((cfg.margin, cfg.min_margin, cfg.last_margin)):  # the most there is room for
            for d in cfg.approach_distances:
                a = approach_point(target, d)
                if scene.clearance(a[None])[0] < fp.radius + margin or not dock_clear(d):
                    continue
                path = self.planner.plan(scene, start, a, fp.radius + margin)
                if path is not None:
                    return RobotPlan(path, target, a)
        if not tight:
            return None
        return self._tight_plan(i, scene, start, target, [d for d in sorted(cfg.approach_distances) if dock_clear(d)])

    def _tight_plan(self, i: int, scene: Scene, start, target, distances) -> RobotPlan | None:
        """Where no approach pose leaves room to turn freely (a docked peer beside it and an obstacle behind),
        reach one on a straight leg from a free pre-approach point and turn there only through the angle
        between that leg and the face normal, every footprint on the way checked against the shapes."""
        cfg, fp = self.config, self.footprints[i]
        need = fp.radius + cfg.min_margin
        for d in distances:
            a = approach_point(target, d)
            best = None
            for bearing in np.radians(np.arange(-80.0, 81.0, 10.0)):  # from the face's normal, pointing out
                for reach in (0.3, 0.45, 0.6):
                    heading = target[2] + bearing  # the leg's heading, arriving at a
                    pre = a - reach * np.array([math.cos(heading), math.sin(heading)])
                    if scene.clearance(pre[None])[0] < need:
                        continue
                    poses = [(*(pre + t * (a - pre)), heading) for t in np.linspace(0.0, 1.0, int(reach / 0.02) + 1)]
                    poses += [(*a, heading - t * bearing) for t in np.linspace(0.0, 1.0, max(2, int(abs(bearing)
                                                                                         / 0.05) + 1))]
                    if scene.rectangles_clearance(rectangles(poses, fp)).min() >= cfg.dock_margin:
                        if best is None or abs(bearing) < best[0]:
                            best = (abs(bearing), pre)
                        break
            if best is None:
                continue
            path = self.planner.plan(scene, start, best[1], need)
            if path is not None:
                return RobotPlan(np.vstack([path, a]), target, a, tight=True)
        return None

    def _legs(self, path) -> list:
        lim = self.config.motion
        out: list = []
        path = [p for k, p in enumerate(path) if k == 0 or np.linalg.norm(p - path[k - 1]) > 0.01]
        for k in range(len(path) - 1):
            a, b = path[k], path[k + 1]
            exit_speed = 0.0
            if k + 2 < len(path):  # a gentle corner ahead: hand over without stopping
                turn = abs(wrap(math.atan2(*(path[k + 2] - b)[::-1]) - math.atan2(*(b - a)[::-1])))
                if turn < math.radians(25.0):
                    exit_speed = lim.speed * math.cos(turn)
            out.append(Leg(a, b, lim, exit_speed=exit_speed))  # a leg turns in place first where needed
        return out

    def _launch(self, i: int, plan: RobotPlan) -> None:
        mover = self._movers[i]
        mover.dock = Leg(plan.approach, plan.target[:2], self.config.motion, speed=self.config.dock_speed)
        mover.align = Turn(plan.target[2], self.config.motion)
        mover.observe = _Observe(patience=5)  # a tight approach looks too: the laser relocalizes it
        mover.tight = plan.tight
        mover.transit = self._legs(plan.path)
        mover.queue = mover.transit + [Turn(plan.target[2], self.config.motion), mover.observe, mover.dock,
                                       mover.align]
        mover.state = "moving"
        self.launches += 1

    def _remaining_route(self, j: int, view) -> np.ndarray:
        """Where moving robot j will still go, as robot-of-``view`` sees it: its pose, then its legs' ends."""
        ends = [m.end for m in self._movers[j].queue if isinstance(m, Leg)]
        return np.vstack([np.asarray(view[j][:2], dtype=float)] + ends)

    def _admit(self, views) -> None:
        """Start every waiting robot, in priority order, whose plan keeps clear of the moving robots' routes;
        break a deadlock when nobody moves and nobody can start."""
        cfg = self.config
        waiting = [i for i in self._order if self._movers[i].state in ("undock", "waiting", "parked")]
        for tight in (False, True):  # a tight approach only where nobody moves and nobody starts otherwise
            for i in waiting:
                if self._movers[i].state == "moving" or self._yielding(i):
                    continue
                moving = [j for j in self._order if self._movers[j].state == "moving"]
                plan = self.plan(i, views[i], tight=tight)
                if plan is None:
                    continue
                r = self.footprints[i].radius
                if not any(polyline_within(plan.corridor, self._remaining_route(j, views[i]),
                                           r + self.footprints[j].radius + cfg.pair_margin) for j in moving):
                    self._launch(i, plan)
            if any(self._movers[j].state == "moving" for j in self._order):
                return
        if waiting:
            remaining = [i for i in waiting if self._movers[i].state != "moving"]
            if not (self._park(remaining, views) or self._undock_again(remaining, views)
                    or self._make_way(remaining, views) or self._fall_back(remaining)):
                for i in waiting:
                    self._movers[i].state = "failed"

    def _yielding(self, i: int) -> bool:
        """Whether robot i made way for a robot that has not started yet (``_make_way``): it waits for it."""
        other = self._yield_to.get(i)
        return other is not None and self._movers[other].state in ("undock", "waiting", "parked")

    def _make_way(self, remaining: list[int], views) -> bool:
        """Where nobody can start, park or back out again, and a robot that docked in this step closes the only
        way of a waiting one (its plan exists without that robot), the docked one backs out of its face and
        waits until the other has started, then docks again; each robot at most once per step. Tried before
        anyone falls back. False if there is no such robot."""
        docked = [k for k in self._order if self._movers[k].state == "docked" and k not in self._yield_to]
        for i in remaining:
            for k in docked:
                if self.plan(i, views[i], skip=(k,)) is None and self.plan(i, views[i], skip=(k,), tight=True) is None:
                    continue
                legs = self._undock(k, views[k])
                if not legs:
                    continue
                mover = self._movers[k]
                mover.queue, mover.state, mover.dock, mover.transit = legs, "waiting", None, []
                self._yield_to[k] = i
                self._undocking = True
                return True
        return False

    def _fall_back(self, remaining: list[int]) -> bool:
        """Send the robots that cannot reach their new location (it lies against a wall or an obstacle, or no
        way leads there) back to the location they came from, where it has one that no robot takes now
        (``start``'s ``fallbacks``). False if none of them has one left."""
        moved = False
        for i in remaining:
            if i in self.fallbacks and i not in self.fell_back:
                pose, span = self.fallbacks[i]
                self.targets[i] = np.asarray(pose, dtype=float)
                if span is not None:
                    self.face_spans[i] = span
                self.fell_back.add(i)
                self._movers[i].state = "waiting"
                moved = True
        return moved

    def _undock_again(self, remaining: list[int], views) -> bool:
        """Where nobody can start and nobody can make way, back the robots that are still too close to turn
        out once more, from where everyone stands now (a peer that backed out first may have freed the way);
        at most ``undock_retries`` times per step. False if none of them could move."""
        if self._retries >= self.config.undock_retries:
            return False
        self._retries += 1
        moved = self._undock_all(remaining, views)
        for i in remaining:
            if self._movers[i].queue:
                self._movers[i].state = "waiting"
        if moved:
            self._undocking = True
        return moved

    def _park(self, remaining: list[int], views) -> bool:
        """Move a robot that blocks another out of its way; False if there is none to move."""
        cfg = self.config
        for first in remaining:
            if self._yielding(first):
                continue
            others = [k for k in remaining if k != first]
            plan = self.plan(first, views[first], skip=others)
            if plan is None:
                continue
            r = self.footprints[first].radius
            blockers = [k for k in others
                        if polyline_within(plan.corridor, views[first][k][:2], r + self.footprints[k].radius
                                           + cfg.pair_margin)]
            for blocker in blockers:
                if self._send_away(blocker, views[blocker], first, plan, remaining):
                    return True
        return False

    def _send_away(self, blocker: int, view, first: int, plan: RobotPlan, remaining: list[int]) -> bool:
        """Drive ``blocker`` to the reachable place nearest it that keeps clear of ``plan``'s route and of
        every remaining robot's target."""
        cfg = self.config
        fp = self.footprints[blocker]
        scene = self._scene(blocker, view)
        routes = [(plan.corridor, self.footprints[first].radius)]
        routes += [(np.array([approach_point(self.targets[k], cfg.approach_distances[0]), self.targets[k][:2]]),
                    self.footprints[k].radius) for k in remaining if k != blocker]
        cells = self.planner.cells
        for margin in dict.fromkeys((cfg.margin, cfg.min_margin)):  # the full margins, else the smaller
            costs, pred = self.planner.reachable(scene, view[blocker][:2], fp.radius + margin)
            ok = np.isfinite(costs)
            for line, radius in routes:
                idx = np.flatnonzero(ok)
                far = points_polyline_distance(cells[idx], line) >= fp.radius + radius + margin + 0.03
                ok[idx[~far]] = False
            if ok.any():
                break
        else:
            return False
        cell = int(np.flatnonzero(ok)[np.argmin(costs[ok])])
        path = self.planner.path_to_cell(scene, view[blocker][:2], cell, pred, fp.radius + margin)
        mover = self._movers[blocker]
        mover.transit = self._legs(path)
        mover.queue, mover.state, mover.dock = list(mover.transit), "moving", None
        self.launches += 1
        return True

    # --- running -------------------------------------------------------------------------------------------

    def step(self, views, lasers=None, fresh=None) -> dict[int, tuple[float, float]]:
        """The twist (v [m/s], ω [rad/s]) each moving robot requests this control step.

        Args:
            views: (n, n, 3) poses: row i is robot i's belief; its own pose estimate is ``views[i][i]``.
            lasers: Per robot, its latest laser scan (n_beams,) [m], or None.
            fresh: Per robot, whether its scan is new this control step.
        """
        self._steps += 1
        self._views = views
        if self._undocking:
            if all(not self._movers[i].queue for i in self._order):
                self._undocking = False
                self._admit(views)
        else:
            arrived = False
            for mover in self._movers.values():
                if mover.state == "moving" and not mover.queue:
                    mover.state = "docked" if mover.dock is not None else "parked"
                    arrived = True
            if not self.finished and (arrived or self._steps % self.config.admit_every == 0):
                self._admit(views)
        out, transit = {}, []
        for i, mover in self._movers.items():
            if not mover.queue:
                out[i] = (0.0, 0.0)
                continue
            pose = np.asarray(views[i][i], dtype=float)
            maneuver = mover.queue[0]
            if (self.lasers is not None and self.config.laser_docking and lasers is not None
                    and fresh is not None and fresh[i]):
                if maneuver is mover.dock:
                    self._fix_dock(i, mover, pose, lasers[i])
                elif maneuver is mover.observe:
                    self._realign(i, mover, pose, lasers[i])
                    maneuver.done = True
            out[i] = maneuver.step(pose)
            # A turn in place (v = 0) stays within the disc the plan cleared and is not filtered: a footprint
            # corner swinging inside the filter's margin would block the turn for good.
            if out[i][0] != 0.0 and any(maneuver is leg for leg in mover.transit):
                transit.append(i)
            if maneuver.done:
                mover.queue.pop(0)
        if self.filter is not None and transit:
            poses = np.array([views[j][j] for j in range(len(self.footprints))], dtype=float)
            discs = self.obstacles[self.obstacles[:, 2] > 0]
            out.update(self.filter.filter(poses, {i: out[i] for i in transit}, self.box_rect, discs))
        return out

    def _realign(self, i: int, mover: _Mover, pose, ranges) -> None:
        """From the approach pose, step sideways onto the docking line the laser sees, where the robot stands
        more than ``realign_threshold`` off it (the dead-reckoned pose drifts sideways on a long route)."""
        self._fix_dock(i, mover, pose, ranges)
        dock = mover.dock
        direction = math.atan2(*(dock.end - dock.start)[::-1])
        n = np.array([math.cos(direction), math.sin(direction)])
        here = np.asarray(pose[:2], dtype=float)
        on_line = dock.end - float((dock.end - here) @ n) * n  # the docking line's point abreast of the robot
        offset = float(np.linalg.norm(on_line - here))
        if (self.config.realign_threshold < offset <= _MAX_SIDESTEP and not mover.tight
                and self._sidestep_clear(i, here, on_line)):
            lim = self.config.motion
            k = mover.queue.index(dock)
            mover.queue[k:k] = [Leg(here, on_line, lim, speed=self.config.dock_speed), Turn(direction, lim)]

    def _sidestep_clear(self, i: int, here, on_line) -> bool:
        """Whether a sidestep from ``here`` onto the docking line at ``on_line`` (a turn in place at each end)
        keeps the robot's disc ``min_margin`` from everything it knows of, the peers waiting nearby included (their
        shared poses can be several centimetres off, and the turns swing the footprint's corners round the disc)."""
        if self._views is None:
            return False
        scene = self._scene(i, self._views[i])
        return segment_clear(scene, here, on_line, self.footprints[i].radius + self.config.min_margin)

    def _fix_dock(self, i: int, mover: _Mover, pose, ranges) -> None:
        """Re-aim the docking leg and the last turn on the face the laser sees, where the fix agrees with the
        plan. The sideways place is taken from a corner only while more than ``lateral_fix_until`` is left, so
        that the robot has room to steer onto the new line and meets the face square."""
        dock = mover.dock
        fix = fit_face(ranges, self.lasers[i])
        if fix is None or abs(fix.normal) > math.radians(15.0):
            return
        stand_off = self.footprints[i].front + self.standoff
        span = self.face_spans.get(i)
        early = dock.remaining(pose) > self.config.lateral_fix_until
        ends = face_ends(ranges, self.lasers[i], fix) if span is not None and early else (None, None)
        target, normal, left = dock_target(fix, ends, span if span is not None else (0.0, 0.0), stand_off)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        direction = wrap(float(pose[2]) + normal)
        n = np.array([math.cos(direction), math.sin(direction)])
        planned = dock.end - pose[:2]
        if abs(left - float(planned @ n)) > 0.15:
            return
        mover.align.heading = direction
        if target is not None:
            world = pose[:2] + np.array([c * target[0] - s * target[1], s * target[0] + c * target[1]])
            if np.linalg.norm(world - dock.end) <= _SIDEWAYS_TRUST:
                dock.retarget(world, direction)
                return
        dock.retarget(pose[:2] + left * n + (planned - (planned @ n) * n), direction)
