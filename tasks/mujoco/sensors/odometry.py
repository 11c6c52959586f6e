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
encoders alone. The step is compiled (``dead_reckoning_step``, numba), so that the task's per-step code can
advance every robot's estimate in one compiled call; ``DeadReckoning`` wraps it for one robot.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from sqkf.errors import ConfigError

__all__ = ["DeadReckoning", "dead_reckoning_step", "wrap_angle", "STATE_SIZE"]

_TAU = 2.0 * math.pi
#: Length of a dead-reckoning state: x [m], y [m], θ [rad], last left and right wheel angle [rad], distance [m].
STATE_SIZE = 6


def wrap_angle(angle):
    """Wrap an angle [rad] (scalar or array) to [-π, π)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


@njit(cache=True)
def _wrap(angle: float) -> float:
    """Scalar wrap to [-π, π)."""
    return (angle + math.pi) % _TAU - math.pi


@njit(cache=True)
def dead_reckoning_step(state, left_angle, right_angle, compass, use_compass, wheel_radius, track_width, gain):
    """Integrate one step into ``state`` (``STATE_SIZE``,) in place (compiled; see the module docstring):
    new wheel angles [rad] and, if ``use_compass``, a compass heading [rad] with complementary gain ``gain``."""
    d_left = left_angle - state[3]
    d_right = right_angle - state[4]
    state[3] = left_angle
    state[4] = right_angle
    ds = 0.5 * wheel_radius * (d_right + d_left)
    theta_prev = state[2]
    theta = theta_prev + wheel_radius * (d_right - d_left) / track_width
    if use_compass and gain > 0.0:
        theta += gain * _wrap(compass - theta)
    theta = _wrap(theta)
    theta_mid = theta_prev + 0.5 * _wrap(theta - theta_prev)
    state[0] += ds * math.cos(theta_mid)
    state[1] += ds * math.sin(theta_mid)
    state[2] = theta
    state[5] += abs(ds)


class DeadReckoning:
    """Pose estimate (x [m], y [m], θ [rad]) of one differential- or skid-steer robot.

    Args:
        wheel_radius: Rolling radius used to turn wheel angles into distance [m].
        track_width: Track width used for the encoder yaw increment [m] (for a skid steer, its calibrated
            effective track width).
        compass_gain: k in [0, 1], see the module docstring.
        state: Optional float64 array (``STATE_SIZE``,) to keep the state in (the task keeps the team's
            states in one array that its compiled per-step code advances).
    """

    def __init__(self, wheel_radius: float, track_width: float, compass_gain: float = 0.2, state=None):
        if not wheel_radius > 0:
            raise ConfigError(f"odometry wheel_radius must be > 0 [m], got {wheel_radius!r}")
        if not track_width > 0:
            raise ConfigError(f"odometry track_width must be > 0 [m], got {track_width!r}")
        if not 0.0 <= compass_gain <= 1.0:
            raise ConfigError(f"odometry compass_gain must lie in [0, 1], got {compass_gain!r}")
        self.wheel_radius = float(wheel_radius)
        self.track_width = float(track_width)
        self.compass_gain = float(compass_gain)
        self._state = np.zeros(STATE_SIZE) if state is None else state
        if self._state.shape != (STATE_SIZE,) or self._state.dtype != np.float64:
            raise ValueError(f"a dead-reckoning state is a float64 array of shape ({STATE_SIZE},)")
        self._state[:] = 0.0

    @property
    def pose(self) -> np.ndarray:
        """The estimate (x [m], y [m], θ [rad]), a new array at each access."""
        return self._state[:3].copy()

    @pose.setter
    def pose(self, pose) -> None:
        self._state[:3] = [float(v) for v in pose]

    @property
    def distance(self) -> float:
        """Total path length driven according to the encoders since the last reset [m]."""
        return float(self._state[5])

    def reset(self, pose: np.ndarray, left_angle: float, right_angle: float) -> None:
        """Start from a known pose (x, y, θ) and the current encoder angles [rad]."""
        x, y, theta = (float(v) for v in pose)
        self._state[:] = [x, y, _wrap(theta), float(left_angle), float(right_angle), 0.0]

    def update(self, left_angle: float, right_angle: float, compass: float | None) -> np.ndarray:
        """Integrate new encoder angles [rad] and a compass heading [rad] (None: no compass); return the pose."""
        self.advance(float(left_angle), float(right_angle), None if compass is None else float(compass))
        return self.pose

    def advance(self, left_angle: float, right_angle: float, compass: float | None) -> None:
        """`update` for Python floats, without building the pose array."""
        dead_reckoning_step(self._state, left_angle, right_angle, 0.0 if compass is None else compass,
                            compass is not None, self.wheel_radius, self.track_width, self.compass_gain)

    def state(self) -> tuple[float, float, float]:
        """The estimate (x, y, θ) as Python floats."""
        x, y, theta = self._state[:3].tolist()
        return x, y, theta
