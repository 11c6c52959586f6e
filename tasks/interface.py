"""The one decision-level interface that both worlds implement.

A world gives the discrete state, the robots' action sets and Ω (through its `spec`), takes the robots'
chosen actions and returns the next state, the global reward, whether the round ended, and an info dict.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, NamedTuple

import numpy as np

from sqkf.spec import TaskSpec
from tasks.layout import Layout


class StepResult(NamedTuple):
    """The outcome of one decision step.

    Attributes:
        state: The next discrete state s' in [0, |S|).
        reward: The global reward g.
        terminated: The round ended at the goal.
        truncated: The round was cut by the step cap or a detected stall.
        info: Diagnostics. Always holds ``reward_terms`` (dict of named terms that sum to ``reward``),
            ``difference_rewards`` (np.ndarray (n_robots,) of g(all) - g(all but i), where the world can
            compute them, else NaN), ``success`` (bool), ``stalled`` (bool) and ``box_pose``
            (np.ndarray (3,): x [m], y [m], yaw [rad]).
    """

    state: int
    reward: float
    terminated: bool
    truncated: bool
    info: dict[str, Any]

    @property
    def done(self) -> bool:
        return self.terminated or self.truncated


class DecisionWorld(ABC):
    """A box-pushing world at the level of decisions (pushing locations)."""

    #: Name used on the command line ("planar", "mujoco").
    name: str = "world"

    @property
    @abstractmethod
    def spec(self) -> TaskSpec:
        """|S|, the action sets Λ_i, Ω and the state encoding's name and version."""

    @abstractmethod
    def reset(self, rng: np.random.Generator, layout: Layout | None = None) -> int:
        """Start a new round from `layout`, or from one drawn from `rng` when None; return the initial state.

        Pass layouts from a :class:`~tasks.layout.LayoutStream` to pair runs: every learner and world with
        seed k then starts round j from the same layout. The world keeps `rng` for the round's own randomness
        (action and reward noise).
        """

    @abstractmethod
    def step(self, actions: tuple[int, ...]) -> StepResult:
        """Execute one pushing action per robot (world robot order)."""
