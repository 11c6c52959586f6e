"""The global reward g of one decision step, shared by both worlds.

g = w_progress · (d_before − d_after) − w_rotation · |Δψ| − w_collision · [collided]
    + w_goal · [reached] − w_time − w_stall · [stalled] (+ b_t)

where d is the distance from the box centre to the goal [m], Δψ the box's yaw change over the step [rad],
`collided` whether the box hit an obstacle or a wall during the step, and `reached` whether the round
ended at the goal in this step. b_t is the reward noise of paper eq. (4), present only where a world adds it.
All weights live in :class:`RewardWeights`.

The first four terms are the design's. The time and stall penalties are our addition and on by default:
without them a greedy learner finds a lazy fixed point, joint actions whose pushes cancel, earns g = 0 and
stalls (see :class:`RewardWeights`). Set both to 0 for the design's four terms alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from sqkf.errors import ConfigError


@dataclass(frozen=True)
class RewardWeights:
    """The weights of the global reward's terms; the one place they are set.

    The scale is chosen so that an ordinary step is worth O(0.1–1): in the planar world two or three robots
    move the box about 0.15–0.58 m per decision step (see :class:`~tasks.planar.config.PlanarConfig`), which
    gives a progress term of 0.45–1.7 when pushed straight at the goal, while the goal bonus (10) is worth
    several good steps.

    Attributes:
        progress: w_progress, reward per metre the box centre comes closer to the goal [1/m].
        rotation: w_rotation, penalty per radian of box yaw change [1/rad].
        collision: w_collision, penalty for a step in which the box hits an obstacle or a wall.
        goal: w_goal, bonus for the step that brings the box centre into the goal radius.
        time: w_time, penalty per decision step.
        stall: w_stall, penalty for the step on which a stall ends the round. With w_time = 0.1 and
            w_stall = 2, plain sequential Q-learning in the planar world reached the goal in about half the
            rounds over 3,000 rounds, against a fifth with both at 0. That was measured with the planar
            world's earlier defaults (a 15 kg box, 70 N and 50 N pushes), under which 48 of the 120
            conflict-free joint actions left the box still and earned g = 0 otherwise; with the defaults
            calibrated to the MuJoCo models 8 of 120 do.
    """

    progress: float = 3.0
    rotation: float = 0.5
    collision: float = 1.0
    goal: float = 10.0
    time: float = 0.1
    stall: float = 2.0

    def __post_init__(self) -> None:
        for name in ("progress", "rotation", "collision", "goal", "time", "stall"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
                raise ConfigError(f"reward weight {name} must be a finite number >= 0, got {value!r}")


class RewardTerms(NamedTuple):
    """The signed terms of one step's global reward; they sum to :attr:`total`.

    Attributes:
        progress: w_progress · (d_before − d_after).
        rotation: −w_rotation · |Δψ| (≤ 0).
        collision: −w_collision when the box collided, else 0.
        goal: w_goal when the goal was reached, else 0.
        noise: The reward noise b_t that the world added (0 when off).
        time: −w_time (0 when off).
        stall: −w_stall when a stall ended the round in this step, else 0.
    """

    progress: float
    rotation: float
    collision: float
    goal: float
    noise: float
    time: float = 0.0
    stall: float = 0.0

    @property
    def total(self) -> float:
        """The global reward g, the sum of the terms."""
        return (self.progress + self.rotation + self.collision + self.goal + self.time + self.stall
                + self.noise)

    def as_dict(self) -> dict[str, float]:
        """The terms by name (the ``reward_terms`` entry of a step's info)."""
        return {"progress": self.progress, "rotation": self.rotation, "collision": self.collision,
                "goal": self.goal, "time": self.time, "stall": self.stall, "noise": self.noise}


def global_reward(weights: RewardWeights, distance_before: float, distance_after: float,
                  yaw_change: float, collided: bool, reached: bool, noise: float = 0.0,
                  stalled: bool = False) -> RewardTerms:
    """The terms of the global reward g of one decision step.

    Args:
        weights: The reward weights.
        distance_before: Box centre to goal at the start of the step [m].
        distance_after: Box centre to goal at the end of the step [m].
        yaw_change: Box yaw change over the step [rad]; only its magnitude counts.
        collided: The box hit an obstacle or a wall during the step.
        reached: The box centre came within the goal radius during the step.
        noise: Reward noise b_t to add (paper eq. (4)); 0 for the noise-free reward.
        stalled: A stall ended the round in this step.

    Returns:
        The named terms; ``.total`` is g.
    """
    return RewardTerms(
        progress=weights.progress * (distance_before - distance_after),
        rotation=-weights.rotation * abs(yaw_change),
        collision=-weights.collision if collided else 0.0,
        goal=weights.goal if reached else 0.0,
        noise=noise,
        time=-weights.time,
        stall=-weights.stall if stalled else 0.0,
    )


def global_reward_total(weights: RewardWeights, distance_before: float, distance_after: float,
                        yaw_change: float, collided: bool, reached: bool, stalled: bool = False) -> float:
    """The noise-free g alone, without building the terms (the counterfactual steps' fast path).

    Equal to ``global_reward(...).total`` with ``noise=0``.
    """
    g = weights.progress * (distance_before - distance_after) - weights.rotation * abs(yaw_change)
    if collided:
        g -= weights.collision
    if reached:
        g += weights.goal
    if stalled:
        g -= weights.stall
    return g - weights.time
