"""Single-agent Q-learning baselines: each robot learns Q_i(s, a_i) and all choose at once."""

from __future__ import annotations

from typing import Any

import numpy as np

from sqkf.boltzmann import boltzmann_index
from sqkf.errors import ConfigError, NoAvailableActionError
from sqkf.independent_kernels import choose_independent, update_independent
from sqkf.learner import Decision, LearnInfo
from sqkf.spec import TaskSpec
from sqkf.tabular import DEFAULT_EPSILON, DEFAULT_MU, KalmanMixin, TabularQLearner


class IndependentQLearner(TabularQLearner):
    """Each robot keeps Q_i(s, a_i), shape (|S|, m_i), and picks by Boltzmann over all of Λ_i at once.

    Conflict rule: robots keep their choice in the world's robot order (robot 0 first). A later robot whose
    choice is not in Ω and was already taken is moved to its greedy action argmax Q_i(s, ·) among the
    actions still free (ties: first in Λ_i). Each such move counts as one conflict in `Decision.conflicts`.
    The robot learns with the action it executed. r_i = g.

    Args:
        spec, rng, epsilon, mu, tau0, tau_decay, tau_min: See `TabularQLearner`.
        compiled: Run the per-step arithmetic in the compiled kernels of `sqkf.independent_kernels` (default);
            False runs the same operations in Python and numpy, the reference they are tested against bit for
            bit.
    """

    name = "independent_q"

    def __init__(self, spec: TaskSpec, rng: np.random.Generator, *, epsilon: float = DEFAULT_EPSILON,
                 mu: float = DEFAULT_MU, tau0: float = 0.99, tau_decay: float = 0.999,
                 tau_min: float = 0.01, compiled: bool = True) -> None:
        self.compiled = bool(compiled)
        super().__init__(spec, rng, epsilon=epsilon, mu=mu, tau0=tau0, tau_decay=tau_decay, tau_min=tau_min)
        # The tables are views of one flat buffer (the kernels' layout).
        sizes = [spec.n_states * m for m in self._m]
        self._q = np.zeros(sum(sizes))
        offsets = [sum(sizes[:i]) for i in range(len(sizes))]
        self._tables = [self._q[o:o + z].reshape(spec.n_states, m) for o, z, m in zip(offsets, sizes, self._m)]
        self._omega_set = set(spec.omega)
        self._offsets = np.asarray(offsets, dtype=np.int64)
        self._m_np = np.asarray(self._m, dtype=np.int64)
        self._ids = np.zeros((self.n_robots, max(self._m)), dtype=np.int64)
        for robot, aset in enumerate(self._action_sets):
            self._ids[robot, :len(aset)] = aset
        self._ids_flat = self._ids.reshape(-1)  # the kernel's view
        self._u = np.zeros(self.n_robots)  # the uniform draws of one choice
        self._shared = np.zeros(spec.n_actions, dtype=np.uint8)
        self._shared[list(self._omega_set)] = 1
        self._taken = np.zeros(spec.n_actions, dtype=np.uint8)
        self._out = np.zeros(self.n_robots, dtype=np.int64)
        self._ai = np.zeros(self.n_robots, dtype=np.int64)
        self._r = np.zeros(self.n_robots)
        self._n_states = spec.n_states

    def _check_state(self, name: str, state: int) -> None:
        if not 0 <= state < self._n_states:
            raise ConfigError(f"{name} must lie in [0, {self._n_states}), got {state!r}")

    def act(self, state: int) -> Decision:
        if not 0 <= state < self._n_states:
            self._check_state("state", state)
        if not self.compiled:
            return self._act_reference(state)
        out = self._out
        fn, st = self._draws()  # the kernel draws rng.random(n_robots) itself
        conflicts = choose_independent(state, self.temperature.tau, fn, st, self._u, self._q, self._offsets,
                                       self._m_np, self._ids_flat, self._shared, self._taken, out)
        if conflicts < 0:
            robot = -1 - conflicts
            taken = sorted({a for a in out.tolist()[:robot] if a not in self._omega_set})
            raise NoAvailableActionError(f"no free action for robot {robot}: all of "
                                         f"{list(self._action_sets[robot])} were taken ({taken})")
        return Decision(tuple(out.tolist()), conflicts)

    def _act_reference(self, state: int) -> Decision:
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
        ai = self._indices(actions)
        if not (0 <= state < self._n_states and 0 <= next_state < self._n_states):
            self._check_state("state", state)
            self._check_state("next_state", next_state)
        r = self.reward_model.local_rewards(state, ai, reward)
        if self.compiled:
            a, rr = self._ai, self._r
            for i in range(self.n_robots):
                a[i] = ai[i]
                rr[i] = r[i]
            update_independent(state, next_state, 1 if terminal else 0, a, rr, self.epsilon, self.mu, self._q,
                               self._offsets, self._m_np)
            local = rr.copy()
        else:
            for robot, t in enumerate(self._tables):
                self._q_update(t, (state, ai[robot]), r[robot], next_state, terminal)
            local = np.asarray(r)
        self._end_step()
        return LearnInfo(local)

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
