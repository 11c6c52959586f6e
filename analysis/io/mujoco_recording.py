"""Record rounds of the decision-level MuJoCo world to MCAP as they are played, control step by control step.

One implementation serves ``sqkf demo``, ``sqkf evaluate --world mujoco --record`` and ``sqkf train --world
mujoco --record``: :class:`MujocoRoundRecorder` writes into an open :class:`~analysis.io.recording.Recorder`
through the world's ``on_control_step`` hook (called after every control step of a decision step) and at
the decision boundaries, and flushes after every decision, so a killed run loses at most the decision step
in progress.

Topics (times are simulation time since the round's reset, ``physics.data.time − t_reset``):

=====================  ========================  ====================================================  ===============
topic                  schema                    content                                               rate
=====================  ========================  ====================================================  ===============
``/tf``                foxglove.FrameTransform   the box and each robot's true pose in ``world``;      every control
                                                 ``<robot>/laser`` in ``<robot>`` with each new scan   step, start and
                                                                                                       each decision
``/estimate/<robot>``  foxglove.PoseInFrame      each robot's dead-reckoned pose estimate              as ``/tf``
``/estimate/box``      foxglove.PoseInFrame      the state source's box pose (what s was encoded from) start and each
                                                                                                       decision
``/scene``             foxglove.SceneUpdate      arena, goal, obstacles, box, pushing locations,       start and each
                                                 robot footprints                                      decision
``/slip``              JSON                      each robot's wheel slip ratios                        as ``/tf``
``/phase``             JSON                      each robot's phase: approach, waiting, push, idle     on each change
``/laser/<robot>``     foxglove.LaserScan        each robot's 180° scan in ``<robot>/laser``           each new scan
``/camera/<robot>``    foxglove.CompressedImage  the onboard render perception used (PNG), only with   start and each
                                                 the ``perceived`` state source                        decision
``/decision``          JSON                      order, each robot's Δ_i and choice (+ ``kept`` for     each decision
                                                 the threshold-keep policy)
``/reward``            JSON                      g and its terms, success, duration, approach times,   each decision
                                                 contacts, localization error
``/filter``            JSON                      each robot's r_i and per Kalman filter b, μ_b, σ_w²   each decision
                                                                                                       (learners)
``/state``             JSON                      s (and its decoded parts), the source, the known      start and each
                                                 obstacles                                             decision
=====================  ========================  ====================================================  ===============

With K decisions and C control steps seen by the hook, ``/slip`` and each ``/estimate/<robot>`` hold
C + K + 1 messages, ``/tf`` 4 (C + K + 1) plus one per laser scan, ``/decision``, ``/reward`` (and
``/filter``) K, and ``/state``, ``/scene``, ``/estimate/box`` and each ``/camera/<robot>`` K + 1
(``/estimate/box`` one less where the round failed because the box could not be found: ``/reward``'s
``failure``). The pose written after a decision comes after the executor's settling steps: it is the pose
the reward measured.

The recorder only reads the simulation (true poses, the observations, the state source's current box
estimate at the instant s was computed, the perceivers' last renders), so a recorded round is the same
round as an unrecorded one.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from analysis.io.planar_recording import decision_message, filter_message, scene_entities
from analysis.io.recording import Recorder
from tasks import state_encoding

#: Topics of a MuJoCo round recording; ``<robot>`` stands for each robot's name.
TOPICS = ("/tf", "/estimate/<robot>", "/estimate/box", "/scene", "/slip", "/phase", "/laser/<robot>",
          "/camera/<robot>", "/decision", "/reward", "/filter", "/state")


class _SceneWorld:
    """What :func:`analysis.io.planar_recording.scene_entities` reads of a world, for a MuJoCo round's layout."""

    def __init__(self, world: Any) -> None:
        layout = world.layout
        self.task, self.spec, self.goal, self.obstacles = world.task, world.spec, tuple(layout.goal), layout.obstacles


def robot_phase(executor: Any, i: int) -> str:
    """Robot i's phase in the decision step under way: push, waiting (docked, synchronization), approach, idle."""
    if executor is None:
        return "idle"
    if bool(executor.sync.started[i]):
        return "push"
    if i in executor.approach.targets and not executor.approach.docked(i):
        return "approach"
    return "waiting"


def state_message(world: Any, state: int) -> dict[str, Any]:
    """The /state message: s, its decoded parts, the state source and the obstacles it knows."""
    spec = world.spec
    msg: dict[str, Any] = {"state": int(state), "encoding": spec.state_encoding, "source": world.state_source}
    if spec.state_encoding == state_encoding.NAME:
        msg["goal_sector"], msg["occupancy_bits"] = state_encoding.decode(int(state))
    elif spec.state_encoding == state_encoding.NEAR_NAME:
        msg["goal_sector"], msg["occupancy_bits"], msg["obstacle_near"] = state_encoding.decode_near(int(state))
    msg["known_obstacles"] = np.asarray(world.source.obstacles(), dtype=float).reshape(-1, 3)
    return msg


def reward_message(result: Any) -> dict[str, Any]:
    """The /reward message of one MuJoCo decision step."""
    info = result.info
    return {"g": float(result.reward), "terms": dict(info["reward_terms"]), "success": bool(info["success"]),
            "stalled": bool(info["stalled"]), "collision": bool(info["collision"]),
            "goal_distance": float(info["goal_distance"]), "executed_actions": list(info["actions"]),
            "duration": float(info["duration"]), "approach_time": info["approach_time"],
            "path_length": info["path_length"], "moved": info["moved"], "docked": info["docked"],
            "approach_contacts": info["approach_contacts"], "localization_error": info["localization_error"],
            "heading_error": info["heading_error"], "fell_back": info.get("fell_back"),
            "failure": info.get("failure"), "terminated": bool(result.terminated),
            "truncated": bool(result.truncated)}


class MujocoRoundRecorder:
    """Record one round of a ``MujocoDecisionWorld`` into an open recorder while it is played.

    Call :meth:`start` right after ``world.reset``, :meth:`decision` before each ``world.step``,
    :meth:`result` after it (after the learner learned, to record ``/filter``), and :meth:`stop` at the end
    (it puts the world's previous control-step hook back). A round played so is the same round as one
    played without the recorder.

    Args:
        world: A ``tasks.mujoco.decision_world.MujocoDecisionWorld``.
        recorder: An open :class:`~analysis.io.recording.Recorder`.
        keep_paths: Keep the box's, the robots' true and their estimated positions of every recorded
            instant in :attr:`box_path`, :attr:`true_paths` and :attr:`est_paths` (figures, tests).
        images: Record the robots' onboard renders on ``/camera/<robot>``; None: when the state source
            perceives (it has ``perceivers``, the ``perceived`` source).
    """

    def __init__(self, world: Any, recorder: Recorder, *, keep_paths: bool = False, images: bool | None = None
                 ) -> None:
        self.world, self.rec, self.keep_paths = world, recorder, bool(keep_paths)
        self.names = tuple(world.spec.robot_names)
        perceivers = getattr(world.source, "perceivers", None)
        self.images = bool(perceivers) if images is None else bool(images) and bool(perceivers)
        #: Simulation time of the last recorded instant since the round's reset [s].
        self.t = 0.0
        #: Control steps seen by the hook this round.
        self.control_steps = 0
        #: Decisions recorded (calls of :meth:`decision`).
        self.decisions = 0
        self.phases: tuple[str, ...] = ("idle",) * len(self.names)
        self.box_path: list[np.ndarray] = []  # (3,) x, y, yaw per recorded instant
        self.true_paths: list[np.ndarray] = []  # (n, 3)
        self.est_paths: list[np.ndarray] = []  # (n, 3)
        self._t0 = 0.0
        self._mounts: list[Any] = []
        self._scans: list[np.ndarray | None] = []
        self._previous_hook: Any = None
        self._attached = False

    # ---------------------------------------------------------------------------------------- lifecycle
    def start(self, state: int) -> None:
        """Record the round's start (call right after ``world.reset``): poses, scene, state; then flush."""
        from tasks.mujoco.control.docking import laser_mount

        task, physics = self.world.env.task, self.world.env.physics
        self._t0 = float(physics.data.time)
        self.t, self.control_steps, self.decisions = 0.0, 0, 0
        max_range = float(task.config.sensing.laser_max_range)
        self._mounts = [laser_mount(physics, rb, max_range) for rb in task.robots]
        self._scans = [None] * len(self.names)
        self.phases = ("idle",) * len(self.names)
        self.box_path, self.true_paths, self.est_paths = [], [], []
        if not self._attached:
            self._previous_hook = getattr(self.world, "on_control_step", None)
            self.world.on_control_step = self._on_control_step
            self._attached = True
        failed = getattr(self.world, "failure", None) is not None  # reset met a box that cannot be found
        self._boundary(state, tuple(int(a) for a in task.episode_parameters["pushing_locations"]), failed)
        self.rec.flush()

    def decision(self, step: int, state: int, decision: Any, chooser: Any, **extra: Any) -> dict[str, Any]:
        """Record the ``/decision`` about to be carried out; `chooser` is what chose (a learner or a greedy
        policy: its order gives each Δ_i); `extra` adds keys (e.g. ``kept``). Returns the message."""
        message = decision_message(self.world.spec, chooser, step, state, decision)
        message.update(extra)
        self.rec.json(self.t, "/decision", message)
        self.decisions += 1
        return message

    def result(self, result: Any, *, learner: Any = None, local_rewards: Any = None) -> None:
        """Record the end of a decision step (call after ``world.step``): poses after the executor settled,
        ``/reward``, ``/filter`` when `local_rewards` are given (with `learner`'s filters), the scene and the
        next state; then flush."""
        self.t = self._now()
        self.phases = ("idle",) * len(self.names)
        self.rec.json(self.t, "/reward", reward_message(result))
        if local_rewards is not None:
            self.rec.json(self.t, "/filter", filter_message(self.world.spec, learner, local_rewards))
        self._boundary(result.state, tuple(int(a) for a in result.info["actions"]), bool(result.info.get("failure")))
        self.rec.flush()

    def stop(self) -> None:
        """Detach from the world (its previous control-step hook comes back) and flush."""
        if self._attached:
            self.world.on_control_step = self._previous_hook
            self._attached = False
        self.rec.flush()

    # ---------------------------------------------------------------------------------------- messages
    def _now(self) -> float:
        """Simulation time since the round's reset [s] (the executor's idle and settling steps included)."""
        return max(0.0, float(self.world.env.physics.data.time) - self._t0)

    def _boundary(self, state: int, actions: tuple[int, ...], failed: bool) -> None:
        """The start of the round or the end of a decision: poses, the state source's box, scene, state, images.

        The source's box is the estimate s was just computed from (same simulation instant, so the source
        neither perceives nor searches again); where the round failed because the box could not be found
        (``failed``) there is none, and ``/estimate/box`` gets no message.
        """
        self._poses([np.asarray(rb.readings.pose_estimate, dtype=float) for rb in self.world.env.task.robots])
        if not failed:
            x, y, yaw = (float(v) for v in self.world.source.box_pose())
            self.rec.pose_in_frame(self.t, "/estimate/box", x, y, yaw)
        self.rec.scene_update(self.t, scene_entities(_SceneWorld(self.world), actions))
        self.rec.json(self.t, "/state", state_message(self.world, state))
        if self.images:
            for name, perceiver in zip(self.names, self.world.source.perceivers, strict=True):
                self.rec.compressed_image(self.t, f"{name}/camera", np.asarray(perceiver.image),
                                          topic=f"/camera/{name}")

    def _poses(self, estimates: list[np.ndarray]) -> None:
        task, physics = self.world.env.task, self.world.env.physics
        box = np.asarray(task.box_pose(physics), dtype=float)
        truth = np.asarray(task.true_poses(physics), dtype=float)
        est = np.array(estimates, dtype=float).reshape(-1, 3)
        self.rec.frame_transform(self.t, "box", box[0], box[1], box[2])
        for name, p, q in zip(self.names, truth, est, strict=True):
            self.rec.frame_transform(self.t, name, p[0], p[1], p[2])
            self.rec.pose_in_frame(self.t, f"/estimate/{name}", q[0], q[1], q[2])
        self.rec.json(self.t, "/slip", {n: np.asarray(r, dtype=float) for n, r in
                                        zip(self.names, task.slip_ratios(physics), strict=True)})
        if self.keep_paths:
            self.box_path.append(box.copy())
            self.true_paths.append(truth.copy())
            self.est_paths.append(est)

    def _lasers(self, observation: Any) -> None:
        """Each robot's laser scan when it is new (the laser runs slower than the control steps)."""
        for i, (name, obs) in enumerate(zip(self.names, observation, strict=True)):
            ranges = np.asarray(obs["laser"], dtype=float)
            if self._scans[i] is not None and np.array_equal(ranges, self._scans[i]):
                continue
            self._scans[i] = ranges
            mount = self._mounts[i]
            self.rec.frame_transform(self.t, f"{name}/laser", mount.x, mount.y, mount.yaw, parent=name)
            no_return = ranges >= mount.max_range - 1e-6
            self.rec.laser_scan(self.t, f"{name}/laser", np.where(no_return, np.inf, ranges), -math.pi / 2,
                                math.pi / 2, topic=f"/laser/{name}")

    def _on_control_step(self, timestep: Any) -> None:
        self.control_steps += 1
        self.t = self._now()
        observation = timestep.observation
        self._poses([np.asarray(o["pose_estimate"], dtype=float) for o in observation])
        self._lasers(observation)
        executor = getattr(self.world, "executor", None)
        phases = tuple(robot_phase(executor, i) for i in range(len(self.names)))
        if phases != self.phases:
            self.phases = phases
            self.rec.json(self.t, "/phase", dict(zip(self.names, phases, strict=True)))
        if self._previous_hook is not None:
            self._previous_hook(timestep)


def recording_metadata(world: Any, **parts: Any) -> dict[str, Any]:
    """The ``config`` of a MuJoCo recording's metadata: the world's settings and the given `parts`."""
    return {**parts, "world": {"name": "mujoco", "preset": world.preset, "state": world.state_source,
                               "wheel_friction": world.wheel_friction,
                               "push_duration_s": float(world.executor_config.push_duration)}}
