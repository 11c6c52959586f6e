"""Push: a robot drives into its face for a set duration at a set speed, square to the face, then stops.

The heading is the one the robot had when its push began (from its own pose estimate), held with a small
proportional correction, so a robot that meets the face slightly askew does not swing the box further.
While the robot's laser sees the face, the held heading follows it (``track``): the robot stays square to a
box that turns under the push, and, where a corner shows how far it has slid along the face, it steers back
toward its pushing location by at most ``max_steer``. Holding one world heading instead lets a turning box
slide the robot along its face, off its location and into a peer or round a corner (measured: 0.68 m in one
4 s push of three robots).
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
        lateral_gain: Steering toward the pushing location per metre slid along the face [rad/m].
        max_steer: Largest steering angle off the face's normal toward the pushing location [rad].
    """

    def __init__(self, duration: float = 4.0, speed: float = 0.3, heading_gain: float = 1.0,
                 lateral_gain: float = 1.5, max_steer: float = math.radians(12.0)):
        for name, value in (("push duration [s]", duration), ("push speed [m/s]", speed),
                            ("push heading_gain [1/s]", heading_gain), ("push lateral_gain [rad/m]", lateral_gain),
                            ("push max_steer [rad]", max_steer)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
                raise ConfigError(f"{name} must be a finite number >= 0, got {value!r}")
        self.duration = float(duration)
        self.speed = float(speed)
        self.heading_gain = float(heading_gain)
        self.lateral_gain = float(lateral_gain)
        self.max_steer = float(max_steer)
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

    def track(self, face_direction: float, lateral: float | None = None) -> None:
        """Follow the face the laser sees: hold ``face_direction`` (the face's inward normal in the world
        [rad]), turned toward the pushing location by ``lateral`` (its offset to the robot's left along the
        face [m]; None where no corner shows it). Ignored before the start and after the end."""
        if not self.pushing:
            return
        steer = 0.0 if lateral is None else max(-self.max_steer, min(self.max_steer, self.lateral_gain * lateral))
        self.heading = wrap(float(face_direction) + steer)

    def step(self, pose, dt: float) -> tuple[float, float]:
        """The twist (v [m/s], ω [rad/s]) for the next ``dt`` [s]; (0, 0) before the start and after the end."""
        if not self.pushing:
            return 0.0, 0.0
        self.elapsed += dt
        return self.speed, self.heading_gain * wrap(self.heading - float(pose[2]))
