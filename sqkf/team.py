"""Team Q-learning: one table over conflict-free joint actions, learned from g."""

from __future__ import annotations

import itertools

import numpy as np

from sqkf.errors import ConfigError
from sqkf.learner import Decision, LearnInfo
from sqkf.spec import TaskSpec
from sqkf.tabular import DEFAULT_EPSILON, DEFAULT_MU, TabularQLearner


def valid_joint_actions(action_sets: tuple[tuple[int, ...], ...],
                        omega: frozenset[int]) -> list[tuple[int, ...]]:
    """All joint actions (world robot order) in which no action outside Ω is taken twice, in product order."""
    out = []
    for joint in itertools.product(*action_sets):
        busy = [a for a in joint if a not in omega]
        if len(busy) == len(set(busy)):
            out.append(joint)
    return out


class TeamQLearner(TabularQLearner):
    """Q(s, joint) over the conflict-free joint actions only, shape (|S|, n_valid_joint).

    The valid joint actions are enumerated once (`valid_joint_actions`; with Ω empty and m actions each there
    are m!/(m−n)!). The team chooses by joint Boltzmann over them and learns eq. (2) from g.

    Table entries: in a distributed setting every robot holds a copy of the joint table, so
    `q_table_entries()` gives |S|·n_valid_joint for each robot (their sum is the total); `q_tables()` returns
    the one table.
    """

    name = "team_q"

    def __init__(self, spec: TaskSpec, rng: np.random.Generator, *, epsilon: float = DEFAULT_EPSILON,
                 mu: float = DEFAULT_MU, tau0: float = 0.99, tau_decay: float = 0.999,
                 tau_min: float = 0.01) -> None:
        super().__init__(spec, rng, epsilon=epsilon, mu=mu, tau0=tau0, tau_decay=tau_decay, tau_min=tau_min)
        self.joint_actions = valid_joint_actions(spec.action_sets, spec.omega)
        self._joint_index = {j: k for k, j in enumerate(self.joint_actions)}
        self._table = np.zeros((spec.n_states, len(self.joint_actions)))
        self._decisions = [Decision(j, 0) for j in self.joint_actions]
        self._n_states = spec.n_states

    def act(self, state: int) -> Decision:
        if not 0 <= state < self._n_states:
            raise ConfigError(f"state must lie in [0, {self._n_states}), got {state!r}")
        # `boltzmann_probabilities`, its checks done once here (τ > 0 by the schedule, the row never empty).
        z = self._table[state]
        e = np.exp((z - z.max()) / self.temperature.tau)
        p = e / e.sum()
        k = int(np.searchsorted(np.cumsum(p), self.rng.random() * p.sum(), side="right"))
        return self._decisions[min(k, len(p) - 1)]

    def learn(self, state: int, actions: tuple[int, ...], reward: float, next_state: int,
              terminal: bool) -> LearnInfo:
        k = self._joint_index.get(actions if type(actions) is tuple else tuple(actions))
        if k is None:
            self._action_indices(actions)  # a clear error for actions outside the action sets
            raise ConfigError(f"joint action {tuple(actions)} is not conflict-free")
        g = float(reward)
        self._q_update(self._table, (state, k), g, next_state, terminal)
        self._end_step()
        return LearnInfo(np.full(self.n_robots, g))

    def q_tables(self) -> list[np.ndarray]:
        return [self._table]

    def q_table_entries(self) -> list[int]:
        return [int(self._table.size)] * self.n_robots
