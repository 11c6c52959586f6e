"""Wheel-velocity control: a body twist (v, ω) becomes the two wheel-speed commands of a Pioneer.

A differential drive (3-DX) and a skid steer (3-AT, one command per side) both follow

    ω_L = (v − ω b / 2) / r,    ω_R = (v + ω b / 2) / r

with r the rolling radius and b the *effective* track width: for the 3-AT's skid steer b is the calibrated
width (``tasks.mujoco.calibration``), which is far wider than the geometric track because the wheels scrub
sideways in a turn. The geometry is read from each robot at run time (``drive_geometry``), never hard-coded.

Before the conversion the twist passes ARIA-like limits, as the Pioneer firmware applies them to every
motion command: the speed and the turn rate are clipped to their maxima and each may change by at most its
acceleration (or deceleration) times the control period. Then, if either wheel would exceed its speed
limit, both wheel speeds are scaled down together, so the path's curvature is kept, and the result is clipped
to the action spec.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from sqkf.errors import ConfigError

__all__ = ["AccelerationLimits", "DriveGeometry", "WheelVelocityController", "drive_geometry", "twist_to_wheels"]


def _positive(name: str, value) -> float:
    if not (isinstance(value, (int, float, np.floating)) and math.isfinite(value) and value > 0.0):
        raise ConfigError(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class AccelerationLimits:
    """Acceleration limits of the motion commands (ARIA's ``TransAccel``, ``TransDecel``, ``RotAccel``,
    ``RotDecel``).

    The defaults are 300 mm/s² and 100 °/s², the values the project's issue gives as ARIA's defaults for
    the Pioneers (chosen: not checked against ARIA's parameter files here).

    Attributes:
        trans_accel: Largest increase of |v| per second [m/s²].
        trans_decel: Largest decrease of |v| per second [m/s²].
        rot_accel: Largest increase of |ω| per second [rad/s²].
        rot_decel: Largest decrease of |ω| per second [rad/s²].
    """

    trans_accel: float = 0.3
    trans_decel: float = 0.3
    rot_accel: float = math.radians(100.0)
    rot_decel: float = math.radians(100.0)

    def __post_init__(self) -> None:
        for name in ("trans_accel", "trans_decel", "rot_accel", "rot_decel"):
            _positive(f"AccelerationLimits.{name} [m/s^2 or rad/s^2]", getattr(self, name))


class DriveGeometry(NamedTuple):
    """What the wheel-speed conversion needs to know about one robot.

    Attributes:
        wheel_radius: Rolling radius r [m].
        track_width: Effective track width b [m] (calibrated; for a skid steer far above the geometric one).
        max_wheel_speed: Wheel speed limit of the action spec [rad/s].
    """

    wheel_radius: float
    track_width: float
    max_wheel_speed: float


def drive_geometry(task, index: int) -> DriveGeometry:
    """The drive geometry of robot ``index`` of a ``BoxPushing`` task, read at run time.

    It uses the calibrated odometry constants the task's dead reckoning uses (``task.odometry_constants``),
    and the robot's own ``wheel_radius`` and ``track_width`` where the task has none.
    """
    robot = task.robots[index]
    constants = getattr(task, "odometry_constants", None)
    if constants is not None and len(constants) > index:
        radius, track = (float(v) for v in constants[index])
    else:
        radius, track = float(robot.wheel_radius), float(robot.track_width)
    return DriveGeometry(radius, track, float(robot.max_wheel_speed))


def twist_to_wheels(v: float, omega: float, geometry: DriveGeometry) -> np.ndarray:
    """Wheel speeds (left, right) [rad/s] of a body twist, scaled together into the wheel speed limit.

    Args:
        v: Forward speed [m/s].
        omega: Turn rate, counter-clockwise positive [rad/s].
        geometry: The robot's drive geometry.

    Returns:
        (2,) wheel speeds [rad/s].
    """
    if not (math.isfinite(v) and math.isfinite(omega)):
        raise ConfigError(f"a twist must be finite (v [m/s], omega [rad/s]), got ({v!r}, {omega!r})")
    r, b, limit = geometry
    wheels = np.array([(v - omega * b / 2.0) / r, (v + omega * b / 2.0) / r])
    peak = float(np.max(np.abs(wheels)))
    if peak > limit:
        wheels *= limit / peak
    return np.clip(wheels, -limit, limit)


def _ramp(current: float, target: float, accel: float, decel: float, dt: float) -> float:
    """Move ``current`` toward ``target`` within one period ``dt``: |value| grows by at most accel·dt and
    shrinks by at most decel·dt; through zero it brakes first and accelerates for the rest of the period."""
    if current * target < 0.0:
        brake_time = abs(current) / decel
        if brake_time >= dt:
            return current - math.copysign(decel * dt, current)
        return math.copysign(min(abs(target), accel * (dt - brake_time)), target)
    if abs(target) > abs(current):
        return current + math.copysign(min(accel * dt, abs(target) - abs(current)), target)
    return current + math.copysign(min(decel * dt, abs(current - target)), target - current)


class WheelVelocityController:
    """Turns twist requests into wheel commands of one robot, one control period at a time.

    Args:
        geometry: The robot's drive geometry (``drive_geometry``).
        dt: Control period [s] (the task's control timestep).
        max_speed: Largest |v| [m/s].
        max_turn_rate: Largest |ω| [rad/s].
        limits: Acceleration limits.
    """

    def __init__(self, geometry: DriveGeometry, dt: float, max_speed: float, max_turn_rate: float,
                 limits: AccelerationLimits | None = None):
        _positive("wheel_radius [m]", geometry.wheel_radius)
        _positive("track_width [m]", geometry.track_width)
        _positive("max_wheel_speed [rad/s]", geometry.max_wheel_speed)
        self.geometry = DriveGeometry(*(float(x) for x in geometry))
        self.dt = _positive("dt [s]", dt)
        self.max_speed = _positive("max_speed [m/s]", max_speed)
        self.max_turn_rate = _positive("max_turn_rate [rad/s]", max_turn_rate)
        self.limits = limits or AccelerationLimits()
        self._v = 0.0
        self._omega = 0.0

    @property
    def twist(self) -> tuple[float, float]:
        """The last commanded (v [m/s], ω [rad/s]) after the limits."""
        return self._v, self._omega

    def reset(self) -> None:
        """Forget the last command (the robot stands still)."""
        self._v = self._omega = 0.0

    def command(self, v: float, omega: float) -> np.ndarray:
        """The wheel speeds (2,) [rad/s] that realize the requested twist as far as the limits allow.

        Args:
            v: Requested forward speed [m/s].
            omega: Requested turn rate [rad/s].
        """
        if not (math.isfinite(v) and math.isfinite(omega)):
            raise ConfigError(f"a twist must be finite (v [m/s], omega [rad/s]), got ({v!r}, {omega!r})")
        lim = self.limits
        v = min(max(float(v), -self.max_speed), self.max_speed)
        omega = min(max(float(omega), -self.max_turn_rate), self.max_turn_rate)
        self._v = _ramp(self._v, v, lim.trans_accel, lim.trans_decel, self.dt)
        self._omega = _ramp(self._omega, omega, lim.rot_accel, lim.rot_decel, self.dt)
        return twist_to_wheels(self._v, self._omega, self.geometry)

    def stop(self) -> np.ndarray:
        """Brake toward standstill within the deceleration limits."""
        return self.command(0.0, 0.0)
