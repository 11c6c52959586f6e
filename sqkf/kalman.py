"""Kalman-filter reward estimation, fast exact path (paper Section III, models (5) and (6))."""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.linalg.blas import dsyr

from sqkf._validate import non_negative, positive_int
from sqkf.errors import ConfigError
from sqkf.noise import NoiseParameterEstimator

#: An innovation variance S = C P̂ Cᵀ at or below this fraction of P̂(key,key) + P̂(b,b) counts as zero.
DEGENERATE_S_RTOL = 1e-12

_INITIAL_CAPACITY = 8


class KalmanRewardEstimator:
    """Estimates the local reward r(key) from the global reward g = r(key) + b (paper models (5)/(6)).

    State x = (r(1) .. r(K), b), length K+1, with x0 = 0, P0 = I, A = I and Σ₂ = 0. Each `update(key, g)`:

    - predict: x̂ = x + B·u with u = (0..0, μ_b), P̂ = P + Σ₁ with Σ₁ = σ_w² in the last entry only;
    - update with C = e_key + e_b: S = C P̂ Cᵀ, K = P̂Cᵀ/S, x = x̂ + K(g − C x̂), P = (I − KC)P̂;
    - return x(key), the r_i that the learner uses.

    **Why the fast path is exact.** With v = P̂Cᵀ the update is P = P̂ − v vᵀ/S, a rank-1 change. A key j
    that has never been observed has row and column e_j in P (P0 = I, and the predict step only touches b),
    so v_j = P̂(j,key) + P̂(j,b) = 0 whenever j ≠ key; its row, column and x_j therefore never change until
    the key is observed. The filter keeps a dense covariance only over b and the keys seen so far (b in slot
    0), grown by amortised doubling; unused slots hold identity rows, and because v is 0 there the rank-1
    update leaves them unchanged. The update P −= v vᵀ/S is done in place on the lower triangle of a
    Fortran-ordered array with BLAS `dsyr` (measured ~35× faster than a numpy outer product at 2049 and ~4×
    at 8 keys). Results equal the full (K+1)-dimensional filter up to rounding; `tests/sqkf/test_kalman.py`
    checks this.

    **Zero innovation variance.** If S ≤ `DEGENERATE_S_RTOL`·(P̂(key,key) + P̂(b,b)) (e.g. the same key observed
    twice with σ_w² = 0), C x̂ is already known without error: the observation carries no information about
    any direction the filter is uncertain in, and the gain 0/0 is undefined. The update is skipped
    (x = x̂, P = P̂) and counted in `n_degenerate`, whatever the residual g − C x̂ is: with Σ₂ = 0 a nonzero
    residual contradicts the model, and the filter keeps its estimate rather than divide by zero.
    `ReferenceKalmanRewardEstimator` follows the same rule.

    Args:
        n_keys: K, the number of keys (|S| in `state` key mode, |S|·m_i in `state_action` mode).
        sigma_w2: σ_w² [reward² per step], fixed, or the warm-up value when `estimate_noise` is True.
        mu_b: μ_b [reward per step], the drift of b, fixed or the warm-up value.
        estimate_noise: Re-estimate μ_b and σ_w² online (paper Section III.C) with a
            `NoiseParameterEstimator`.
        window: n of the noise estimator (> 200).
        sigma_w2_min: Floor of the online σ_w² estimate.
    """

    def __init__(self, n_keys: int, *, sigma_w2: float = 0.1, mu_b: float = 0.0, estimate_noise: bool = False,
                 window: int = 250, sigma_w2_min: float = 1e-8) -> None:
        self.n_keys = positive_int("n_keys", n_keys)
        self.sigma_w2 = non_negative("sigma_w2", sigma_w2)
        self.mu_b = float(mu_b)
        self.noise = (NoiseParameterEstimator(window, self.mu_b, self.sigma_w2, sigma_w2_min)
                      if estimate_noise else None)
        self.n_steps = 0
        self.n_degenerate = 0
        self._slot = [0] * self.n_keys  # slot of each key in the compact arrays; 0 = not seen yet
        self._keys: list[int] = []  # key of slot 1, 2, ...
        self._alloc(min(_INITIAL_CAPACITY, self.n_keys + 1))

    # ----------------------------------------------------------------------------------------------------
    def _alloc(self, cap: int) -> None:
        P = np.asfortranarray(np.eye(cap))
        x = np.zeros(cap)
        old = getattr(self, "_P", None)
        if old is not None:
            n = self.n_active
            P[:n, :n] = old[:n, :n]
            x[:n] = self._x[:n]
        self._P = P  # (cap, cap), only the lower triangle of the active block is kept up to date
        self._x = x  # (cap,), slot 0 is b
        self._v = np.zeros(cap)  # scratch for P̂Cᵀ; zero outside the active block
        self._cap = cap

    @property
    def n_active(self) -> int:
        """1 + the number of keys seen so far (the size of the dense block)."""
        return 1 + len(self._keys)

    def _add_key(self, key: int) -> int:
        if not 0 <= key < self.n_keys:
            raise ConfigError(f"key must lie in [0, {self.n_keys}), got {key}")
        slot = self.n_active
        if slot >= self._cap:
            self._alloc(min(2 * self._cap, self.n_keys + 1))
        self._keys.append(key)
        self._slot[key] = slot
        return slot

    # ----------------------------------------------------------------------------------------------------
    def update(self, key: int, g: float) -> float:
        """Run one predict and update with the observation g of key `key`; return x(key)."""
        j = self._slot[key] if 0 <= key < self.n_keys else 0
        if j == 0:
            j = self._add_key(key)
        n = len(self._keys) + 1
        P = self._P
        x = self._x
        # Predict (A = I): only b moves.
        x[0] += self.mu_b
        P[0, 0] += self.sigma_w2
        # v = P̂ Cᵀ = P̂[:, key] + P̂[:, b]; only the lower triangle is stored, so column j is P[j:, j] below the
        # diagonal and row P[j, :j] above it.
        v = self._v
        v[:n] = P[:n, 0]
        v[j:n] += P[j:n, j]
        v[1:j] += P[j, 1:j]
        v[0] += P[j, 0]
        vj = v[j]
        v0 = v[0]
        S = vj + v0
        if S <= DEGENERATE_S_RTOL * (P[j, j] + P[0, 0]):
            self.n_degenerate += 1
        else:
            xj = x[j]
            resid = g - xj - x[0]
            x[:n] += (resid / S) * v[:n]
            dsyr(-1.0 / S, v, lower=1, a=P, overwrite_a=1)
        self.n_steps += 1
        if self.noise is not None:
            self.mu_b, self.sigma_w2 = self.noise.push(float(x[0]))
        return float(x[j])

    # ----------------------------------------------------------------------------------------------------
    def reward(self, key: int) -> float:
        """x(key), the current local-reward estimate (0 for a key never seen)."""
        j = self._slot[key]
        return float(self._x[j]) if j else 0.0

    @property
    def b(self) -> float:
        """x(K+1), the current estimate of the noise b."""
        return float(self._x[0])

    @property
    def seen_keys(self) -> np.ndarray:
        """Keys observed so far, in the order first seen, shape (n_active − 1,)."""
        return np.asarray(self._keys, dtype=np.int64)

    def compact_covariance(self) -> np.ndarray:
        """The dense block of P over (b, seen keys...) as a symmetric copy, shape (n_active, n_active)."""
        n = self.n_active
        L = np.tril(self._P[:n, :n])
        return L + np.tril(L, -1).T

    @property
    def x(self) -> np.ndarray:
        """The full state (r(1) .. r(K), b), shape (K+1,)."""
        out = np.zeros(self.n_keys + 1)
        n = self.n_active
        out[self._keys] = self._x[1:n]
        out[-1] = self._x[0]
        return out

    @property
    def P(self) -> np.ndarray:
        """The full covariance, built on demand, shape (K+1, K+1). Meant for tests and small K."""
        idx = np.asarray([self.n_keys] + self._keys, dtype=np.int64)
        out = np.eye(self.n_keys + 1)
        out[np.ix_(idx, idx)] = self.compact_covariance()
        return out

    # ----------------------------------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "keys": self.seen_keys,
            "x": self._x[: self.n_active].copy(),
            "P": self.compact_covariance(),
            "mu_b": self.mu_b,
            "sigma_w2": self.sigma_w2,
            "n_steps": self.n_steps,
            "n_degenerate": self.n_degenerate,
        }
        if self.noise is not None:
            out.update({f"noise/{k}": v for k, v in self.noise.state_dict().items()})
        return out

    def load_state_dict(self, state: dict[str, Any]) -> None:
        keys = [int(k) for k in np.asarray(state["keys"]).tolist()]
        n = 1 + len(keys)
        if any(not 0 <= k < self.n_keys for k in keys) or len(set(keys)) != len(keys):
            raise ConfigError(f"filter state holds keys outside [0, {self.n_keys}) or repeated keys")
        cap = min(_INITIAL_CAPACITY, self.n_keys + 1)
        while cap < n:
            cap = min(2 * cap, self.n_keys + 1)
        self._P = None
        self._keys = []
        self._alloc(cap)
        self._slot = [0] * self.n_keys
        for i, k in enumerate(keys):
            self._slot[k] = i + 1
        self._keys = keys
        self._P[:n, :n] = np.asarray(state["P"], dtype=float)
        self._x[:n] = np.asarray(state["x"], dtype=float)
        self.mu_b = float(state["mu_b"])
        self.sigma_w2 = float(state["sigma_w2"])
        self.n_steps = int(state["n_steps"])
        self.n_degenerate = int(state["n_degenerate"])
        if self.noise is not None:
            p = "noise/"
            self.noise.load_state_dict({k[len(p):]: v for k, v in state.items() if k.startswith(p)})
