"""One decision step of the MuJoCo world at wheel level: approach, synchronization, push.

``DecisionStepExecutor`` carries out the team's chosen pushing locations through the dm_env interface
(``env.step`` with one wheel command per robot) and reports what happened. It reads the robots' own
observations only (``pose_estimate``, ``peer_pose_estimates``, ``laser``); the box pose and the obstacles come
from the caller (ground truth or a perception estimate, the caller's choice).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sqkf.errors import ConfigError
from tasks.mujoco.control.approach import ApproachConfig, TeamApproach
from tasks.mujoco.control.docking import dock_target, face_ends, fit_face, laser_mount
from tasks.mujoco.control.geometry import Scene, footprint_of
from tasks.mujoco.control.maneuvers import wrap
from tasks.mujoco.control.push import PushController
from tasks.mujoco.control.substitution import substitute_locations
from tasks.mujoco.control.synchronization import PushSynchronizer
from tasks.mujoco.control.wall_fix import wall_correction
from tasks.mujoco.control.wheel_velocity import AccelerationLimits, WheelVelocityController, drive_geometry

__all__ = ["ExecutorConfig", "StepReport", "DecisionStepExecutor"]

_MAX_RELOCALIZATION = 1.5  # a laser fix that moves an estimate farther than this is not trusted [m]
_OBSTACLE_EVERY = 5  # control steps between looks at the obstacles known now during the approach
_MAX_SLIDE = 0.5  # a corner that puts a pushing robot farther than this along its face is a misreading [m]
# A robot whose push lost its face keeps its location only within this offset along the face [m] and heading
# to its pushing pose [rad]; a push from farther along meets the face's end again at once.
_LOST_KEEP = (0.1, math.radians(10.0))
#: At the approach pose, a face fix that moves an estimate farther than this is not trusted: placed along the
#: face by the corners, and by the face's distance only [m].
_APPROACH_FIX = 0.4
_APPROACH_DISTANCE_FIX = 0.3
#: At the approach pose the corners place a robot along its face where both are seen and the contact points
#: they give agree within this; the corner nearer straight ahead then places it [m].
_APPROACH_BOTH = 0.06


@dataclass(frozen=True)
class ExecutorConfig:
    """Settings of a decision step (all chosen).

    Attributes:
        approach: Approach settings.
        acceleration: ARIA-like acceleration limits of every motion command.
        sync_timeout: Time from the step's start after which a docked robot stops waiting for its peers [s]
            (beyond the approach's own timeout, after which robots that have not docked give up).
        push_duration: How long each robot pushes [s].
        push_speed: Push speed [m/s].
        push_guard: End the push early for a robot that has lost its face (``PushController``'s guard). Off by
            default: it keeps the robots square on their faces, but the box moves less and the paper's
            experiment succeeded less often with it (README).
        keep_tolerance: A robot that keeps its location but stands farther than this from its pushing pose
            (position [m], heading [rad]) drives there like a moving robot.
        substitute: A robot whose chosen location has no room for it (against a wall or a known obstacle)
            pushes from its current or the nearest free location instead (``substitution``).
        wall_relocalization: Correct each robot's position estimate across the arena walls its laser sees,
            on every fresh scan (``wall_fix``).
    """

    approach: ApproachConfig = field(default_factory=ApproachConfig)
    acceleration: AccelerationLimits = field(default_factory=AccelerationLimits)
    sync_timeout: float = 200.0
    push_duration: float = 4.0
    push_speed: float = 0.3
    push_guard: bool = False
    keep_tolerance: tuple[float, float] = (0.15, math.radians(10.0))
    substitute: bool = True
    wall_relocalization: bool = True


@dataclass
class StepReport:
    """What one decision step did, per robot where it is a list.

    Attributes:
        moved: Whether each robot drove to a new location.
        docked: Whether each robot reached its face (robots that kept their place count as docked).
        approach_time: Time from the step's start until each robot docked [s] (0 for robots that kept their
            place, the time it gave up otherwise).
        path_length: Distance each robot drove during the approach, from its own pose estimates [m].
        synchronized: Whether each robot started its push with everyone in place (False: after the timeout,
            or it never pushed).
        pushed: Whether each robot pushed.
        duration: Simulated duration of the whole step [s].
        approach_duration: Simulated time until the last push began [s].
        launches: Number of routes driven (to a face, or out of another robot's way).
        timestep: The environment's last time step.
        locations: The location each robot stands at after the step (its chosen one, or the one it pushed
            from instead, see ``fell_back``).
        fell_back: Whether each robot pushed elsewhere than it chose: its location had no room for it
            (``substitution``), or proved unreachable and it went back to the one it came from
            (``TeamApproach.start``).
    """

    moved: list[bool]
    docked: list[bool]
    approach_time: list[float]
    path_length: list[float]
    synchronized: list[bool]
    pushed: list[bool]
    duration: float
    approach_duration: float
    launches: int
    timestep: object = None
    locations: list[int] = field(default_factory=list)
    fell_back: list[bool] = field(default_factory=list)


def _clock(approach_time: list, targets, ready, gave_up, t: float) -> None:
    """Note in ``approach_time`` when each moving robot docked or gave up (time ``t`` [s]); a robot that is not
    docked (yet, or again: it made way for a peer) has none."""
    for i in targets:
        if not ready[i] and not gave_up[i]:
            approach_time[i] = 0.0
        elif approach_time[i] == 0.0:
            approach_time[i] = t


class DecisionStepExecutor:
    """Runs decision steps of one environment.

    Args:
        env: The MuJoCo world's environment (``tasks.mujoco.make_env``), already reset.
        config: Settings.
        timestep: The time step ``env.reset()`` returned (None: the first step begins with one idle control
            step to read the robots' observations).
    """

    def __init__(self, env, config: ExecutorConfig | None = None, timestep=None):
        self.env = env
        self.config = config or ExecutorConfig()
        task, physics = env.task, env.physics
        self.n = len(task.robots)
        self.dt = float(task.control_timestep)
        self.footprints = [footprint_of(physics, rb) for rb in task.robots]
        max_range = float(getattr(getattr(task.config, "sensing", None), "laser_max_range", 1.5))
        self.lasers = [laser_mount(physics, rb, max_range) for rb in task.robots]
        self.n_locations = len(task.config.definition.pushing_locations)
        motion = self.config.approach.motion
        self.wheels = []
        for i in range(self.n):
            geometry = drive_geometry(task, i)
            top = geometry.max_wheel_speed * geometry.wheel_radius
            self.wheels.append(WheelVelocityController(
                geometry, self.dt, max(top, 1e-3), max(motion.turn_rate, 1e-3), self.config.acceleration))
        d = task.config.definition
        self.arena_half = d.arena_size / 2
        self.box_half = (d.box_length / 2, d.box_width / 2)
        standoff = self._standoff = float(getattr(task.config, "robot_standoff", 0.05))
        self.approach = TeamApproach(self.footprints, self.arena_half, self.config.approach, self.lasers, standoff,
                                     dt=self.dt)
        self.sync = PushSynchronizer(self.n, self.config.sync_timeout)
        self.locations: list[int] | None = None
        self._exact = getattr(task.config, "localization", None) == "ground_truth"
        self._box_rect = None
        self._timestep = None
        #: The last decision step's push controllers, one per robot (empty before the first step).
        self.pushes: list[PushController] = []
        self.reset(timestep)

    def reset(self, timestep=None) -> None:
        """Start over after ``env.reset()``: the robots stand at the episode's start locations again.

        Args:
            timestep: The time step ``env.reset()`` returned, or None.
        """
        params = getattr(self.env.task, "episode_parameters", {}) or {}
        self.locations = [int(x) for x in params["pushing_locations"]] if "pushing_locations" in params else None
        self._timestep = timestep
        #: (n, 2) shift of each robot's position estimate from its last relocalization [m].
        self.corrections = np.zeros((self.n, 2))
        #: Whether each robot stands at the face of its location (it docked, or it starts there).
        self.at_face = np.ones(self.n, dtype=bool)
        #: Whether each robot's last push ended early, its face lost (``PushController.lost``): where it keeps
        #: its location it approaches it again unless it stands square in front of it (``_LOST_KEEP``).
        self.lost_face = np.zeros(self.n, dtype=bool)

    # --- observations --------------------------------------------------------------------------------------

    def views(self, observation) -> np.ndarray:
        """(n, n, 3): row i is robot i's belief of every robot's pose (its own estimate and its peers' shared
        ones), each with that robot's position correction (``relocalize``) applied."""
        out = np.zeros((self.n, self.n, 3))
        for i, obs in enumerate(observation):
            peers = np.asarray(obs["peer_pose_estimates"], dtype=float).reshape(-1, 3)
            others = [j for j in range(self.n) if j != i]
            out[i, others] = peers
            out[i, i] = np.asarray(obs["pose_estimate"], dtype=float)
        out[:, :, :2] += self.corrections[None]
        return out

    def relocalize(self, observation, box) -> np.ndarray:
        """Correct the position estimate of each robot that stands at its face, from what its laser sees.

        After a push a robot's dead-reckoned pose can be far off (pushed back by a stronger push from the
        other side, its wheels spin in place). Standing at the face of its last location, it sees the face:
        the face's line gives its distance and heading to it and, where both corners are seen and agree
        within 2 cm, its place along it, which, with the box pose estimate, give its position (a single corner
        seen from this close, at a grazing angle, can be a peer's edge or off by several centimetres). The
        correction (a shift of its estimate, the heading left to the compass-aided dead reckoning) holds until
        the next relocalization; the robots share corrected poses.

        Returns:
            (n,) the size of each robot's correction this time [m] (0 where it could not relocalize).
        """
        changed = np.zeros(self.n)
        if self.locations is None or self._exact:
            return changed  # exact poses need no fix
        fp_reach = [fp.front + 0.6 for fp in self.footprints]
        for i, obs in enumerate(observation):
            if not self.at_face[i]:
                continue
            new, _ = self._face_correction(i, np.asarray(obs["laser"], dtype=float),
                                           np.asarray(obs["pose_estimate"], dtype=float), box, self.locations[i],
                                           fp_reach[i], both=0.02)
            if new is None or np.linalg.norm(new - self.corrections[i]) > _MAX_RELOCALIZATION:
                continue
            changed[i] = float(np.linalg.norm(new - self.corrections[i]))
            self.corrections[i] = new
        return changed

    def _face_correction(self, i: int, ranges, estimate, box, location: int, reach: float, both: float,
                         nearest: bool = False):
        """The position correction (2,) [m] of robot i (whose raw estimate is ``estimate``) from the face of
        ``location`` its laser sees ahead, and whether the corners placed it along the face; (None, False) where
        it sees no face (farther than ``reach`` [m], or turned more than 30° from it).

        The face's line gives the robot's distance to it and its heading relative to it; where both corners are
        seen and the contact points they give agree within ``both`` [m], they give its place along the face,
        and with the box pose estimate, its position. Without both corners only the distance is taken, the
        place along the face as estimated."""
        fix = fit_face(ranges, self.lasers[i])
        if fix is None or abs(fix.normal) > math.radians(30.0) or fix.distance > reach:
            return None, False
        p = self.env.task.config.definition.pushing_locations[int(location)]
        c, s = math.cos(box[2]), math.sin(box[2])
        contact = box[:2] + np.array([c * p.contact[0] - s * p.contact[1], s * p.contact[0] + c * p.contact[1]])
        psi = box[2] + math.atan2(p.normal[1], p.normal[0])  # the push direction in the world
        n = np.array([math.cos(psi), math.sin(psi)])
        heading = wrap(psi - fix.normal)
        target, _, _ = dock_target(fix, face_ends(ranges, self.lasers[i], fix), self.face_span(location), 0.0,
                                   both=both, nearest=nearest)
        raw = np.asarray(estimate, dtype=float)[:2]
        if target is not None:
            ch, sh = math.cos(heading), math.sin(heading)
            position = contact - np.array([ch * target[0] - sh * target[1], sh * target[0] + ch * target[1]])
        else:  # no corner: the distance to the face only, the place along it as estimated
            tangent = np.array([-n[1], n[0]])
            along = float((raw + self.corrections[i] - contact) @ tangent)
            position = contact - fix.distance * n + along * tangent
        return position - raw, target is not None

    def _check(self, locations, box_pose, obstacles, order):
        if len(locations) != self.n:
            raise ConfigError(f"need one pushing location per robot ({self.n}), got {len(locations)}")
        for loc in locations:
            if not (isinstance(loc, (int, np.integer)) and 0 <= int(loc) < self.n_locations):
                raise ConfigError(f"unknown pushing location {loc!r}; accepted: 0..{self.n_locations - 1}")
        if len(set(int(x) for x in locations)) != len(locations):
            raise ConfigError(f"pushing locations must be distinct, got {list(locations)}")
        box = np.asarray(box_pose, dtype=float)
        if box.shape != (3,) or not np.all(np.isfinite(box)):
            raise ConfigError(f"box_pose must be a finite (x [m], y [m], yaw [rad]), got {box_pose!r}")
        obs = np.asarray(obstacles, dtype=float).reshape(-1, 3) if len(obstacles) else np.zeros((0, 3))
        if not np.all(np.isfinite(obs)) or np.any(obs[:, 2] < 0):
            raise ConfigError("obstacles must be finite (x [m], y [m], radius >= 0 [m]) discs")
        order = list(range(self.n)) if order is None else [int(i) for i in order]
        if sorted(order) != list(range(self.n)):
            raise ConfigError(f"order must be a permutation of 0..{self.n - 1}, got {order!r}")
        return [int(x) for x in locations], box, obs, order

    # --- a decision step -----------------------------------------------------------------------------------

    def approach_step(self, locations, box_pose, obstacles=(), order=None, on_step=None) -> StepReport:
        """Approach and dock only (no push): what ``execute`` does before the robots push."""
        return self._run(locations, box_pose, obstacles, order, push=False, on_step=on_step)

    def execute(self, locations, box_pose, obstacles=(), order=None, on_step=None,
                live_obstacles=None) -> StepReport:
        """Carry out one decision step: approach, synchronization, push.

        Args:
            locations: The pushing location (0..5) each robot chose, in robot order.
            box_pose: The box pose estimate (x [m], y [m], yaw [rad]).
            obstacles: Obstacles the robots know of, (k, 3) discs (x, y, radius) [m].
            order: Robot indices in the team's decision order (the approach's priority); None: 0..n-1.
            on_step: Called with the time step after every control step (for recording).
            live_obstacles: Called without arguments every few control steps, it returns the obstacles known
                now (k, 3); a robot whose route meets one found during the approach plans again. None: the
                obstacles known at the step's start only.
        """
        return self._run(locations, box_pose, obstacles, order, push=True, on_step=on_step,
                         live_obstacles=live_obstacles)

    def face_span(self, location: int) -> tuple[float, float]:
        """The (right, left) offsets [m] of the face's ends from pushing location ``location``'s contact point,
        along the face toward the left of a robot that pushes there."""
        p = self.env.task.config.definition.pushing_locations[int(location)]
        (cx, cy), (nx, ny) = p.contact, p.normal
        lx, ly = -ny, nx
        hx, hy = self.box_half
        if abs(lx) > abs(ly):
            ends = ((-hx - cx) / lx, (hx - cx) / lx)
        else:
            ends = ((-hy - cy) / ly, (hy - cy) / ly)
        return min(ends), max(ends)

    def _movers(self, locations, box, views) -> dict[int, np.ndarray]:
        task = self.env.task
        targets = {}
        pos_tol, yaw_tol = self.config.keep_tolerance
        for i, loc in enumerate(locations):
            target = np.array(task.pushing_pose(box, i, loc), dtype=float)
            if self.locations is not None and self.locations[i] == loc:
                own = views[i, i]
                off, turned = own[:2] - target[:2], abs(wrap(own[2] - target[2]))
                if self.lost_face[i]:  # backed off its face: keeps only where it stands square in front of it
                    along = abs(float(off @ (-math.sin(target[2]), math.cos(target[2]))))
                    if along <= _LOST_KEEP[0] and turned <= _LOST_KEEP[1] and np.hypot(*off) <= pos_tol:
                        continue
                elif np.hypot(*off) <= pos_tol and turned <= yaw_tol:
                    continue
            targets[i] = target
        return targets

    def _run(self, locations, box_pose, obstacles, order, push: bool, on_step, live_obstacles=None) -> StepReport:
        locations, box, obstacles, order = self._check(locations, box_pose, obstacles, order)
        env, cfg = self.env, self.config
        if self._timestep is None:
            self._timestep = env.step([np.zeros(2) for _ in range(self.n)])
        self.relocalize(self._timestep.observation, box)
        views = self.views(self._timestep.observation)
        targets, substituted, back_to = self._begin(locations, box, obstacles, order, views)
        self.sync.reset()
        pushes = self.pushes = [PushController(cfg.push_duration, cfg.push_speed, guard=cfg.push_guard)
                                for _ in range(self.n)]
        for w in self.wheels:
            w.reset()
        approach_time = [0.0] * self.n
        path = np.zeros(self.n)
        last_scan = [None] * self.n
        last_pose = views[np.arange(self.n), np.arange(self.n)].copy()
        t, approach_end, steps = 0.0, None, 0
        while True:
            obs = self._timestep.observation
            views = self.views(obs)
            own = views[np.arange(self.n), np.arange(self.n)]
            path += np.hypot(*(own[:, :2] - last_pose[:, :2]).T) * [p.heading is None for p in pushes]
            last_pose = own.copy()
            lasers = [np.asarray(o["laser"], dtype=float) for o in obs]
            fresh = [last_scan[i] is None or not np.array_equal(lasers[i], last_scan[i]) for i in range(self.n)]
            last_scan = lasers
            self._fix_from_walls(lasers, fresh, views)
            steps += 1
            if live_obstacles is not None and steps % _OBSTACLE_EVERY == 0 and not self.approach.finished:
                self.approach.update_obstacles(live_obstacles())
            if t >= cfg.approach.timeout and not self.approach.finished:
                self.approach.give_up()
            if self._fix_at_approach(lasers, fresh, views, box, locations):
                views = self.views(obs)
                own = views[np.arange(self.n), np.arange(self.n)]
                last_pose = own.copy()
            twists = self.approach.step(views, lasers, fresh)
            ready = np.array([i not in targets or self.approach.docked(i) for i in range(self.n)])
            gave_up = np.array([i in targets and not self.approach.docked(i) and self.approach.finished
                                for i in range(self.n)])
            _clock(approach_time, targets, ready, gave_up, t)
            if self.approach.finished and not push:
                break
            if push:
                for i in np.flatnonzero(self.sync.update(t, ready, gave_up)):
                    pushes[i].start(own[i])
                    approach_end = t
                if self.approach.finished and all(p.done for i, p in enumerate(pushes) if self.sync.started[i]):
                    break
            for i in self.approach.fell_back:
                locations[i] = back_to[i]
            for i in range(self.n):
                if pushes[i].pushing and fresh[i]:
                    self._track_face(i, pushes[i], own[i], lasers[i], locations[i])
            self._timestep = env.step(self._commands(pushes, own, twists))
            t += self.dt
            if on_step is not None:
                on_step(self._timestep)
            if self._timestep.last():
                break
        t += self._settle() * self.dt
        self.locations = locations
        self.at_face = np.array([i not in targets or self.approach.docked(i) for i in range(self.n)])
        self.lost_face = np.array([p.lost is not None for p in pushes])
        docked = [bool(r) for r in self.at_face]
        return StepReport(
            moved=[i in targets for i in range(self.n)], docked=docked, approach_time=approach_time,
            path_length=[float(x) for x in path],
            synchronized=[bool(self.sync.started[i] and not self.sync.timed_out[i]) for i in range(self.n)],
            pushed=[bool(self.sync.started[i]) for i in range(self.n)], duration=t,
            approach_duration=t if approach_end is None else approach_end, launches=self.approach.launches,
            timestep=self._timestep, locations=list(locations),
            fell_back=[bool(substituted[i] or i in self.approach.fell_back) for i in range(self.n)])

    def _commands(self, pushes, own, twists) -> list:
        """Each robot's wheel command: its push's twist while it pushes, else the approach's."""
        commands = []
        for i in range(self.n):
            if pushes[i].heading is not None:
                v, w = pushes[i].step(own[i], self.dt)
            else:
                v, w = twists.get(i, (0.0, 0.0))
            commands.append(self.wheels[i].command(v, w))
        return commands

    def _fix_at_approach(self, lasers, fresh, views, box, locations) -> bool:
        """Relocalize each robot that stands at its approach pose looking at its face (the approach's
        ``observe`` phase) from a fresh scan of the face (``_face_correction``): after a long route its
        dead-reckoned pose can be off by more than the docking leg's laser fix trusts (15 cm along the normal,
        8 cm along the face), and it would dock on dead reckoning. Returns whether any estimate moved."""
        if self._exact or not self.config.approach.laser_docking:
            return False
        moved = False
        for i in range(self.n):
            if not fresh[i] or self.approach.phase(i) != "observe":
                continue
            fp = self.footprints[i]
            reach = fp.front + self._standoff + max(self.config.approach.approach_distances) + 0.3
            raw = views[i][i][:2] - self.corrections[i]
            new, placed = self._face_correction(i, lasers[i], raw, box, locations[i], reach, both=_APPROACH_BOTH,
                                                nearest=True)
            if new is None:
                continue
            limit = _APPROACH_FIX if placed else _APPROACH_DISTANCE_FIX
            if np.linalg.norm(new - self.corrections[i]) <= limit:
                self.corrections[i] = new
                moved = True
        return moved

    def _fix_from_walls(self, lasers, fresh, views) -> None:
        """Shift the position estimate of each robot with a fresh scan across the arena walls it sees
        (``wall_fix``; not under ground-truth localization, nor with ``wall_relocalization`` off)."""
        if not self.config.wall_relocalization or self._exact:
            return
        for i in range(self.n):
            if not fresh[i]:
                continue
            peers = views[i][[j for j in range(self.n) if j != i], :2]
            shift = wall_correction(lasers[i], self.lasers[i], views[i][i], self.arena_half, self._box_rect, peers)
            if np.linalg.norm(shift) <= _MAX_RELOCALIZATION:
                self.corrections[i] += shift

    def _begin(self, locations: list[int], box, obstacles, order, views):
        """Substitute locations without room (``substitution``; `locations` is changed in place), choose the
        movers and start their approach. Returns the movers' targets, the substituted robots, and the
        location each mover falls back to where its new one proves unreachable."""
        own = views[np.arange(self.n), np.arange(self.n)]
        substituted = [False] * self.n
        if self.config.substitute:
            scene = Scene(self.arena_half, obstacles[obstacles[:, 2] > 0] if len(obstacles) else (), [])
            locations[:], substituted = substitute_locations(
                locations, self.locations, own, lambda i, loc: self.env.task.pushing_pose(box, i, loc),
                self.footprints, scene, self.n_locations, self.config.approach.dock_margin)
        targets = self._movers(locations, box, views)
        fallbacks, back_to = {}, {}
        for i in targets if self.locations is not None else ():
            old = self.locations[i]
            if old != locations[i] and old not in locations and self.at_face[i]:
                fallbacks[i] = (np.array(self.env.task.pushing_pose(box, i, old), dtype=float), self.face_span(old))
                back_to[i] = old
        box_rect = self._box_rect = np.array([box[0], box[1], box[2], *self.box_half])
        self.approach.start(targets, order, box_rect, obstacles, views,
                            {i: self.face_span(locations[i]) for i in targets}, fallbacks)
        return targets, substituted, back_to

    def _track_face(self, i: int, push: PushController, pose, ranges, location: int) -> None:
        """Keep a pushing robot square to the face its laser sees, steer it back toward its location where a
        corner shows it has slid along the face, and give the face's length on each side of it, from the
        corners seen (``PushController.track``)."""
        fp = self.footprints[i]
        fix = fit_face(ranges, self.lasers[i])
        if fix is None or abs(fix.normal) > math.radians(30.0) or fix.distance > fp.front + 0.3:
            return
        ends = face_ends(ranges, self.lasers[i], fix)
        target, _, _ = dock_target(fix, ends, self.face_span(location),
                                   fp.front + float(getattr(self.env.task.config, "robot_standoff", 0.05)))
        tangent = np.array([-math.sin(fix.normal), math.cos(fix.normal)])
        lateral = None
        if target is not None:
            lateral = float(target @ tangent)
            lateral = lateral if abs(lateral) <= _MAX_SLIDE else None
        room = tuple(None if end is None else sign * float(end @ tangent) for end, sign in zip(ends, (-1.0, 1.0)))
        push.track(wrap(float(pose[2]) + fix.normal), lateral, room)

    def _settle(self) -> int:
        """Brake every robot to a standstill within the acceleration limits; the control steps it took."""
        steps = 0
        while steps < 50 and not self._timestep.last():
            if all(abs(w.twist[0]) < 1e-9 and abs(w.twist[1]) < 1e-9 for w in self.wheels):
                break
            self._timestep = self.env.step([w.stop() for w in self.wheels])
            steps += 1
        return steps
