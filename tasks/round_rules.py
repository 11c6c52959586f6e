"""How a round ends, the same in both worlds: the goal radius, the step cap and stall detection.

A round **terminates** when the box centre comes within ``goal_radius`` of the goal point during a decision
step: at its end, or along the straight chord of its motion, so that a fast box cannot skip the goal. It is
**truncated** after ``max_decision_steps`` decision steps, or by a **stall**: over the last ``stall_window``
(K) decision steps the box moved less than ``stall_distance`` and turned less than ``stall_rotation``. A step
that reaches the goal is never a stall.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from sqkf.errors import ConfigError

Pose = tuple[float, float, float]  # (x [m], y [m], yaw [rad]), yaw unwrapped so that differences are turns


class Outcome(NamedTuple):
    """How a decision step left the round.

    Attributes:
        terminated: The box reached the goal.
        truncated: The step cap or a stall cut the round.
    """

    terminated: bool
    truncated: bool


@dataclass(frozen=True)
class RoundRules:
    """The goal radius, the step cap and the stall thresholds of a round (see the module docstring).

    Attributes:
        goal_radius: Success radius around the goal point [m].
        max_decision_steps: Cap on decision steps per round.
        stall_window: K, decision steps over which a stall is judged.
        stall_distance: A stall is a box that moved less than this over the last K steps [m] ...
        stall_rotation: ... and turned less than this [rad].
    """

    goal_radius: float
    max_decision_steps: int
    stall_window: int
    stall_distance: float
    stall_rotation: float

    def __post_init__(self) -> None:
        if not (isinstance(self.goal_radius, (int, float)) and math.isfinite(self.goal_radius)
                and self.goal_radius > 0.0):
            raise ConfigError(f"goal_radius must be a finite number > 0 [m], got {self.goal_radius!r}")
        for name in ("max_decision_steps", "stall_window"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ConfigError(f"{name} must be an integer >= 1, got {value!r}")
        for name in ("stall_distance", "stall_rotation"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
                raise ConfigError(f"{name} must be a finite number >= 0, got {value!r}")

    def reached(self, start: tuple[float, float], end: tuple[float, float], goal: tuple[float, float]) -> bool:
        """Whether a box centre moving straight from `start` to `end` (x, y [m]) came within the goal radius."""
        r = self.goal_radius
        gx, gy = goal
        x1, y1 = end
        if math.hypot(gx - x1, gy - y1) <= r:
            return True
        x0, y0 = start
        lx, ly = x1 - x0, y1 - y0
        l2 = lx * lx + ly * ly
        if l2 == 0.0:
            return False
        t = ((gx - x0) * lx + (gy - y0) * ly) / l2
        return 0.0 < t < 1.0 and math.hypot(gx - x0 - t * lx, gy - y0 - t * ly) <= r

    def outcome(self, reached: bool, stalled: bool, steps: int) -> Outcome:
        """The round's state after a step that made `steps` decision steps in all."""
        return Outcome(reached, not reached and (stalled or steps >= self.max_decision_steps))

    def stall_detector(self) -> StallDetector:
        """A new :class:`StallDetector` with these thresholds."""
        return StallDetector(self.stall_window, self.stall_distance, self.stall_rotation)


class StallDetector:
    """Remembers the box's pose over the last K decision steps and judges stalls.

    Per decision step: :meth:`reference` gives the pose that the step's end pose is compared with (None while
    fewer than K steps have been taken), :meth:`still` judges a candidate end pose (the real one, or a
    counterfactual one) against it, and :meth:`record` stores the real end pose.

    Args:
        window: K, decision steps over which a stall is judged (>= 1).
        distance: Largest displacement over K steps that counts as still [m].
        rotation: Largest turn over K steps that counts as still [rad].
    """

    def __init__(self, window: int, distance: float, rotation: float) -> None:
        self._window = window
        self._distance = distance
        self._rotation = rotation
        self._history: list[Pose] = []
        self._steps = 0

    def reset(self, pose: Pose) -> None:
        """Start a round with the box at `pose`."""
        self._history = [pose] * (self._window + 1)
        self._steps = 0

    def reference(self) -> Pose | None:
        """The pose K steps before the end of the coming step, or None when that step cannot stall yet."""
        if self._steps + 1 < self._window:
            return None
        return self._history[(self._steps + 2) % (self._window + 1)]

    def still(self, pose: Pose, reference: Pose | None) -> bool:
        """Whether a box that ends the step at `pose` moved and turned less than the thresholds since `reference`."""
        if reference is None:
            return False
        return (math.hypot(pose[0] - reference[0], pose[1] - reference[1]) < self._distance
                and abs(pose[2] - reference[2]) < self._rotation)

    def record(self, pose: Pose) -> None:
        """Store the step's real end pose."""
        self._steps += 1
        self._history[self._steps % (self._window + 1)] = pose
