"""A privileged one-step planar oracle: the best joint action by the planar world's reward, from the true state.

:class:`PlanarLookaheadPolicy` is a **diagnostic**, not a state source and not a learner. At each decision it
reads the ground truth of the world it plays in (the box's true pose ``world.box_pose``, the goal
``world.goal`` and the layout's obstacles ``world.layout.obstacles``; the MuJoCo world's obstacles are static,
so the layout's are true throughout the round), sets a noise-free planar world (:class:`tasks.planar.PlanarWorld`)
to that start, steps every admissible joint action from there and returns the one with the largest planar
reward. It tells how well the decision level could do with a policy that is the planar model's best one-step
choice: in the MuJoCo world its failures are the execution's (drive controllers, contact physics) and the planar
model's (how far its one-step reward predicts physics), not the Q-tables'.

It never feeds the robots' state path: the world's state source, the executor's box estimate and obstacle map
are untouched; only the choice of pushing locations is privileged.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, NamedTuple

import numpy as np

from sqkf.errors import ConfigError
from sqkf.learner import Decision
from sqkf.team import valid_joint_actions

__all__ = ["NUDGE_STEP", "MAX_NUDGE", "LookaheadRecord", "PlanarLookaheadPolicy"]

#: Step of the search for a start out of contact [m].
NUDGE_STEP = 0.01
#: Farthest the box's start is moved out of contact before the oracle keeps its last joint action [m].
MAX_NUDGE = 0.3


class LookaheadRecord(NamedTuple):
    """What the oracle did at one decision.

    Attributes:
        actions: The joint action it returned (world robot order).
        reward: Its planar one-step reward (NaN where the oracle kept its last joint action).
        nudge: How far the box's start was moved out of contact before the lookahead [m] (0: not moved; NaN
            where no start within :data:`MAX_NUDGE` was free and the oracle kept its last joint action).
        kept_last: Whether no lookahead was possible and the last joint action was kept (the lowest-index
            admissible one at a round's first decision).
        start: The box pose the lookahead started from (x [m], y [m], yaw [rad]): the world's true pose, moved
            by `nudge`; None where the last joint action was kept.
    """

    actions: tuple[int, ...]
    reward: float
    nudge: float
    kept_last: bool
    start: tuple[float, float, float] | None


class PlanarLookaheadPolicy:
    """Privileged one-step lookahead in the planar world (ground truth; a diagnostic, never a state source).

    ``act(state)`` ignores `state`: it reads the true box pose, goal and obstacles of `world` (see the module
    docstring), steps each admissible joint action (``sqkf.team.valid_joint_actions`` of the spec's action
    sets and Ω: 120 for three robots and six locations) once from that start in a noise-free planar world of
    the same task and returns the one with the largest reward (ties: the lowest index in that list), as the
    :class:`~sqkf.learner.Decision` that ``sqkf.GreedyPolicy.act`` returns, so ``analysis.evaluate.mujoco_trial``
    and ``analysis.evaluate.play_round`` run it as they run the greedy policy.

    **Model.** The planar world of `planar` (default ``PlanarConfig()``) without reward, action or force noise
    and without difference rewards; ``robot_room=True`` sets ``PlanarConfig.robot_room``, so a location without
    room for its robot is pushed from another one by the MuJoCo executor's substitution rule. Each lookahead
    step starts a planar round, so that rule ranks the free locations from the chosen one (its rule for a
    round's first step), not from where the robots stood.

    **Starts the planar world refuses.** The physical box can rest against an obstacle or a wall where the
    planar world's disc or wall test finds an overlap (``reset_to`` raises ConfigError). The oracle then moves
    the start out of contact: along the sum of the unit vectors from each overlapping obstacle's centre to the
    box's centre (and towards the arena's centre where the box crosses a wall), in steps of
    :data:`NUDGE_STEP` up to :data:`MAX_NUDGE`, yaw unchanged, and looks ahead from the first free start. Where
    none is free it keeps its last joint action (at a round's first decision: the lowest-index admissible one).
    Each decision's :class:`LookaheadRecord` (``records``, cleared by ``reset``) says which of these happened.

    Args:
        world: The world whose ground truth is read: a ``MujocoDecisionWorld`` or a ``PlanarWorld`` (anything
            with ``task``, ``box_pose``, ``goal`` and ``layout``), already built; it is read at each ``act``.
        robot_room: Look ahead with ``PlanarConfig.robot_room`` on.
        planar: The planar world's physics settings (a ``PlanarConfig``); None: the defaults.

    Raises:
        ConfigError: `world` lacks a ground-truth accessor, or `planar` is not a ``PlanarConfig``, or
            `robot_room` is not a bool.
    """

    def __init__(self, world: Any, robot_room: bool = False, planar: Any = None) -> None:
        from tasks.planar import PlanarWorld
        from tasks.planar.config import PlanarConfig

        own = getattr(world, "__dict__", {})  # properties are looked up on the class: they raise before a reset
        missing = [name for name in ("task", "box_pose", "goal", "layout")
                   if not hasattr(type(world), name) and name not in own]
        if missing:
            raise ConfigError(f"the oracle reads a world's task, box_pose, goal and layout; "
                              f"{type(world).__name__} has no {', '.join(missing)}")
        if not isinstance(robot_room, bool):
            raise ConfigError(f"robot_room must be true or false, got {robot_room!r}")
        planar = PlanarConfig() if planar is None else planar
        if not isinstance(planar, PlanarConfig):
            raise ConfigError(f"planar must be a tasks.planar.config.PlanarConfig, got {type(planar).__name__}")
        self.world = world
        self.robot_room = robot_room
        self.model_config = dataclasses.replace(planar, robot_room=robot_room, difference_rewards=False,
                                                reward_noise_std=0.0, reward_noise_drift=0.0,
                                                action_noise_probability=0.0, push_force_noise_std=0.0)
        self.model = PlanarWorld(task=world.task, config=self.model_config)
        self.joint_actions = valid_joint_actions(self.model.spec.action_sets, self.model.spec.omega)
        # The noise-free model draws nothing; reset_to asks for a generator all the same.
        self._rng = np.random.default_rng(0)
        self.records: list[LookaheadRecord] = []
        self._last: tuple[int, ...] | None = None

    def reset(self) -> None:
        """Forget the last joint action and the records (``mujoco_trial`` and ``play_round`` call it per round)."""
        self.records = []
        self._last = None

    def act(self, state: int | None = None) -> Decision:
        """The joint action of the largest planar one-step reward from the world's true start.

        Args:
            state: The world state; unused (the oracle reads the ground truth), accepted for the policy interface.
        """
        from tasks.layout import Layout

        obstacles = tuple(self.world.layout.obstacles)
        pose = tuple(float(v) for v in self.world.box_pose)
        goal = tuple(float(v) for v in self.world.goal)
        start, nudge = self._free_start(pose, goal, obstacles)
        if start is None:
            actions = self._last if self._last is not None else self.joint_actions[0]
            record = LookaheadRecord(actions, math.nan, math.nan, True, None)
        else:
            actions, reward = self.best(Layout(start, goal, obstacles))
            record = LookaheadRecord(actions, reward, nudge, False, start)
        self.records.append(record)
        self._last = actions
        return Decision(actions, 0)

    def rewards(self, layout: Any) -> np.ndarray:
        """The planar one-step reward of each of ``joint_actions`` from `layout`'s start (a ``tasks.layout.Layout``).

        Raises:
            ConfigError: the planar world refuses the start (the box overlaps an obstacle or crosses a wall).
        """
        model, rng = self.model, self._rng
        out = np.empty(len(self.joint_actions))
        for k, joint in enumerate(self.joint_actions):
            model.reset_to(layout, rng)
            out[k] = model.step(joint).reward
        return out

    def best(self, layout: Any) -> tuple[tuple[int, ...], float]:
        """The joint action of the largest planar reward from `layout`'s start (ties: the lowest index), and that
        reward."""
        rewards = self.rewards(layout)
        k = int(np.argmax(rewards))  # the first maximum
        return self.joint_actions[k], float(rewards[k])

    def _free_start(self, pose: tuple[float, float, float], goal: tuple[float, float], obstacles: tuple
                    ) -> tuple[tuple[float, float, float] | None, float]:
        """The start the planar world takes: `pose`, or `pose` moved out of contact; and how far it moved [m]."""
        from tasks.layout import Layout
        from tasks.planar import physics

        def takes(p) -> bool:
            try:
                self.model.reset_to(Layout(p, goal, obstacles), self._rng)
            except ConfigError:
                return False
            return True

        if takes(pose):
            return pose, 0.0
        x, y, yaw = pose
        c, s = math.cos(yaw), math.sin(yaw)
        a, b = self.model.task.half_extents
        dx = dy = 0.0
        for o in obstacles:
            if physics.box_hits_disc(x, y, c, s, a, b, o.x, o.y, o.radius):
                d = math.hypot(x - o.x, y - o.y)
                if d > 0.0:
                    dx, dy = dx + (x - o.x) / d, dy + (y - o.y) / d
        if physics.box_hits_walls(x, y, c, s, a, b, self.model.task.arena_size / 2):
            d = math.hypot(x, y)
            if d > 0.0:
                dx, dy = dx - x / d, dy - y / d
        norm = math.hypot(dx, dy)
        if norm == 0.0:
            return None, math.nan
        dx, dy = dx / norm, dy / norm
        for k in range(1, int(round(MAX_NUDGE / NUDGE_STEP)) + 1):
            shift = k * NUDGE_STEP
            moved = (x + shift * dx, y + shift * dy, yaw)
            if takes(moved):
                return moved, shift
        return None, math.nan
