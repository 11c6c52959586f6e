"""Reference Kalman reward estimator on `filterpy.kalman.KalmanFilter`, for tests and small key counts."""

from __future__ import annotations

import numpy as np

from sqkf._validate import non_negative, positive_int
from sqkf.errors import ConfigError
from sqkf.kalman import DEGENERATE_S_RTOL
from sqkf.noise import MIN_WINDOW


class ReferenceKalmanRewardEstimator:
    """The full (K+1)-dimensional filter of `KalmanRewardEstimator`, run by filterpy.

    Same constructor and `update` API. Each step calls `KalmanFilter.predict(u, B, F=I, Q=Σ₁)` and then
    `update(g, R=0, H=C)`. filterpy's update inverts S with `inv` (which raises on S = 0) and uses the
    Joseph form (I − KC)P̂(I − KC)ᵀ + K R Kᵀ, which with R = 0 equals (I − KC)P̂ in exact arithmetic. A zero
    innovation variance is handled before filterpy sees it, by the same documented rule as the fast path:
    skip the update. The noise estimate is recomputed from scratch from the window of b-estimates every
    step (numpy `diff`), independently of `NoiseParameterEstimator`'s running sums.

    Cost: O(K³) per step (about 0.5–1 s at K+1 = 2049); use it only for small K or a few steps.
    """

    def __init__(self, n_keys: int, *, sigma_w2: float = 0.1, mu_b: float = 0.0, estimate_noise: bool = False,
                 window: int = 250, sigma_w2_min: float = 1e-8) -> None:
        from filterpy.kalman import KalmanFilter  # lazy: filterpy is needed only for the reference

        self.n_keys = positive_int("n_keys", n_keys)
        self.sigma_w2 = non_negative("sigma_w2", sigma_w2)
        self.mu_b = float(mu_b)
        if estimate_noise and (int(window) != window or window < MIN_WINDOW):
            raise ConfigError(f"window must be an integer > 200 (paper Section III.C), got {window!r}")
        self.estimate_noise = bool(estimate_noise)
        self.window = int(window)
        self.sigma_w2_min = float(sigma_w2_min)
        self._b_history: list[float] = []
        self.n_steps = 0
        self.n_degenerate = 0
        dim = self.n_keys + 1
        kf = KalmanFilter(dim_x=dim, dim_z=1, dim_u=dim)
        kf.x = np.zeros((dim, 1))
        kf.P = np.eye(dim)
        kf.F = np.eye(dim)
        kf.R = np.zeros((1, 1))
        self._B = np.zeros((dim, dim))
        self._B[-1, -1] = 1.0
        self._kf = kf

    def update(self, key: int, g: float) -> float:
        if not 0 <= key < self.n_keys:
            raise ConfigError(f"key must lie in [0, {self.n_keys}), got {key}")
        kf = self._kf
        dim = self.n_keys + 1
        u = np.zeros((dim, 1))
        u[-1, 0] = self.mu_b
        Q = np.zeros((dim, dim))
        Q[-1, -1] = self.sigma_w2
        kf.predict(u=u, B=self._B, F=kf.F, Q=Q)
        H = np.zeros((1, dim))
        H[0, key] = 1.0
        H[0, -1] = 1.0
        S = float((H @ kf.P @ H.T)[0, 0])
        if S <= DEGENERATE_S_RTOL * (kf.P[key, key] + kf.P[-1, -1]):
            self.n_degenerate += 1
        else:
            kf.update(np.array([[g]]), R=np.zeros((1, 1)), H=H)
        self.n_steps += 1
        if self.estimate_noise:
            self._b_history.append(float(kf.x[-1, 0]))
            n = self.window
            if len(self._b_history) >= n:
                d = np.diff(np.asarray(self._b_history[-n:]))
                self.mu_b = float(d.sum() / (n - 1))
                var = float(((d - self.mu_b) ** 2).sum() / (n - 1))
                self.sigma_w2 = max(var, self.sigma_w2_min)
        return float(kf.x[key, 0])

    def set_state(self, x: np.ndarray, P: np.ndarray) -> None:
        """Replace x, shape (K+1,), and P, shape (K+1, K+1), e.g. to start from a trained filter."""
        dim = self.n_keys + 1
        self._kf.x = np.asarray(x, dtype=float).reshape(dim, 1).copy()
        self._kf.P = np.asarray(P, dtype=float).reshape(dim, dim).copy()

    def reward(self, key: int) -> float:
        return float(self._kf.x[key, 0])

    @property
    def b(self) -> float:
        return float(self._kf.x[-1, 0])

    @property
    def x(self) -> np.ndarray:
        return self._kf.x[:, 0].copy()

    @property
    def P(self) -> np.ndarray:
        return np.array(self._kf.P)
