"""A Kalman reward filter that can assign credit (beyond the paper): key (i, s, a_i), observation noise Σ₂ > 0.

**Why the paper's filter cannot.** With the paper's ``state`` key every robot feeds the same (s, g), so the
robots' filters are identical and r_i says nothing about robot i's action. With Σ₂ = 0 (paper eq. (6)) the
filter also believes every g exactly: P(key, key) only shrinks, and b absorbs each step's deviation, so
x(key) stops averaging over the other robots' choices. Neither is a bug of the implementation; the model
leaves no room for the part of g that robot i did not cause.

**This filter** (:class:`CreditKalmanRewardEstimator`) keeps the paper's model of b (random walk with drift,
eq. (4); μ_b and σ_w² held, or re-estimated as in Section III.C with ``estimate_drift``) and changes two
things:

- the key is (i, s, a_i): robot i's own action in s. By default (``joint``) one filter holds every robot's
  keys and observes g = Σ_i r(i, s, a_i) + b + v, splitting g into one additive term per robot; in the
  ``per_robot`` mode each robot has its own filter and observes g = r(s, a_i) + b + v;
- the observation has a noise v ~ N(0, Σ₂): whatever the additive terms do not explain (the other robots'
  contribution in the ``per_robot`` mode), which changes from step to step. Σ₂ is estimated online from
  the innovations ν = g − C x̂, whose variance is C P̂ Cᵀ + Σ₂ (innovation-based adaptive estimation,
  Mehra 1970): over the last `window` steps, Σ₂ = max(Σ₂_min, mean(ν²) − mean(C P̂ Cᵀ)). During the first
  `window` steps it stays at Σ₂₀.

With Σ₂ > 0 the gain on a key falls as the key is seen again, so x(key) becomes a precision-weighted mean of
g − b over the key's visits: the expected global reward of robot i's action in s, marginalised over the other
robots' choices, with the common drift b removed.

**Covariance.** The filter keeps P diagonal: per key its variance P(k, k), and P(b, b); the covariances an
update creates are dropped (a decoupled Kalman filter, see the class). A step costs O(keys observed), not
O(keys²). It is an approximation of the full (K+1)-dimensional filter with the same Σ₂;
``tests/sqkf/test_credit_filter.py`` checks its first step against the full filter and its estimates against
known additive rewards.

`CreditSQKFLearner` (learner name ``sqkf_credit``) is sequential Q-learning (`SequentialQLearner`) that
learns from x(s, a_i) of this filter.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numba import njit

from sqkf._validate import non_negative, positive, positive_int
from sqkf.errors import ConfigError
from sqkf.local_reward import LocalRewardModel, filters_state_dict, load_filters_state_dict
from sqkf.noise import MIN_WINDOW, NoiseParameterEstimator
from sqkf.sequential import SequentialQLearner
from sqkf.spec import TaskSpec

# Slots of the scalar state array `_s` shared with the kernel: b, P(b, b), μ_b, σ_w², Σ₂, σ_r².
_B, _PBB, _MU, _SW2, _R, _SR2 = range(6)
_MAX_KEYS = 16  # keys per observation (one per robot in the joint mode)


@njit(cache=True)
def _credit_step(keys: np.ndarray, g: float, x: np.ndarray, p: np.ndarray, s: np.ndarray,
                 out: np.ndarray) -> tuple[float, float]:  # pragma: no cover - compiled
    """One predict/update of the decoupled filter observing g = Σ_{k in keys} r(k) + b + v.

    Writes x(k) after the update into `out` (len(keys),) and returns (ν, C P̂ Cᵀ). keys: distinct keys
    (n,) int64; x, p (K,); s (6,).
    """
    n = keys.shape[0]
    b = s[0] + s[2]  # predict: x̂(b) = b + μ_b, P̂(b, b) = P(b, b) + σ_w²
    pbb = s[1] + s[3]
    prior = pbb  # C P̂ Cᵀ with C = Σ e_k + e_b and a diagonal P̂
    predicted = b
    for i in range(n):  # predict: P̂(k, k) = P(k, k) + σ_r² at the observed keys
        k = keys[i]
        p[k] += s[5]
        prior += p[k]
        predicted += x[k]
    big_s = prior + s[4]
    gain = (g - predicted) / big_s
    for i in range(n):  # v = P̂ Cᵀ is P̂(k, k) at each observed key and P̂(b, b) at b
        k = keys[i]
        pk = p[k]
        x[k] += pk * gain
        p[k] = pk - pk * pk / big_s
        out[i] = x[k]
    s[0] = b + pbb * gain
    s[1] = pbb - pbb * pbb / big_s
    return g - predicted, prior


class CreditKalmanRewardEstimator:
    """Estimates r(key) from g = r(key) + b + v, v ~ N(0, Σ₂), with Σ₂ and the noise of b estimated online.

    See the module docstring for the model. State: x (K,) and b; P(k, k) (K,), P(k, b) (K,) and P(b, b).
    Start: x = 0, b = 0, P = I, μ_b = `mu_b`, σ_w² = `sigma_w2`, Σ₂ = `sigma_v2`.

    **Decoupled covariance.** P is kept diagonal (the decoupled Kalman filter of Puskorius and Feldkamp,
    1991): after each update the covariances it creates, between the observed keys and with b, are dropped.
    A step then costs O(keys observed), P stays positive definite (each P(k, k) shrinks by the factor
    1 − P(k, k)/S with S > P(k, k)), and the first update from P = I equals the full filter's. Kept, the
    covariances with b made the filter diverge here (variances < 0 within 2,000 planar steps).

    Args:
        n_keys: K, the number of keys (|S|·m_i for key (s, a_i)).
        sigma_w2: σ_w² [reward² per step] of b's random walk, held during the warm-up.
        mu_b: μ_b [reward per step], b's drift, held during the warm-up.
        sigma_v2: Σ₂₀ [reward²], the observation noise variance held during the warm-up.
        sigma_r2: σ_r² [reward² per step], process noise added to P(k, k) when key k is observed, so that a
            key's estimate keeps following the other robots as their policies change (0: the paper's A = I
            with no noise on r).
        window: n > 200: the warm-up length and the window of both online estimates.
        sigma_w2_min: Floor of the estimated σ_w².
        sigma_v2_min: Floor of the estimated Σ₂, > 0 so that the innovation variance stays > 0.
        estimate_sigma_v2: Re-estimate Σ₂ online from the innovations (default True); False holds Σ₂₀.
        estimate_drift: Re-estimate μ_b and σ_w² online as the paper's Section III.C does (default False: held
            at `mu_b`, `sigma_w2`). Off by default because, measured here, the estimate feeds on itself: the
            filter's own corrections move b, and their spread is read back as σ_w² (0.82 after 500 planar
            rounds of `CreditSQKFLearner`, seed 0, where the world's b is 0; Σ₂ fell to its floor meanwhile).

    Raises:
        ConfigError: an argument out of range.
    """

    def __init__(self, n_keys: int, *, sigma_w2: float = 0.1, mu_b: float = 0.0, sigma_v2: float = 1.0,
                 sigma_r2: float = 0.0, window: int = 250, sigma_w2_min: float = 1e-8, sigma_v2_min: float = 1e-4,
                 estimate_sigma_v2: bool = True, estimate_drift: bool = False) -> None:
        self.n_keys = positive_int("n_keys", n_keys)
        if isinstance(window, bool) or int(window) != window or window < MIN_WINDOW:
            raise ConfigError(f"window must be an integer > 200 (paper Section III.C), got {window!r}")
        self.window = int(window)
        self.sigma_v2_min = positive("sigma_v2_min", sigma_v2_min)
        sigma_v2 = positive("sigma_v2", sigma_v2)
        sigma_w2 = non_negative("sigma_w2", sigma_w2)
        self.estimate_sigma_v2 = bool(estimate_sigma_v2)
        self.noise = NoiseParameterEstimator(window, float(mu_b), sigma_w2, sigma_w2_min) if estimate_drift else None
        self._x = np.zeros(self.n_keys)
        self._p = np.ones(self.n_keys)
        self._s = np.array([0.0, 1.0, float(mu_b), sigma_w2, sigma_v2, non_negative("sigma_r2", sigma_r2)])
        self._innovations = np.zeros((self.window, 2))  # ring of (ν², C P̂ Cᵀ)
        self._keys = [np.zeros(n, dtype=np.int64) for n in range(_MAX_KEYS + 1)]  # scratch by key count
        self._out = [np.zeros(n) for n in range(_MAX_KEYS + 1)]
        self._sum_nu2 = 0.0
        self._sum_prior = 0.0
        self.n_steps = 0

    # ----------------------------------------------------------------------------------------------------
    def update(self, key: int, g: float) -> float:
        """Feed one (key, g), g = r(key) + b + v; return x(key), the credit of the key's action.

        Raises:
            ConfigError: key outside 0..K−1 or g not finite.
        """
        return self.update_many((key,), g)[0]

    def update_many(self, keys: Sequence[int], g: float) -> list[float]:
        """Feed g = Σ_k r(k) + b + v over several distinct keys observed together; return x(k) per key.

        Raises:
            ConfigError: a key outside 0..K−1, a key twice, or g not finite.
        """
        n = len(keys)
        buf = self._keys[n] if n < len(self._keys) else None
        if buf is None:
            raise ConfigError(f"at most {len(self._keys) - 1} keys per observation, got {n}")
        for i, key in enumerate(keys):
            if not 0 <= key < self.n_keys:
                raise ConfigError(f"key must lie in [0, {self.n_keys}), got {key!r}")
            buf[i] = key
        if n > 1 and len(set(keys)) != n:
            raise ConfigError(f"the keys of one observation must be distinct, got {list(keys)}")
        g = float(g)
        if g - g != 0.0:
            raise ConfigError(f"the global reward g must be finite, got {g!r}")
        s = self._s
        out = self._out[n]
        nu, prior = _credit_step(buf, g, self._x, self._p, s, out)
        if self.estimate_sigma_v2:
            self._observe(nu * nu, prior)
        if self.noise is not None:
            s[_MU], s[_SW2] = self.noise.push(s[_B])
        self.n_steps += 1
        return out.tolist()

    def _observe(self, nu2: float, prior: float) -> None:
        """Slide the innovation window and re-estimate Σ₂ once it is full."""
        n = self.window
        t = self.n_steps
        ring = self._innovations
        pos = t % n
        if t >= n:
            self._sum_nu2 -= ring[pos, 0]
            self._sum_prior -= ring[pos, 1]
        ring[pos, 0] = nu2
        ring[pos, 1] = prior
        self._sum_nu2 += nu2
        self._sum_prior += prior
        if t + 1 >= n:
            if (t + 1) % n == 0:  # re-sum so that rounding cannot accumulate
                self._sum_nu2, self._sum_prior = (float(v) for v in ring.sum(axis=0))
            estimate = (self._sum_nu2 - self._sum_prior) / n
            self._s[_R] = estimate if estimate > self.sigma_v2_min else self.sigma_v2_min

    # ----------------------------------------------------------------------------------------------------
    def reward(self, key: int) -> float:
        """x(key)."""
        return float(self._x[key])

    @property
    def b(self) -> float:
        """The current estimate of b."""
        return float(self._s[_B])

    @property
    def sigma_v2(self) -> float:
        """Σ₂, the observation-noise variance in use."""
        return float(self._s[_R])

    @property
    def sigma_w2(self) -> float:
        """σ_w², the variance of b's increments in use."""
        return float(self._s[_SW2])

    @property
    def mu_b(self) -> float:
        """μ_b, the drift of b in use."""
        return float(self._s[_MU])

    @property
    def x(self) -> np.ndarray:
        """(r(1) .. r(K), b), shape (K+1,)."""
        return np.append(self._x, self._s[_B])

    def variances(self) -> tuple[np.ndarray, float]:
        """(P(k, k) (K,), P(b, b)), copies."""
        return self._p.copy(), float(self._s[_PBB])

    def state_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"x": self._x.copy(), "p": self._p.copy(),
                               "scalars": self._s.copy(), "innovations": self._innovations.copy(),
                               "sums": np.array([self._sum_nu2, self._sum_prior]), "n_steps": self.n_steps}
        if self.noise is not None:
            out.update({f"noise/{k}": v for k, v in self.noise.state_dict().items()})
        return out

    def load_state_dict(self, state: dict[str, Any]) -> None:
        x = np.asarray(state["x"], dtype=float)
        if x.shape != (self.n_keys,):
            raise ConfigError(f"credit filter state has {x.shape[0]} keys, this filter {self.n_keys}")
        self._x[:] = x
        self._p[:] = state["p"]
        self._s[:] = state["scalars"]
        self._innovations[:] = state["innovations"]
        self._sum_nu2, self._sum_prior = (float(v) for v in state["sums"])
        self.n_steps = int(state["n_steps"])
        if self.noise is not None:
            self.noise.load_state_dict({k[len("noise/"):]: v for k, v in state.items() if k.startswith("noise/")})


#: How the robots' credit filters are arranged (see `CreditLocalReward`).
CREDIT_MODES = ("joint", "per_robot")


class CreditLocalReward(LocalRewardModel):
    """r_i = x(i, s, a_i) of a `CreditKalmanRewardEstimator` fed with g.

    Modes:

    - ``joint`` (default): one filter for the team with keys (i, s, a_i) and the observation
      g = Σ_i r(i, s, a_i) + b + v, so the robots' contributions are estimated together: a least-squares
      split of g into one additive term per robot, which under additive rewards is the difference reward.
    - ``per_robot``: one filter per robot with keys (s, a_i) and g = r(s, a_i) + b + v: robot i's x is the
      mean global reward of its action, the other robots' choices averaged out into v.

    Args:
        n_states: |S|.
        action_set_sizes: m_i per robot, world order.
        mode: ``joint`` or ``per_robot``.
        **filter_params: Passed to every filter.

    Raises:
        ConfigError: unknown mode.
    """

    def __init__(self, n_states: int, action_set_sizes: Sequence[int], mode: str = "joint",
                 **filter_params: Any) -> None:
        if mode not in CREDIT_MODES:
            raise ConfigError(f"credit_mode must be one of {list(CREDIT_MODES)}, got {mode!r}")
        self.mode = mode
        self._m = [int(m) for m in action_set_sizes]
        sizes = [n_states * m for m in self._m]
        if mode == "joint":
            self._offsets = [sum(sizes[:i]) for i in range(len(sizes))]
            self.filters = [CreditKalmanRewardEstimator(sum(sizes), **filter_params)]
        else:
            self.filters = [CreditKalmanRewardEstimator(size, **filter_params) for size in sizes]

    def local_rewards(self, state: int, action_indices: Sequence[int], g: float) -> list[float]:
        m = self._m
        if self.mode == "joint":
            offsets = self._offsets
            keys = [offsets[i] + state * m[i] + a for i, a in enumerate(action_indices)]
            return self.filters[0].update_many(keys, g)
        return [f.update(state * m[i] + action_indices[i], g) for i, f in enumerate(self.filters)]

    def state_dict(self) -> dict[str, Any]:
        return filters_state_dict(self.filters)

    def load_state_dict(self, state: dict[str, Any]) -> None:
        load_filters_state_dict(self.filters, state)


class CreditSQKFLearner(SequentialQLearner):
    """Sequential Q-learning from the credit filter's estimates (beyond the paper; see the module docstring).

    Args:
        spec, rng: See `Learner`.
        credit_mode: ``joint`` (default) or ``per_robot`` (see `CreditLocalReward`).
        sigma_v2: Σ₂₀, the warm-up observation-noise variance, default 1.0.
        window: n > 200 of the online estimates, default 250.
        sigma_w2: σ_w², the variance of b's increments, held fixed unless `estimate_drift`; default 1e-4.
        sigma_r2: σ_r², the process noise on the credits (see `CreditKalmanRewardEstimator`), default 0.01.
            Measured (500 planar rounds, seeds 0 and 1, joint mode): mean |r_i − d_i| over the last 5,000 steps
            0.503 with 0.01 against 0.694 with 0; training success over the last 200 rounds 0.570 and 0.448.
        estimate_sigma_v2, estimate_drift: See `CreditKalmanRewardEstimator`.
        **kwargs: See `SequentialQLearner`.
    """

    name = "sqkf_credit"

    def __init__(self, spec: TaskSpec, rng: np.random.Generator, *, credit_mode: str = "joint",
                 sigma_w2: float = 1e-4, sigma_v2: float = 1.0, sigma_r2: float = 0.01, window: int = 250,
                 estimate_sigma_v2: bool = True, estimate_drift: bool = False, **kwargs: Any) -> None:
        self._credit = {"mode": credit_mode, "sigma_w2": float(sigma_w2), "sigma_v2": float(sigma_v2),
                        "sigma_r2": float(sigma_r2),
                        "window": int(window), "estimate_sigma_v2": bool(estimate_sigma_v2),
                        "estimate_drift": bool(estimate_drift)}
        super().__init__(spec, rng, **kwargs)
        self.params.update({"credit_mode": credit_mode, "observation_noise": "estimated",
                            **{k: v for k, v in self._credit.items() if k != "mode"}})

    def _build_reward_model(self) -> LocalRewardModel:
        params = dict(self._credit)
        mode = params.pop("mode")
        return CreditLocalReward(self.spec.n_states, self._m, mode, **params)
