"""Geometry and rates of the range finders (the noise lives in `tasks.mujoco.noise`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from sqkf.errors import ConfigError

__all__ = ["SensingConfig", "DEFAULT_SENSING_RADIUS"]

#: The paper's sensing radius: "the sensors are assumed to only detect objects within a radius of 1.5 m" [m].
DEFAULT_SENSING_RADIUS = 1.5


@dataclass(frozen=True)
class SensingConfig:
    """Range-finder geometry.

    Attributes:
        laser_beams: Beams of one 180° laser scan (SICK LMS-2xx at 1° resolution: 181).
        laser_max_range: Laser detection radius [m]; the paper's 1.5 m by default.
        sonar_max_range: Sonar detection radius [m].
        sonar_cone_deg: Full width of a sonar cone [deg] (Polaroid transducers: about 30°).
        sonar_rays: Rays cast across one sonar cone; the sonar reads the nearest.
    """

    laser_beams: int = 181
    laser_max_range: float = DEFAULT_SENSING_RADIUS
    sonar_max_range: float = DEFAULT_SENSING_RADIUS
    sonar_cone_deg: float = 30.0
    sonar_rays: int = 5

    def __post_init__(self) -> None:
        for name in ("laser_beams", "sonar_rays"):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 1):
                raise ConfigError(f"{name} must be an integer >= 1, got {value!r}")
        for name in ("laser_max_range", "sonar_max_range"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise ConfigError(f"{name} must be a finite number > 0 [m], got {value!r}")
        if not 0.0 < self.sonar_cone_deg < 180.0:
            raise ConfigError(f"sonar_cone_deg must lie in (0, 180) deg, got {self.sonar_cone_deg!r}")
