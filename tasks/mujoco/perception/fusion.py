"""The team's box estimate from the robots' shared ones, and the search when nobody sees the box.

**Fusion.** Each robot that sees the box shares its estimate in the world frame (its own box estimate put
there from its dead-reckoned pose). The team's estimate is the average of the shared ones weighted by their
laser support (returns on the identified faces); the yaw is averaged on the circle. A robot that does not
see the box uses the team's estimate, as in the paper.

**Search.** When nobody sees the box, the robots search: each first turns in place (left) for
``rotate_time``, then wanders: drives ahead, and turns away while its laser sees something nearer than
``clearance`` ahead. The search is bounded by ``max_time``; running out counts as a failed round.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from tasks.mujoco.perception.box_estimate import wrap
from tasks.mujoco.validation import check_number

__all__ = ["SearchConfig", "fuse_estimates", "search_command"]


def fuse_estimates(poses: Sequence[np.ndarray], weights: Sequence[float]) -> np.ndarray | None:
    """The weighted average (3,) of box poses (x [m], y [m], yaw [rad]) in the world frame, the yaw on the
    circle; None for no pose."""
    if not len(poses):
        return None
    p = np.asarray(poses, dtype=float).reshape(-1, 3)
    w = np.maximum(np.asarray(weights, dtype=float), 1e-9)
    xy = (w[:, None] * p[:, :2]).sum(0) / w.sum()
    # The box's yaw is defined modulo 2π; the faces identify it fully, so a plain circular mean.
    yaw = math.atan2(float(np.sum(w * np.sin(p[:, 2]))), float(np.sum(w * np.cos(p[:, 2]))))
    return np.array([xy[0], xy[1], wrap(yaw)])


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
