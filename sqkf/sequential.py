"""Sequential Q-learning (paper Section II) and SQKF, sequential Q-learning with Kalman rewards."""

from __future__ import annotations

from typing import Any

import numpy as np

from sqkf.boltzmann import boltzmann_index
from sqkf.errors import ConfigError, NoAvailableActionError
from sqkf.learner import Decision, LearnInfo
from sqkf.order import RobotOrder
from sqkf.spec import TaskSpec
from sqkf.tabular import DEFAULT_EPSILON, DEFAULT_MU, KalmanMixin, TabularQLearner


class SequentialQLearner(TabularQLearner):
    """Robots choose one after another; robot i sees a^1..a^{i−1} and never takes what they took (Δ_i).

    The robot at sequence position i (1-based) keeps a dense table Q_i of shape (|S|, m_1, .., m_i), indexed
    by the state and the action *indices* (into each robot's own Λ) of the robots at positions 1..i. It
    chooses by Boltzmann over Q_i(s, a^1..a^{i−1}, ·) restricted to Δ_i and learns with eq. (2) from r_i.
    This class learns from g directly (r_i = g): the "sequential Q without the filter" ablation.
    `SQKFLearner` adds the Kalman reward estimate.

    Order: ``fixed`` draws the sequence once from the rng (`rng.permutation`) at construction.
    ``adaptive`` (see `RobotOrder`) re-sorts the robots by recent mean r_i; the tables then belong to the
    sequence *positions*, and a robot that moves to position i takes over position i's table, so the
    option needs all action sets equal (ConfigError otherwise).

    Args:
        spec, rng: See `Learner`.
        epsilon, mu, tau0, tau_decay, tau_min: See `TabularQLearner` (defaults ε = 0.2, μ = 0.9).
        order: ``fixed`` or ``adaptive``.
        reorder_every: Steps between re-sorts for ``adaptive``.
    """

    name = "sequential_q"

    def __init__(self, spec: TaskSpec, rng: np.random.Generator, *, epsilon: float = DEFAULT_EPSILON,
                 mu: float = DEFAULT_MU, tau0: float = 0.99, tau_decay: float = 0.999, tau_min: float = 0.01,
                 order: str = "fixed", reorder_every: int = 500) -> None:
        super().__init__(spec, rng, epsilon=epsilon, mu=mu, tau0=tau0, tau_decay=tau_decay, tau_min=tau_min)
        self.order = RobotOrder(spec.n_robots, rng, order, reorder_every)
        if order == "adaptive" and len(set(spec.action_sets)) > 1:
            raise ConfigError("order 'adaptive' needs all robots to have the same action set; "
                              "use order 'fixed' for heterogeneous action sets")
        self.params.update({"order": order, "reorder_every": int(reorder_every)})
        seq = self.order.sequence
        shape = [spec.n_states]
        self._tables: list[np.ndarray] = []  # by sequence position
        for robot in seq:
            shape.append(self._m[robot])
            self._tables.append(np.zeros(shape))
        self._omega_set = set(spec.omega)

    # ----------------------------------------------------------------------------------------------------
    @property
    def sequence(self) -> list[int]:
        """sequence[pos] = world index of the robot choosing at position pos."""
        return list(self.order.sequence)

    def act(self, state: int) -> Decision:
        seq = self.order.sequence
        tau = self.temperature.tau
        omega = self._omega_set
        rand = self.rng.random
        blocked: set[int] = set()
        idx: list[int] = []
        actions = [0] * self.n_robots
        for pos, robot in enumerate(seq):
            aset = self._action_sets[robot]
            q = self._tables[pos][(state, *idx)].tolist()
            if blocked:
                avail = [k for k, a in enumerate(aset) if a not in blocked]
                if not avail:
                    raise NoAvailableActionError(
                        f"no action available for robot {robot} at sequence position {pos}: all of "
                        f"{list(aset)} were taken by earlier robots ({sorted(blocked)}) and are not in Omega"
                    )
                k = avail[boltzmann_index([q[c] for c in avail], tau, rand())]
            else:
                k = boltzmann_index(q, tau, rand())
            idx.append(k)
            a = aset[k]
            actions[robot] = a
            if a not in omega:
                blocked.add(a)
        return Decision(tuple(actions), 0)

    def learn(self, state: int, actions: tuple[int, ...], reward: float, next_state: int,
              terminal: bool) -> LearnInfo:
        ai = self._action_indices(actions)
        r = self.reward_model.local_rewards(state, ai, reward)
        seq = self.order.sequence
        key = [state]
        for pos, robot in enumerate(seq):
            key.append(ai[robot])
            self._q_update(self._tables[pos], tuple(key), r[robot], next_state, terminal)
        self._end_step()
        self.order.observe(r)
        return LearnInfo(np.asarray(r))

    def q_tables(self) -> list[np.ndarray]:
        out: list[np.ndarray] = [None] * self.n_robots  # type: ignore[list-item]
        for pos, robot in enumerate(self.order.sequence):
            out[robot] = self._tables[pos]
        return out

    def _own_tables(self) -> list[np.ndarray]:
        return self._tables

    def state_dict(self) -> dict[str, Any]:
        out = super().state_dict()
        out.update({f"order/{k}": v for k, v in self.order.state_dict().items()})
        return out

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self.order.load_state_dict({k[len("order/"):]: v for k, v in state.items() if k.startswith("order/")})


class SQKFLearner(KalmanMixin, SequentialQLearner):
    """SQKF: sequential Q-learning that learns from the Kalman estimate r_i = x(key) (paper Sections II–III).

    In the ``state`` key mode one filter is shared by all robots (their inputs are identical; see
    `KalmanLocalReward`).

    Args:
        key_mode: ``state`` (paper, key = s) or ``state_action`` (key = (s, a_i)).
        sigma_w2: σ0², the warm-up (or fixed) noise variance, default 0.1.
        estimate_noise: Online μ_b/σ_w² estimation (paper III.C), default True.
        window: n of the noise estimator, > 200, default 250.
        sigma_w2_min: Floor of the estimated σ_w², default 1e-8.
        **kwargs: See `SequentialQLearner`.
    """

    name = "sqkf"

    def __init__(self, spec: TaskSpec, rng: np.random.Generator, *, key_mode: str = "state",
                 sigma_w2: float = 0.1, estimate_noise: bool = True, window: int = 250,
                 sigma_w2_min: float = 1e-8, **kwargs: Any) -> None:
        self._kalman = {"key_mode": key_mode, "sigma_w2": float(sigma_w2), "mu_b": 0.0,
                        "estimate_noise": bool(estimate_noise), "window": int(window),
                        "sigma_w2_min": float(sigma_w2_min)}
        super().__init__(spec, rng, **kwargs)
        self.params.update(self._kalman)
