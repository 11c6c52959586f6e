"""Record one planar round to MCAP: poses, scene, decisions, rewards, filter estimates and states.

Topics (all times simulation time, ``t_k = k · step_duration`` after the reset at t = 0):

=============  ======================  ===============================================================  ===========
topic          schema                  content                                                          messages
=============  ======================  ===============================================================  ===========
``/tf``        foxglove.FrameTransform  ``box`` in ``world`` (the world's ``info["box_pose"]``) at every    (K+1)+K·n
                                       t_k; each robot in ``box`` at its pushing location from t_1 on
``/scene``     foxglove.SceneUpdate    arena walls, goal disc, obstacle cylinders, box, the 6 pushing      K+1
                                       locations, robot footprints
``/state``     JSON                    the discrete state s and its goal sector and obstacle bits          K+1
``/decision``  JSON (at t_{k−1})       order, each robot's Δ_i and choice, executed actions, conflicts      K
``/reward``    JSON                    g, its terms, difference rewards, success/stall/collision            K
``/filter``    JSON                    each robot's r_i, and per Kalman filter b, μ_b and σ_w²              K (learning)
=============  ======================  ===============================================================  ===========

K is the number of decision steps taken and n the number of robots. The recorder flushes after every
decision step, so a killed recording loses at most the step in progress.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from analysis.io.recording import Entity, Primitive, Recorder, RecordingError
from models.specs import OBSTACLES, PIONEER3AT, PIONEER3DX
from sqkf.availability import available_actions
from tasks import state_encoding

TOPICS = ("/tf", "/scene", "/state", "/decision", "/reward", "/filter")

_BOX_COLOR = (0.62, 0.45, 0.26, 1.0)
_GOAL_COLOR = (0.1, 0.8, 0.2, 0.5)
_WALL_COLOR = (0.7, 0.7, 0.7, 1.0)
_LOCATION_COLOR = (0.1, 0.3, 0.9, 1.0)
_ROBOT_COLORS = ((0.85, 0.2, 0.15, 0.9), (0.95, 0.6, 0.1, 0.9), (0.6, 0.2, 0.7, 0.9), (0.2, 0.6, 0.6, 0.9))
_FOOTPRINT = {"p3at": (PIONEER3AT.length, PIONEER3AT.width, PIONEER3AT.height),
              "p3dx": (PIONEER3DX.length, PIONEER3DX.width, PIONEER3DX.height)}


class RoundRecording(NamedTuple):
    """What :func:`record_round` wrote.

    Attributes:
        path: The MCAP file.
        steps: K, decision steps taken.
        success: The box reached the goal.
        box_poses: The box pose after reset and after each step, (K+1, 3): x [m], y [m], yaw [rad].
        counts: Messages per topic.
    """

    path: Path
    steps: int
    success: bool
    box_poses: np.ndarray
    counts: dict[str, int]


def _obstacle(o: Any) -> tuple[float, float, float, str, float]:
    """(x [m], y [m], footprint radius [m], kind, yaw [rad]) of a disc (x, y, r) or an obstacle with attributes."""
    if hasattr(o, "radius"):
        return (float(o.x), float(o.y), float(o.radius), str(getattr(o, "kind", "disc")),
                float(getattr(o, "yaw", 0.0)))
    x, y, r = (float(v) for v in tuple(o)[:3])
    return x, y, r, "disc", 0.0


def robot_pose_in_box(task: Any, action: int, kind: str) -> tuple[float, float, float]:
    """(x [m], y [m], yaw [rad]) in the box frame of a robot of `kind` pushing at location `action`.

    The robot's front bumper touches the contact point and it faces along the face's inward normal.
    """
    loc = task.pushing_locations[action]
    half = _FOOTPRINT[kind][0] / 2
    nx, ny = loc.normal
    return loc.contact[0] - nx * half, loc.contact[1] - ny * half, math.atan2(ny, nx)


def scene_entities(world: Any, actions: tuple[int, ...] | None) -> list[Entity]:
    """The scene of a planar world: walls, goal, obstacles, box, pushing locations and robot footprints.

    Robots appear only once they have a location (`actions` in world robot order, or None before the first
    decision). Box and robots are drawn in their own frames, which ``/tf`` moves.
    """
    task = world.task
    half = task.arena_size / 2
    h = task.box_height
    wall = 0.1
    walls = tuple(Primitive("cube", (x, y, 0.25, 0.0), (sx, sy, 0.5), _WALL_COLOR)
                  for x, y, sx, sy in ((0, half + wall / 2, task.arena_size + 2 * wall, wall),
                                       (0, -half - wall / 2, task.arena_size + 2 * wall, wall),
                                       (half + wall / 2, 0, wall, task.arena_size),
                                       (-half - wall / 2, 0, wall, task.arena_size)))
    gx, gy = world.goal
    entities = [
        Entity("arena", "world", walls),
        Entity("goal", "world", (Primitive("cylinder", (gx, gy, 0.005, 0.0),
                                           (2 * task.goal_radius, 2 * task.goal_radius, 0.01), _GOAL_COLOR),)),
        Entity("box", "box", (Primitive("cube", (0.0, 0.0, h / 2, 0.0), (task.box_length, task.box_width, h),
                                        _BOX_COLOR),)),
        Entity("pushing_locations", "box",
               tuple(Primitive("sphere", (loc.contact[0], loc.contact[1], h / 2, 0.0), (0.08, 0.08, 0.08),
                               _LOCATION_COLOR) for loc in task.pushing_locations),
               tuple((str(loc.action), loc.face) for loc in task.pushing_locations)),
    ]
    for j, o in enumerate(world.obstacles):
        x, y, r, kind, yaw = _obstacle(o)
        if kind == "crate":  # the real shape; the planar world and the state see its footprint disc
            sx, sy, sz = OBSTACLES.crate_size
            shape = Primitive("cube", (x, y, sz / 2, yaw), (sx, sy, sz), OBSTACLES.crate_rgba)
        else:
            hz = OBSTACLES.bin_height
            shape = Primitive("cylinder", (x, y, hz / 2, 0.0), (2 * r, 2 * r, hz), OBSTACLES.bin_rgba)
        entities.append(Entity(f"obstacle_{j}", "world", (shape,), (("kind", kind), ("radius_m", f"{r:.3f}"))))
    if actions is not None:
        for i, (name, kind) in enumerate(zip(world.spec.robot_names, task.robot_kinds, strict=True)):
            length, width, height = _FOOTPRINT[kind]
            entities.append(Entity(f"robot_{name}", name, (Primitive(
                "cube", (0.0, 0.0, height / 2, 0.0), (length, width, height),
                _ROBOT_COLORS[i % len(_ROBOT_COLORS)]),), (("kind", kind), ("location", str(actions[i])))))
    return entities


def _state_message(spec: Any, state: int) -> dict[str, Any]:
    msg: dict[str, Any] = {"state": int(state), "encoding": spec.state_encoding}
    if spec.state_encoding == state_encoding.NAME:
        msg["goal_sector"], msg["occupancy_bits"] = state_encoding.decode(int(state))
    elif spec.state_encoding == state_encoding.NEAR_NAME:
        msg["goal_sector"], msg["occupancy_bits"], msg["obstacle_near"] = state_encoding.decode_near(int(state))
    return msg


def choice_order(learner: Any) -> list[int] | None:
    """The order in which `learner` lets the robots choose (world indices), or None for a simultaneous choice.

    Sequential learners give it as ``sequence``; a ``GreedyPolicy`` as ``robot_order`` (its greedy choice is
    sequential over Δ_i for every table kind but the team's joint argmax).
    """
    sequence = getattr(learner, "sequence", None)
    if sequence is None and getattr(learner, "learner", None) != "team_q":
        sequence = getattr(learner, "robot_order", None)
    return None if sequence is None else [int(i) for i in sequence]


def decision_message(spec: Any, learner: Any, step: int, state: int, decision: Any) -> dict[str, Any]:
    """The /decision message: the order, each robot's Δ_i and choice (paper Section II).

    For a learner that chooses in an order (:func:`choice_order`) Δ_i removes the locations the robots before
    robot i took (outside Ω); for the others (simultaneous or joint choice) Δ_i = Λ_i.
    """
    names = spec.robot_names
    actions = tuple(int(a) for a in decision.actions)
    sequence = choice_order(learner)
    order = [int(i) for i in sequence] if sequence is not None else list(range(spec.n_robots))
    available: dict[str, list[int]] = {}
    chosen: list[int] = []
    for robot in order:
        delta = (available_actions(spec.action_sets[robot], chosen, spec.omega, robot)
                 if sequence is not None else spec.action_sets[robot])
        available[names[robot]] = list(delta)
        chosen.append(actions[robot])
    return {"step": step, "state": int(state), "sequential": sequence is not None,
            "order": [names[i] for i in order], "order_index": order, "available": available,
            "choice": {names[i]: actions[i] for i in range(spec.n_robots)}, "actions": list(actions),
            "conflicts": int(getattr(decision, "conflicts", 0))}


def filter_message(spec: Any, learner: Any, local_rewards: Any) -> dict[str, Any]:
    """The /filter message: each robot's r_i and, per Kalman filter, its b, μ_b and σ_w² (paper Section III)."""
    names = spec.robot_names
    model = getattr(learner, "reward_model", None)
    filters = list(getattr(model, "filters", ()))
    key_mode = getattr(model, "key_mode", None)
    shared = key_mode == "state"  # one filter serves every robot
    return {"local_rewards": {names[i]: float(r) for i, r in enumerate(np.asarray(local_rewards).ravel())},
            "key_mode": key_mode,
            "filters": [{"robots": list(names) if shared else [names[k]], "b": f.b, "mu_b": f.mu_b,
                         "sigma_w2": f.sigma_w2} for k, f in enumerate(filters)]}


def _reward_message(spec: Any, result: Any) -> dict[str, Any]:
    info = result.info
    names = spec.robot_names
    diffs = np.asarray(info.get("difference_rewards", np.full(spec.n_robots, np.nan)), dtype=float)
    return {"g": float(result.reward), "terms": dict(info.get("reward_terms", {})),
            "difference_rewards": {names[i]: diffs[i] for i in range(spec.n_robots)},
            "success": bool(info.get("success", result.terminated)), "stalled": bool(info.get("stalled", False)),
            "collision": bool(info.get("collision", False)), "goal_distance": info.get("goal_distance"),
            "executed_actions": list(info.get("actions", ())), "terminated": bool(result.terminated),
            "truncated": bool(result.truncated)}


def _write_poses(rec: Recorder, t: float, world: Any, box_pose: Any, actions: tuple[int, ...] | None) -> None:
    x, y, yaw = (float(v) for v in box_pose)
    rec.frame_transform(t, "box", x, y, yaw)
    if actions is not None:
        for name, kind, a in zip(world.spec.robot_names, world.task.robot_kinds, actions, strict=True):
            rx, ry, ryaw = robot_pose_in_box(world.task, a, kind)
            rec.frame_transform(t, name, rx, ry, ryaw, parent="box")


def record_round(world: Any, learner: Any, rng: np.random.Generator, path: str | Path, *, learn: bool = True,
                 seed: int | None = None, config: Any = None, step_duration: float | None = None,
                 on_flush: Callable[[int, Recorder], None] | None = None) -> RoundRecording:
    """Play one round of a planar world with `learner` and record it to `path`.

    Args:
        world: A :class:`~tasks.planar.world.PlanarWorld` (its ``task``, ``goal`` and ``obstacles`` draw the scene).
        learner: Chooses the joint action: anything with ``act(state) -> Decision`` (an sqkf learner, trained
            or not, or a ``GreedyPolicy``).
        rng: The run's generator; the world draws the layout and its noise from it.
        path: The ``.mcap`` file to write.
        learn: Call ``learner.learn`` after each step and record ``/filter`` (the learner must have ``learn``).
        seed, config: Stored in the file's metadata.
        step_duration: Duration of a decision step [s]; default ``world.config.step_duration``.
        on_flush: Called as ``on_flush(k, recorder)`` after decision step k was flushed to disk.

    Raises:
        RecordingError: `learn` is set but the learner cannot learn, or a bad step duration.
    """
    if learn and not callable(getattr(learner, "learn", None)):
        raise RecordingError(f"learn=True needs a learner with learn(); {type(learner).__name__} has none "
                             "(pass learn=False to record a fixed policy)")
    dt = float(step_duration if step_duration is not None else world.config.step_duration)
    if not (math.isfinite(dt) and dt > 0):
        raise RecordingError(f"step_duration must be a finite number of seconds > 0, got {step_duration!r}")
    spec = world.spec
    state = world.reset(rng)
    poses = [tuple(float(v) for v in world.box_pose)]
    actions: tuple[int, ...] | None = None
    success = False
    k = 0
    with Recorder(path, config=config, seed=seed) as rec:
        _write_poses(rec, 0.0, world, poses[0], None)
        rec.scene_update(0.0, scene_entities(world, None))
        rec.json(0.0, "/state", _state_message(spec, state))
        rec.flush()
        done = False
        while not done:
            t0, t1 = k * dt, (k + 1) * dt
            decision = learner.act(state)
            actions = tuple(int(a) for a in decision.actions)
            rec.json(t0, "/decision", decision_message(spec, learner, k, state, decision))
            result = world.step(actions)
            k += 1
            box = tuple(float(v) for v in result.info["box_pose"])
            poses.append(box)
            _write_poses(rec, t1, world, box, actions)
            rec.scene_update(t1, scene_entities(world, actions))
            rec.json(t1, "/state", _state_message(spec, result.state))
            rec.json(t1, "/reward", _reward_message(spec, result))
            if learn:
                learned = learner.learn(state, actions, result.reward, result.state, result.terminated)
                rec.json(t1, "/filter", filter_message(spec, learner, learned.local_rewards))
            rec.flush()
            if on_flush is not None:
                on_flush(k, rec)
            state, done, success = result.state, result.done, bool(result.terminated)
        counts = rec.counts
    return RoundRecording(Path(path), k, success, np.asarray(poses), counts)


def record_run_round(run: Path, recording: Path, seed: int, learn: bool = False) -> Path:
    """Play one planar round with a run directory's tables and record it to `recording`; returns its path.

    `learn`: the run's learner continues from its final checkpoint (Boltzmann choice, learning, filters
    recorded on ``/filter``); otherwise the greedy policy of its tables plays.
    """
    import numpy as np

    from analysis.factory import build_learner, build_world
    from analysis.train import init_learner, load_run_config
    from sqkf import GreedyPolicy

    config = load_run_config(run, action="record")
    if not (run / "qtables.npz").is_file():
        raise RecordingError(f"{str(run)!r} holds no qtables.npz: is the run complete?")
    world = build_world(config)
    rng = np.random.default_rng(seed)
    if learn:
        player = build_learner(config, world.spec, rng)
        init_learner(player, run, world.spec)
    else:
        player = GreedyPolicy.from_file(str(run / "qtables.npz"), world.spec)
    recording.parent.mkdir(parents=True, exist_ok=True)
    record_round(world, player, rng, recording, learn=learn, seed=seed, config=config)
    return recording
