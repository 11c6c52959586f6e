"""The elementary motions of a differential drive: turn in place, and follow a straight leg.

Each maneuver maps the robot's pose estimate (x [m], y [m], θ [rad]) at a control step to a requested twist
(v [m/s], ω [rad/s]) and says when it is done. Speeds follow a braking profile v ≤ √(a d) (half of the
deceleration limit's stopping profile, so a 100 ms control period cannot overshoot it) and a proportional
tail v ≤ k d near the end, so the robot stops on its mark without overshooting the acceleration limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["MotionLimits", "Turn", "Leg"]


def wrap(angle: float) -> float:
    """The angle in [−π, π) [rad]."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class MotionLimits:
    """Speeds and tolerances of the approach motions (all chosen).

    Attributes:
        speed: Cruise speed on a leg [m/s].
        turn_rate: Largest turn rate [rad/s].
        trans_decel: Deceleration the braking profile plans with [m/s²].
        rot_decel: Angular deceleration the braking profile plans with [rad/s²].
        position_tolerance: A leg is done this close to its end [m].
        heading_tolerance: A turn is done this close to its heading [rad].
        heading_gain: Turn rate per radian of heading error [1/s].
        lateral_gain: Heading correction per metre of lateral offset from a leg [rad/m].
        distance_gain: Largest speed per metre left near a leg's end [1/s].
        min_turn_rate: Least turn rate requested while a turn is unfinished (a skid steer does not turn at
            all below some rate) [rad/s].
    """

    speed: float = 0.5
    turn_rate: float = 1.2
    trans_decel: float = 0.3
    rot_decel: float = math.radians(100.0)
    position_tolerance: float = 0.005
    heading_tolerance: float = math.radians(1.0)
    heading_gain: float = 2.5
    lateral_gain: float = 3.0
    distance_gain: float = 1.5
    min_turn_rate: float = 0.15


class Turn:
    """Turn in place to a heading.

    Args:
        heading: Target heading θ [rad].
        limits: Motion limits.
    """

    def __init__(self, heading: float, limits: MotionLimits):
        self.heading = float(heading)
        self.limits = limits
        self.done = False

    def step(self, pose) -> tuple[float, float]:
        lim = self.limits
        err = wrap(self.heading - float(pose[2]))
        if abs(err) < lim.heading_tolerance:
            self.done = True
            return 0.0, 0.0
        rate = min(lim.turn_rate, math.sqrt(lim.rot_decel * abs(err)), lim.heading_gain * abs(err))
        return 0.0, math.copysign(max(rate, lim.min_turn_rate), err)


class Leg:
    """Drive along the straight line from ``start`` to ``end``, forward or in reverse, stopping at ``end``.

    The heading is held on the line's direction with a correction toward the line: the reference heading is
    the line's, turned by −atan(k_y · y) for a lateral offset y [m].

    Args:
        start: (x, y) [m] where the leg begins.
        end: (x, y) [m] where the robot stops.
        limits: Motion limits.
        reverse: Drive backward (the robot's rear leads).
        speed: Cruise speed [m/s]; None: ``limits.speed``.
        exit_speed: Speed at which the leg hands over to the next one at a gentle corner [m/s]; the leg is
            then done as its end is reached, without stopping.
    """

    def __init__(self, start, end, limits: MotionLimits, reverse: bool = False, speed: float | None = None,
                 exit_speed: float = 0.0):
        self.start = np.asarray(start, dtype=float)[:2].copy()
        self.end = np.asarray(end, dtype=float)[:2].copy()
        self.limits = limits
        self.reverse = bool(reverse)
        self.speed = limits.speed if speed is None else float(speed)
        self.exit_speed = min(float(exit_speed), self.speed)
        self.done = False

    def retarget(self, end, direction: float) -> None:
        """Move the leg's end to ``end`` (x, y) [m] and its line to pass through it along ``direction`` [rad]."""
        self.end = np.asarray(end, dtype=float)[:2].copy()
        length = max(np.linalg.norm(self.end - self.start), 1.0)
        self.start = self.end - length * np.array([math.cos(direction), math.sin(direction)])

    def remaining(self, pose) -> float:
        """Distance left to the end along the line [m] (negative past it)."""
        axis = self.end - self.start
        length = float(np.linalg.norm(axis))
        if length < 1e-9:
            return 0.0
        return float((self.end - np.asarray(pose[:2], dtype=float)) @ (axis / length))

    def step(self, pose) -> tuple[float, float]:
        lim = self.limits
        axis = self.end - self.start
        length = float(np.linalg.norm(axis))
        u = axis / length if length > 1e-9 else np.array([math.cos(pose[2]), math.sin(pose[2])])
        rel = np.asarray(pose[:2], dtype=float) - self.start
        lateral = float(u[0] * rel[1] - u[1] * rel[0])  # left of the line positive
        left = float((self.end - np.asarray(pose[:2], dtype=float)) @ u)
        exit_speed = self.exit_speed
        if left < max(lim.position_tolerance, exit_speed * 0.1):
            self.done = True
            return (-exit_speed if self.reverse else exit_speed), 0.0
        facing = float(pose[2]) + (math.pi if self.reverse else 0.0)  # the heading the motion leads with
        line = math.atan2(u[1], u[0])
        err = wrap(line - math.atan(lim.lateral_gain * lateral) - facing)
        omega = max(-lim.turn_rate, min(lim.turn_rate, lim.heading_gain * err))
        speed = min(self.speed, math.sqrt(exit_speed ** 2 + lim.trans_decel * left),
                    max(exit_speed, lim.distance_gain * left))
        speed = max(speed, 0.02) * max(0.0, math.cos(err)) if abs(err) < math.radians(30.0) else 0.0
        return (-speed if self.reverse else speed), omega
