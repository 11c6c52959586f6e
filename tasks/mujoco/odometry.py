"""Dead reckoning from wheel encoders and a compass, as the paper's Pioneers localized themselves.

Wang and de Silva (2010, Section V): "the robots will estimate and update their latest positions and
orientations by recording and analyzing the data from the encoders mounted in their wheels and their compass
sensors". Each robot is given its initial pose; from then on only its own (noisy) sensors update the estimate,
so the error grows with wheel slip and sensor noise.

Per control step, with left and right wheel angle increments Δφ_L, Δφ_R [rad] (for the skid-steer 3-AT the
mean of each side's pair), wheel radius r and (effective) track width b:

    Δs = r (Δφ_R + Δφ_L) / 2,    Δθ_enc = r (Δφ_R − Δφ_L) / b
    θ⁻ = θ + Δθ_enc,             θ = θ⁻ + k · wrap(θ_compass − θ⁻)
    x += Δs cos(θ_mid),  y += Δs sin(θ_mid),  θ_mid = θ_prev + wrap(θ − θ_prev) / 2

k ∈ [0, 1] is the compass gain of a complementary filter: k = 1 trusts the compass alone, k = 0 the
encoders alone.
"""

from __future__ import annotations

import math

import numpy as np

from sqkf.errors import ConfigError

__all__ = ["DeadReckoning", "wrap_angle"]


def wrap_angle(angle):
    """Wrap an angle [rad] (scalar or array) to [-π, π)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def _wrap(angle: float) -> float:
    """Scalar wrap to [-π, π)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


class DeadReckoning:
    """Pose estimate (x [m], y [m], θ [rad]) of one differential- or skid-steer robot.

    Args:
        wheel_radius: Rolling radius used to turn wheel angles into distance [m].
        track_width: Track width used for the encoder yaw increment [m] (for a skid steer, its calibrated
            effective track width).
        compass_gain: k in [0, 1], see the module docstring.
    """

    def __init__(self, wheel_radius: float, track_width: float, compass_gain: float = 0.2):
        if not wheel_radius > 0:
            raise ConfigError(f"odometry wheel_radius must be > 0 [m], got {wheel_radius!r}")
        if not track_width > 0:
            raise ConfigError(f"odometry track_width must be > 0 [m], got {track_width!r}")
        if not 0.0 <= compass_gain <= 1.0:
            raise ConfigError(f"odometry compass_gain must lie in [0, 1], got {compass_gain!r}")
        self.wheel_radius = float(wheel_radius)
        self.track_width = float(track_width)
        self.compass_gain = float(compass_gain)
        # The state in Python floats: scalar arithmetic on three numbers is cheaper than numpy's.
        self._x = self._y = self._theta = 0.0
        self.distance = 0.0  # total path length driven according to the encoders [m]
        self._left = self._right = 0.0

    @property
    def pose(self) -> np.ndarray:
        """The estimate (x [m], y [m], θ [rad]), a new array at each access."""
        return np.array([self._x, self._y, self._theta])

    @pose.setter
    def pose(self, pose) -> None:
        self._x, self._y, self._theta = (float(v) for v in pose)

    def reset(self, pose: np.ndarray, left_angle: float, right_angle: float) -> None:
        """Start from a known pose (x, y, θ) and the current encoder angles [rad]."""
        x, y, theta = (float(v) for v in pose)
        self._x, self._y, self._theta = x, y, _wrap(theta)
        self.distance = 0.0
        self._left, self._right = float(left_angle), float(right_angle)

    def update(self, left_angle: float, right_angle: float, compass: float | None) -> np.ndarray:
        """Integrate new encoder angles [rad] and a compass heading [rad] (None: no compass); return the pose."""
        self.advance(float(left_angle), float(right_angle), None if compass is None else float(compass))
        return self.pose

    def advance(self, left_angle: float, right_angle: float, compass: float | None) -> None:
        """`update` for Python floats, without building the pose array."""
        d_left = left_angle - self._left
        d_right = right_angle - self._right
        self._left = left_angle
        self._right = right_angle
        r = self.wheel_radius
        ds = 0.5 * r * (d_right + d_left)
        theta_prev = self._theta
        theta = theta_prev + r * (d_right - d_left) / self.track_width
        if compass is not None and self.compass_gain > 0.0:
            theta += self.compass_gain * _wrap(compass - theta)
        theta = _wrap(theta)
        theta_mid = theta_prev + 0.5 * _wrap(theta - theta_prev)
        self._x += ds * math.cos(theta_mid)
        self._y += ds * math.sin(theta_mid)
        self._theta = theta
        self.distance += abs(ds)

    def state(self) -> tuple[float, float, float]:
        """The estimate (x, y, θ) as Python floats."""
        return self._x, self._y, self._theta
