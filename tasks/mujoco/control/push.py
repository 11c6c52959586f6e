"""Push: a robot drives into its face for a set duration at a set speed, holding its heading, then stops.

The heading is the one the robot had when its push began (from its own pose estimate), held with a small
proportional correction, so a robot that meets the face slightly askew does not swing the box further.
"""

from __future__ import annotations

import math

from sqkf.errors import ConfigError
from tasks.mujoco.control.maneuvers import wrap

__all__ = ["PushController"]


class PushController:
    """One robot's push.

    Args:
        duration: How long the robot drives forward [s].
        speed: Forward speed requested [m/s].
        heading_gain: Turn rate per radian of heading error [1/s].
    """

    def __init__(self, duration: float = 4.0, speed: float = 0.3, heading_gain: float = 1.0):
        for name, value in (("push duration [s]", duration), ("push speed [m/s]", speed),
                            ("push heading_gain [1/s]", heading_gain)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
                raise ConfigError(f"{name} must be a finite number >= 0, got {value!r}")
        self.duration = float(duration)
        self.speed = float(speed)
        self.heading_gain = float(heading_gain)
        self.heading: float | None = None
        self.elapsed = 0.0

    @property
    def pushing(self) -> bool:
        """Started and not yet over."""
        return self.heading is not None and self.elapsed < self.duration - 1e-9

    @property
    def done(self) -> bool:
        return self.heading is not None and self.elapsed >= self.duration - 1e-9

    def start(self, pose) -> None:
        """Begin the push from pose estimate (x, y, θ) [m, rad]."""
        self.heading = float(pose[2])
        self.elapsed = 0.0

    def step(self, pose, dt: float) -> tuple[float, float]:
        """The twist (v [m/s], ω [rad/s]) for the next ``dt`` [s]; (0, 0) before the start and after the end."""
        if not self.pushing:
            return 0.0, 0.0
        self.elapsed += dt
        return self.speed, self.heading_gain * wrap(self.heading - float(pose[2]))
