"""What the tabular Q-learners share: ε, μ, the temperature schedule, the reward model and eq. (2)."""

from __future__ import annotations

from typing import Any

import numpy as np

from sqkf._validate import open_unit
from sqkf.boltzmann import TemperatureSchedule
from sqkf.draw_kernels import GeneratorDraws
from sqkf.errors import ConfigError
from sqkf.learner import Learner
from sqkf.local_reward import GlobalReward, KalmanLocalReward, LocalRewardModel
from sqkf.spec import TaskSpec

#: Default learning rate ε. The paper gives none; 0.2 is a common tabular choice that still averages noise.
DEFAULT_EPSILON = 0.2
#: Default discount rate μ. The paper gives none; 0.9 looks ~10 decision steps ahead.
DEFAULT_MU = 0.9


class TabularQLearner(GeneratorDraws, Learner):
    """Base of the Q-table learners.

    Args:
        spec: Task spec.
        rng: The run's generator.
        epsilon: ε, learning rate of eq. (2), in (0, 1).
        mu: μ, discount rate of eq. (2), in (0, 1).
        tau0, tau_decay, tau_min: Boltzmann temperature schedule (see `TemperatureSchedule`).
    """

    def __init__(self, spec: TaskSpec, rng: np.random.Generator, *, epsilon: float = DEFAULT_EPSILON,
                 mu: float = DEFAULT_MU, tau0: float = 0.99, tau_decay: float = 0.999,
                 tau_min: float = 0.01) -> None:
        super().__init__(spec, rng)
        self.epsilon = open_unit("epsilon", epsilon)
        self.mu = open_unit("mu", mu)
        self.temperature = TemperatureSchedule(tau0, tau_decay, tau_min)
        self.params: dict[str, Any] = {"epsilon": self.epsilon, "mu": self.mu, "tau0": float(tau0),
                                       "tau_decay": float(tau_decay), "tau_min": float(tau_min)}
        self.n_robots = spec.n_robots
        self._action_sets = spec.action_sets
        self._omega = spec.omega
        #: action id → index into Λ_i, per robot
        self._index = [{a: k for k, a in enumerate(s)} for s in spec.action_sets]
        self._m = [len(s) for s in spec.action_sets]
        self._indices_cache: dict[tuple[int, ...], list[int]] = {}  # joint action → indices, validated once
        self.steps = 0
        self.reward_model = self._build_reward_model()

    # ----------------------------------------------------------------------------------------------------
    def _build_reward_model(self) -> LocalRewardModel:
        return GlobalReward(self.n_robots)

    def _action_indices(self, actions: tuple[int, ...]) -> list[int]:
        if len(actions) != self.n_robots:
            raise ConfigError(f"expected {self.n_robots} actions (one per robot), got {len(actions)}")
        try:
            return [self._index[i][a] for i, a in enumerate(actions)]
        except KeyError:
            bad = [(i, a) for i, a in enumerate(actions) if a not in self._index[i]]
            raise ConfigError(f"actions outside the robots' action sets (robot, action): {bad}") from None

    def _indices(self, actions: tuple[int, ...]) -> list[int]:
        """`_action_indices`, looked up once per joint action (the per-step path); do not modify the list."""
        key = actions if type(actions) is tuple else tuple(actions)
        ai = self._indices_cache.get(key)
        if ai is None:
            ai = self._indices_cache[key] = self._action_indices(key)
        return ai

    def _q_update(self, table: np.ndarray, key: tuple[int, ...], r: float, next_state: int,
                  terminal: bool) -> None:
        """Eq. (2): Q ← (1−ε)Q + ε(r + μ·max Q[s']), max over the whole index tuple."""
        boot = 0.0 if terminal else self.mu * float(table[next_state].max())
        table[key] = (1.0 - self.epsilon) * table[key] + self.epsilon * (r + boot)

    def _end_step(self) -> None:
        self.temperature.step()
        self.steps += 1

    @property
    def tau(self) -> float:
        return self.temperature.tau

    # ----------------------------------------------------------------------------------------------------
    def _tables_state(self) -> dict[str, Any]:
        return {f"q_table/{i}": t.copy() for i, t in enumerate(self._own_tables())}

    def _own_tables(self) -> list[np.ndarray]:
        """The tables as stored (state_dict order)."""
        return self.q_tables()

    def state_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"learner": self.name, "steps": self.steps, "tau": self.temperature.tau}
        out.update(self._tables_state())
        out.update({f"reward/{k}": v for k, v in self.reward_model.state_dict().items()})
        return out

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if state.get("learner", self.name) != self.name:
            raise ConfigError(f"state of learner {state.get('learner')!r} cannot load into {self.name!r}")
        for i, t in enumerate(self._own_tables()):
            src = np.asarray(state[f"q_table/{i}"], dtype=float)
            if src.shape != t.shape:
                raise ConfigError(f"q_table/{i} has shape {src.shape}, expected {t.shape}")
            t[...] = src
        self.steps = int(state["steps"])
        self.temperature.tau = float(state["tau"])
        self.reward_model.load_state_dict(
            {k[len("reward/"):]: v for k, v in state.items() if k.startswith("reward/")})


class KalmanMixin:
    """Builds a `KalmanLocalReward` from the filter keyword parameters (set `_kalman` before `__init__`)."""

    _kalman: dict[str, Any]
    spec: TaskSpec
    _m: list[int]

    def _build_reward_model(self) -> LocalRewardModel:
        params = dict(self._kalman)
        key_mode = params.pop("key_mode")
        return KalmanLocalReward(self.spec.n_states, self._m, key_mode, compiled=getattr(self, "compiled", True),
                                 **params)
