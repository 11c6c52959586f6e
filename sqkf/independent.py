"""Single-agent Q-learning baselines: each robot learns Q_i(s, a_i) and all choose at once."""

from __future__ import annotations

from typing import Any

import numpy as np

from sqkf.boltzmann import boltzmann_index
from sqkf.errors import NoAvailableActionError
from sqkf.learner import Decision, LearnInfo
from sqkf.spec import TaskSpec
from sqkf.tabular import DEFAULT_EPSILON, DEFAULT_MU, KalmanMixin, TabularQLearner


class IndependentQLearner(TabularQLearner):
    """Each robot keeps Q_i(s, a_i), shape (|S|, m_i), and picks by Boltzmann over all of Λ_i at once.

    Conflict rule: robots keep their choice in the world's robot order (robot 0 first). A later robot whose
    choice is not in Ω and was already taken is moved to its greedy action argmax Q_i(s, ·) among the
    actions still free (ties: first in Λ_i). Each such move counts as one conflict in `Decision.conflicts`.
    The robot learns with the action it executed. r_i = g.

    Args: see `TabularQLearner`.
    """

    name = "independent_q"

    def __init__(self, spec: TaskSpec, rng: np.random.Generator, *, epsilon: float = DEFAULT_EPSILON,
                 mu: float = DEFAULT_MU, tau0: float = 0.99, tau_decay: float = 0.999,
                 tau_min: float = 0.01) -> None:
        super().__init__(spec, rng, epsilon=epsilon, mu=mu, tau0=tau0, tau_decay=tau_decay, tau_min=tau_min)
        self._tables = [np.zeros((spec.n_states, m)) for m in self._m]
        self._omega_set = set(spec.omega)

    def act(self, state: int) -> Decision:
        tau = self.temperature.tau
        rand = self.rng.random
        rows = [t[state].tolist() for t in self._tables]
        wanted = [boltzmann_index(q, tau, rand()) for q in rows]
        taken: set[int] = set()
        actions = []
        conflicts = 0
        for robot, k in enumerate(wanted):
            aset = self._action_sets[robot]
            a = aset[k]
            if a in taken:
                free = [c for c, b in enumerate(aset) if b not in taken]
                if not free:
                    raise NoAvailableActionError(
                        f"no free action for robot {robot}: all of {list(aset)} were taken ({sorted(taken)})")
                q = rows[robot]
                a = aset[max(free, key=lambda c: q[c])]
                conflicts += 1
            actions.append(a)
            if a not in self._omega_set:
                taken.add(a)
        return Decision(tuple(actions), conflicts)

    def learn(self, state: int, actions: tuple[int, ...], reward: float, next_state: int,
              terminal: bool) -> LearnInfo:
        ai = self._action_indices(actions)
        r = self.reward_model.local_rewards(state, ai, reward)
        for robot, t in enumerate(self._tables):
            self._q_update(t, (state, ai[robot]), r[robot], next_state, terminal)
        self._end_step()
        return LearnInfo(np.asarray(r))

    def q_tables(self) -> list[np.ndarray]:
        return list(self._tables)


class ChangFilterQLearner(KalmanMixin, IndependentQLearner):
    """Single-agent Q-learning with the Chang, Ho & Kaelbling (NIPS 2003) reward filter.

    The same `KalmanRewardEstimator` with a guessed, fixed σ_w² and zero-mean noise (μ_b = 0, no online
    estimation). Key s by default (one shared filter, as in `SQKFLearner`).

    Args:
        sigma_w2: The fixed σ_w², default 0.1.
        key_mode: ``state`` or ``state_action``.
        **kwargs: See `IndependentQLearner`.
    """

    name = "independent_q_chang"

    def __init__(self, spec: TaskSpec, rng: np.random.Generator, *, sigma_w2: float = 0.1,
                 key_mode: str = "state", **kwargs: Any) -> None:
        self._kalman = {"key_mode": key_mode, "sigma_w2": float(sigma_w2), "mu_b": 0.0,
                        "estimate_noise": False}
        super().__init__(spec, rng, **kwargs)
        self.params.update(self._kalman)
