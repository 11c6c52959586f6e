"""The search when nobody sees the box (the team's estimate itself is fitted in ``tracking``).

When nobody sees the box, the robots search: each first turns in place (left) for
``rotate_time``, then wanders: drives ahead, and turns away while its laser sees something nearer than
``clearance`` ahead. The search is bounded by ``max_time``; running out counts as a failed round.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tasks.mujoco.validation import check_number

__all__ = ["SearchConfig", "search_command"]


@dataclass(frozen=True)
class SearchConfig:
    """The search when nobody sees the box.

    Attributes:
        rotate_time: Time spent turning in place before wandering [s].
        max_time: Longest search [s]; beyond it the round fails.
        turn_speed: Body turn rate while turning in place [rad/s].
        speed: Forward speed while wandering [m/s].
        clearance: Laser range ahead below which a wandering robot turns away [m].
    """

    rotate_time: float = 12.0
    max_time: float = 40.0
    turn_speed: float = 0.6
    speed: float = 0.25
    clearance: float = 0.6

    def __post_init__(self) -> None:
        check_number("rotate_time", self.rotate_time, 0.0, unit=" [s]")
        check_number("max_time", self.max_time, 0.0, low_open=True, unit=" [s]")
        for name, unit in (("turn_speed", " [rad/s]"), ("speed", " [m/s]"), ("clearance", " [m]")):
            check_number(name, getattr(self, name), 0.0, low_open=True, unit=unit)


def search_command(elapsed: float, laser: np.ndarray, wheel_radius: float, track: float,
                   config: SearchConfig) -> np.ndarray:
    """One robot's (left, right) wheel speeds [rad/s] ``elapsed`` [s] into the search.

    Args:
        elapsed: Time since the search began [s].
        laser: (n_beams,) the robot's laser ranges, right to left [m].
        wheel_radius: Wheel radius [m].
        track: Effective track width [m].
        config: The search's settings.
    """
    turn = 0.5 * config.turn_speed * track / wheel_radius  # wheel speed of a turn in place [rad/s]
    if elapsed < config.rotate_time:
        return np.array([-turn, turn])
    n = len(laser)
    ahead = laser[n // 3: 2 * n // 3]
    if float(np.min(ahead)) < config.clearance:
        # Turn toward the side with more room.
        left_room, right_room = float(np.mean(laser[n // 2:])), float(np.mean(laser[: n // 2]))
        return np.array([-turn, turn]) if left_room >= right_room else np.array([turn, -turn])
    forward = config.speed / wheel_radius
    return np.array([forward, forward])
