"""The MuJoCo world at the level of decisions: the robots' drive controllers carry out each pushing action.

``MujocoDecisionWorld`` implements :class:`tasks.interface.DecisionWorld`, so every learner, ``sqkf train``
and ``sqkf evaluate`` run in physics as they do in the planar world.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from sqkf.errors import ConfigError
from sqkf.spec import TaskSpec
from tasks.box_task import N_PUSHING_LOCATIONS, BoxPushingTask
from tasks.interface import DecisionWorld, StepResult
from tasks.layout import Layout, sample_layout
from tasks.mujoco.config import MujocoTaskConfig, Randomization
from tasks.mujoco.contacts import ContactClassifier, StepContacts
from tasks.mujoco.control.executor import DecisionStepExecutor, ExecutorConfig, StepReport
from tasks.mujoco.environment import make_env
from tasks.mujoco.perception.state_source import BoxNotFoundError
from tasks.mujoco.sensors.noise import preset_names
from tasks.mujoco.state_sources import make_state_source
from tasks.reward import global_reward

__all__ = ["MujocoDecisionWorld"]

_PATH_EVERY = 10  # control steps between the box-path samples kept in info["box_path"]
_TIME_LIMIT = 1e6  # the wheel-level episode never ends on time: the round rules end a round [s]
#: A robot that keeps its location pushes again without a new approach unless its pose estimate lies farther
#: than this (position [m], heading [rad]) from its pushing pose. Wider than the executor's default (0.15 m,
#: 10 deg): after a push the robot rests against the face, and dead reckoning has drifted by 0.1-0.26 m over
#: a 74 s step (measured, realistic preset), which would otherwise send it on a needless approach.
KEEP_TOLERANCE = (0.35, math.radians(25.0))


class _OneLayout:
    """A layout source for the task's next episode (``BoxPushing.layouts``): always the given layout."""

    def __init__(self, layout: Layout) -> None:
        self.layout = layout

    def next(self) -> Layout:
        return self.layout


class MujocoDecisionWorld(DecisionWorld):
    """Three Pioneers push the box in MuJoCo; each decision step is an approach, a synchronization and a push.

    **Spec.** The planar world's for the same task definition: |S| of its encoding (``task.encoding``),
    Λ_i = the 6 pushing locations per robot, Ω empty.

    **Start.** ``reset(rng, layout)`` builds the round from `layout` (from a ``tasks.layout.LayoutStream``:
    the same seed gives the same layouts as the planar world). The wheel-level episode is re-seeded from
    `rng` (physics randomization, sensor noise, the robots' start places), so the round is a deterministic
    function of `rng`'s state. The robots start docked at distinct random pushing locations, their dead
    reckoning from the surveyed pose (``tasks.mujoco.task``).

    **Step.** ``step(actions)`` checks the actions (one per robot, integers in 0..5, distinct: Ω is empty)
    before any physics, then runs ``DecisionStepExecutor.execute``: robots whose location changed drive
    there on their own pose estimates, avoiding the box and the obstacles the state source knows; all push
    together for ``executor.push_duration``. The step's simulated duration is whatever that took.

    **Reward.** ``tasks.reward.global_reward`` from the box's simulated motion: the distance to the goal
    before and after, the yaw change (unwrapped over the control steps), a collision when MuJoCo reports a
    contact of the box with an obstacle or a wall at the end of any control step (``tasks.mujoco.contacts``),
    the goal bonus when the box centre came within the goal radius at any control step or along the chord
    of the step's motion, the time term, and the stall penalty of ``tasks.round_rules``. No reward noise.

    **State.** ``tasks.state_encoding`` of the state source's box pose and obstacles (``--state``:
    ``privileged`` or ``sensed``, ``tasks.mujoco.state_sources``).

    **Info.** The planar world's keys (``reward_terms``, ``difference_rewards`` all NaN: physics has no
    counterfactual, ``success``, ``stalled``, ``box_pose``, ``collision``, ``actions``, ``step``,
    ``goal_distance``), plus ``duration`` (simulated seconds of the step), ``approach_time`` and
    ``path_length`` (per robot [s], [m]), ``moved`` and ``docked`` (per robot), ``fell_back`` (per robot: its
    chosen location had no room for it, against a wall or an obstacle, or proved unreachable, so it pushed
    from its current or a free location instead; ``tasks.mujoco.control.substitution``), ``pushed_at`` (the
    location each robot stood at after the step),
    ``approach_contacts``
    (robots that touched a peer, the box before pushing, an obstacle: ``robot_robot``, ``robot_box``,
    ``robot_obstacle``; and ``push_robot_robot``, peers touching while both pushed),
    ``localization_error`` (per robot position error [m] after the step of the estimate the robots use: dead
    reckoning with the drive controllers' relocalization at the face), ``odometry_error`` (the same of bare
    dead reckoning [m]), ``heading_error`` [rad], ``box_path`` ((k, 3) box poses every second of the step),
    ``known_obstacles`` (the source's discs (k, 3)) and ``failure`` (None, or why the round failed before its
    end: ``"box_not_found"``).

    **Box not found.** Where the state source cannot give the box pose (``sensed`` and ``perceived`` raise
    ``tasks.mujoco.perception.state_source.BoxNotFoundError`` when the robots' lasers never confirmed their
    docked start, or their bounded search never saw the box), the round ends as a failed one: the step that
    meets it (the first one, where ``reset`` met it; ``reset`` then returns state 0) is truncated, carries no
    motion, no success, and ``info["failure"] = "box_not_found"``; nothing raises.

    Args:
        task: The shared task definition.
        preset: Sensor noise preset (``tasks.mujoco.preset_names()``).
        state: World-state source name.
        wheel_friction: Fixed wheel-floor friction; None keeps ``Randomization``'s range.
        executor: Drive-controller settings.
    """

    name = "mujoco"

    def __init__(self, task: BoxPushingTask | None = None, preset: str = "realistic", state: str = "privileged",
                 wheel_friction: float | None = None, executor: ExecutorConfig | None = None) -> None:
        self.task = task if task is not None else BoxPushingTask()
        if not isinstance(self.task, BoxPushingTask):
            raise ConfigError(f"task must be a BoxPushingTask, got {type(self.task).__name__}")
        if preset not in preset_names():
            raise ConfigError(f"unknown noise preset {preset!r}; accepted: {', '.join(preset_names())}")
        randomization = Randomization()
        if wheel_friction is not None:
            if not (isinstance(wheel_friction, (int, float)) and math.isfinite(wheel_friction) and wheel_friction > 0):
                raise ConfigError(f"wheel_friction must be a finite number > 0 or None, got {wheel_friction!r}")
            randomization = Randomization(wheel_friction=(float(wheel_friction),) * 2)
        localization = "ground_truth" if state == "privileged" else "dead_reckoning"
        config = MujocoTaskConfig(definition=self.task, noise=preset, randomization=randomization,
                                  localization=localization, time_limit=_TIME_LIMIT)
        self.env = make_env(preset=preset, seed=0, config=config)
        self.source = make_state_source(state, self.env)
        self.executor_config = executor if executor is not None else ExecutorConfig(keep_tolerance=KEEP_TOLERANCE)
        self.preset, self.state_source, self.wheel_friction = preset, state, wheel_friction
        self._spec = self.task.spec
        self._n = len(self.task.robot_kinds)
        self._rules = self.task.round_rules
        self._stall = self._rules.stall_detector()
        self._contacts_of = ContactClassifier(self.env)
        self._executor: DecisionStepExecutor | None = None
        self._failure: str | None = None
        #: Called with each control step's time step during ``step`` (recording, video), or None.
        self.on_control_step = None
        self._layout: Layout | None = None
        self._done = True
        self._steps = 0

    @property
    def spec(self) -> TaskSpec:
        """The planar world's spec for the same task definition."""
        return self._spec

    def reset(self, rng: np.random.Generator, layout: Layout | None = None) -> int:
        """Start a round from `layout` (drawn from `rng` when None); return s.

        Raises:
            ConfigError: `rng` is not a Generator, or `layout` is not a ``tasks.layout.Layout``.
        """
        if not isinstance(rng, np.random.Generator):
            raise ConfigError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        layout = sample_layout(self.task, rng) if layout is None else layout
        if not isinstance(layout, Layout):
            raise ConfigError(f"layout must be a tasks.layout.Layout, got {type(layout).__name__}")
        self.env.random_state.seed(int(rng.integers(2**31)))
        self.env.task.layouts = _OneLayout(layout)
        timestep = self.env.reset()
        self._executor = DecisionStepExecutor(self.env, self.executor_config, timestep)
        self.source.reset()
        self.source.observe(timestep.observation)
        self._layout = layout
        self._goal = tuple(float(v) for v in layout.goal)
        box = self._true_box()
        self._box = (float(box[0]), float(box[1]), float(box[2]))  # yaw unwrapped across the round
        self._stall.reset(self._box)
        self._steps = 0
        self.simulated_time = 0.0
        self._done = False
        self._failure: str | None = None
        try:
            return self._state()
        except BoxNotFoundError:
            self._failure = "box_not_found"  # the first step ends the round (see the class docs)
            return 0

    def step(self, actions: Sequence[int]) -> StepResult:
        """Carry out one pushing location per robot (world robot order): approach, synchronize, push."""
        if self._done:
            raise RuntimeError("call reset() before step(): the round has not started or has ended")
        key = self._check_actions(actions)
        if self._failure is None:
            try:
                box_estimate = self.source.box_pose()
            except BoxNotFoundError:
                self._failure = "box_not_found"
        if self._failure is not None:
            return self._failed_step(key)
        x0, y0, yaw0 = self._box
        d0 = math.hypot(self._goal[0] - x0, self._goal[1] - y0)
        contacts = StepContacts(self._n)
        track = {"yaw": yaw0, "min_distance": d0, "path": [], "count": 0}
        executor = self._executor

        def on_step(timestep) -> None:
            self._on_control_step(timestep, executor, contacts, track)

        report = executor.execute(list(key), box_estimate, self.source.obstacles(), on_step=on_step,
                                  live_obstacles=self.source.obstacles)
        contacts.robot_box &= np.array(report.moved, dtype=bool)  # a robot that kept its place never approached
        box = self._true_box()
        x1, y1 = float(box[0]), float(box[1])
        yaw1 = track["yaw"] + math.remainder(float(box[2]) - track["yaw"], 2 * math.pi)
        d1 = math.hypot(self._goal[0] - x1, self._goal[1] - y1)
        radius = self.task.goal_radius
        reached = min(track["min_distance"], d1) <= radius or self._rules.reached((x0, y0), (x1, y1), self._goal)
        reference = self._stall.reference()
        stalled = not reached and self._stall.still((x1, y1, yaw1), reference)
        self._stall.record((x1, y1, yaw1))
        self._steps = t = self._steps + 1
        terms = global_reward(self.task.reward_weights, d0, d1, yaw1 - yaw0, contacts.box_collision, reached,
                              0.0, stalled)
        self._box = (x1, y1, yaw1)
        self.simulated_time += report.duration
        terminated, truncated = self._rules.outcome(reached, stalled, t)
        try:
            state = self._state()
        except BoxNotFoundError:
            self._failure, state, truncated = "box_not_found", 0, not terminated
        self._done = terminated or truncated
        info = self._info(terms, reached, stalled, contacts, key, t, d1, report, track)
        return StepResult(state, terms.total, terminated, truncated, info)

    def _failed_step(self, key) -> StepResult:
        """End the round at once, without physics, as a failed one (``info["failure"]`` says why)."""
        x, y, yaw = self._box
        d = math.hypot(self._goal[0] - x, self._goal[1] - y)
        self._steps += 1
        terms = global_reward(self.task.reward_weights, d, d, 0.0, False, False, 0.0, False)
        report = StepReport(moved=[False] * self._n, docked=[False] * self._n, approach_time=[0.0] * self._n,
                            path_length=[0.0] * self._n, synchronized=[False] * self._n, pushed=[False] * self._n,
                            duration=0.0, approach_duration=0.0, launches=0, fell_back=[False] * self._n)
        track = {"path": [], "yaw": yaw}
        info = self._info(terms, False, False, StepContacts(self._n), key, self._steps, d, report, track)
        self._done = True
        return StepResult(0, terms.total, False, True, info)

    def _on_control_step(self, timestep, executor, contacts: StepContacts, track: dict) -> None:
        """After each control step: contacts, the state source's observations, the box's path."""
        physics = self.env.physics
        self._contacts_of.observe(physics, contacts, executor.sync.started)
        self.source.observe(timestep.observation, executor.corrections)
        box = self._true_box()
        track["yaw"] += math.remainder(float(box[2]) - track["yaw"], 2 * math.pi)
        distance = math.hypot(self._goal[0] - box[0], self._goal[1] - box[1])
        track["min_distance"] = min(track["min_distance"], distance)
        track["count"] += 1
        if track["count"] % _PATH_EVERY == 0:
            track["path"].append((float(box[0]), float(box[1]), track["yaw"]))
        if self.on_control_step is not None:
            self.on_control_step(timestep)

    def _info(self, terms, reached, stalled, contacts: StepContacts, key, t, d1, report, track) -> dict:
        raw = self.env.task.pose_errors(self.env.physics)
        errors = raw.copy()
        if self._executor is not None:
            errors[:, :2] += self._executor.corrections  # the estimate the robots use: relocalized at the face
        x, y, yaw = self._box
        return {
            "reward_terms": terms.as_dict(),
            "difference_rewards": np.full(self._n, np.nan),
            "success": bool(reached),
            "stalled": bool(stalled),
            "box_pose": np.array((x, y, math.remainder(yaw, 2 * math.pi))),
            "collision": contacts.box_collision,
            "actions": key,
            "step": t,
            "goal_distance": d1,
            "duration": float(report.duration),
            "approach_time": [float(v) for v in report.approach_time],
            "path_length": [float(v) for v in report.path_length],
            "moved": list(report.moved),
            "docked": list(report.docked),
            "fell_back": list(report.fell_back),
            "pushed_at": list(report.locations) if report.locations else list(key),
            "approach_contacts": contacts.counts(),
            "localization_error": np.hypot(errors[:, 0], errors[:, 1]),
            "odometry_error": np.hypot(raw[:, 0], raw[:, 1]),
            "heading_error": np.abs(errors[:, 2]),
            "box_path": np.array(track["path"] + [(x, y, yaw)], dtype=float).reshape(-1, 3),
            "known_obstacles": self.source.obstacles(),
            "failure": self._failure,
        }

    # ------------------------------------------------------------------ views

    @property
    def layout(self) -> Layout:
        """The current round's start layout."""
        if self._layout is None:
            raise RuntimeError("call reset() first: no round has started")
        return self._layout

    @property
    def box_pose(self) -> tuple[float, float, float]:
        """The box's simulated pose (x [m], y [m], yaw [rad] in (−π, π])."""
        if self._layout is None:
            raise RuntimeError("call reset() first: no round has started")
        return (self._box[0], self._box[1], math.remainder(self._box[2], 2 * math.pi))

    @property
    def goal(self) -> tuple[float, float]:
        return self.layout.goal

    @property
    def failure(self) -> str | None:
        """Why the current round was ended as failed (``"box_not_found"``), or None."""
        return self._failure

    @property
    def executor(self) -> DecisionStepExecutor | None:
        """The round's drive-control executor (its phases, for recording and video), or None before reset."""
        return self._executor

    # ------------------------------------------------------------------ internals

    def _true_box(self) -> np.ndarray:
        return self.env.task.box_pose(self.env.physics)

    def _state(self) -> int:
        x, y, yaw = (float(v) for v in self.source.box_pose())
        a, b = self.task.half_extents
        discs = [tuple(d) for d in self.source.obstacles().tolist()]
        return self.task.encoding.encode_pose(x, y, yaw, self._goal[0], self._goal[1], discs, a, b,
                                              self.task.sensing_radius)

    def _check_actions(self, actions) -> tuple[int, ...]:
        try:
            key = tuple(actions)
        except TypeError:
            raise ConfigError(f"actions must be a sequence of {self._n} pushing locations, got {actions!r}") from None
        if len(key) != self._n:
            raise ConfigError(f"step() needs one action per robot ({self._n}), got {len(key)}: {key}")
        for i, a in enumerate(key):
            if isinstance(a, bool) or not isinstance(a, (int, np.integer)) or a not in self._spec.action_sets[i]:
                raise ConfigError(f"actions must be pushing locations 0..{N_PUSHING_LOCATIONS - 1}, got {key}")
        key = tuple(int(a) for a in key)
        shared = [a for a in set(key) if key.count(a) > 1 and a not in self._spec.omega]
        if shared:
            raise ConfigError(f"two robots took the same pushing location (Ω is empty), got {key}")
        return key
