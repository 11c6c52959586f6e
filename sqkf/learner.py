"""The one small interface that every learner implements.

A run drives a learner like this::

    decision = learner.act(state)                    # joint action, one per robot (world robot order)
    result = world.step(decision.actions)
    info = learner.learn(state, decision.actions, result.reward, result.state, result.terminated)

or, while the round goes on, ``local, decision = learner.learn_act(state, actions, reward, next_state)`` for
the pair of calls (`Learner.learn_act`).

`learn` receives only the global reward g. Learners never see the world's difference rewards.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, NamedTuple

import numpy as np

from sqkf.spec import TaskSpec


class Decision(NamedTuple):
    """A joint action chosen for one decision step.

    Attributes:
        actions: One action per robot, indexed by the world's robot order (not the learner's sequence).
        conflicts: How many robots were moved off a location that another robot had already taken
            (0 for sequential and team learners, which never produce conflicts).
    """

    actions: tuple[int, ...]
    conflicts: int


class LearnInfo(NamedTuple):
    """What a learner did with one transition.

    Attributes:
        local_rewards: The reward r_i each robot learned from, shape (n_robots,). The global reward for
            unfiltered learners, the Kalman estimate x(key) for filtered ones.
    """

    local_rewards: np.ndarray  # (n_robots,)


class Learner(ABC):
    """A multirobot Q-learner behind one small interface.

    Args:
        spec: The world's task spec (|S|, Λ_i, Ω).
        rng: The run's one random generator; the learner draws all its randomness from it.
    """

    #: Short name used on the command line and in Q-table files.
    name: str = "learner"

    def __init__(self, spec: TaskSpec, rng: np.random.Generator) -> None:
        self.spec = spec
        self.rng = rng

    @abstractmethod
    def act(self, state: int) -> Decision:
        """Choose a joint action for `state`."""

    @abstractmethod
    def learn(self, state: int, actions: tuple[int, ...], reward: float, next_state: int,
              terminal: bool) -> LearnInfo:
        """Learn from one transition and the global reward g.

        Args:
            terminal: True when the round ended at the goal; the bootstrap term μ·max Q(s') is dropped.
                A round cut by the step cap or a stall is not terminal.
        """

    def learn_act(self, state: int, actions: tuple[int, ...], reward: float, next_state: int
                  ) -> tuple[np.ndarray, Decision]:
        """`learn` from a transition that did not end the round (not terminal), then `act` at `next_state`: the
        step of a round that goes on. Returns (the local rewards r_i that `learn` returned, the decision at
        `next_state`). Learners with a faster path for the pair override it; the results are those of the two
        calls, in this order."""
        local = self.learn(state, actions, reward, next_state, False).local_rewards
        return local, self.act(next_state)

    @abstractmethod
    def q_tables(self) -> list[np.ndarray]:
        """One Q-table per robot in the world's robot order (team learners return one shared table)."""

    @abstractmethod
    def state_dict(self) -> dict[str, Any]:
        """Everything needed to resume learning exactly: tables, filters, temperature, step counters.

        Values are numpy arrays or JSON-serialisable scalars. The rng is not included: the run owns it.
        """

    @abstractmethod
    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what `state_dict` returned."""

    def q_table_entries(self) -> list[int]:
        """Number of Q-table entries per robot, in world robot order."""
        return [int(t.size) for t in self.q_tables()]
