"""Boltzmann action selection (paper eq. (1), with the temperature τ that the printed equation lacks)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from sqkf._validate import positive
from sqkf.errors import ConfigError


def boltzmann_probabilities(q: Sequence[float] | np.ndarray, tau: float) -> np.ndarray:
    """P(a) ∝ exp(Q(a)/τ) over the given Q-values, shape (k,).

    Numerically stable: the largest Q is subtracted before exponentiating, so the largest term is exp(0) = 1
    and the sum is at least 1 (never all-zero, never inf for finite Q).

    Raises:
        ConfigError: τ ≤ 0, or `q` is empty.
    """
    if not tau > 0.0:
        raise ConfigError(f"tau must be > 0, got {tau!r}")
    z = np.asarray(q, dtype=float)
    if z.size == 0:
        raise ConfigError("boltzmann_probabilities needs at least one Q-value, got none")
    e = np.exp((z - z.max()) / tau)
    return e / e.sum()


def boltzmann_index(q: Sequence[float], tau: float, u: float) -> int:
    """Index drawn from `boltzmann_probabilities(q, tau)` by inverting the CDF at the uniform draw u ∈ [0, 1).

    Pure-Python loop: for the handful of actions a robot has this is several times faster than numpy.
    """
    m = max(q)
    w = [math.exp((v - m) / tau) for v in q]
    t = u * sum(w)
    acc = 0.0
    last = len(w) - 1
    for i in range(last):
        acc += w[i]
        if t < acc:
            return i
    return last


class TemperatureSchedule:
    """τ_t = max(τ0 · decay^t, τ_min): τ0 = 0.99, multiplied by 0.999 after every step (paper Section II).

    The floor τ_min (default 0.01) is ours. It keeps Q/τ bounded for bounded Q, so exp((Q − max Q)/τ) cannot
    underflow to zero for every action but the best one (which would make the choice silently greedy) and,
    in the unshifted form of eq. (1), cannot overflow. Without it τ falls below 1e-4 after ~9,200 steps and
    below 1e-300 after ~690,000.

    Args:
        tau0: Starting temperature τ0 (> 0).
        decay: Factor applied after every step, in (0, 1]; the paper's 0.999.
        tau_min: Floor (> 0), at most τ0.
    """

    def __init__(self, tau0: float = 0.99, decay: float = 0.999, tau_min: float = 0.01) -> None:
        self.tau0 = positive("tau0", tau0)
        if not 0.0 < float(decay) <= 1.0:
            raise ConfigError(f"tau_decay must lie in (0, 1] (1 keeps τ constant), got {decay!r}")
        self.decay = float(decay)
        self.tau_min = positive("tau_min", tau_min)
        if self.tau_min > self.tau0:
            raise ConfigError(f"tau_min must be <= tau0 = {self.tau0}, got {tau_min!r}")
        self.tau = self.tau0

    def step(self) -> float:
        """Advance one step and return the new τ."""
        t = self.tau * self.decay
        self.tau = t if t > self.tau_min else self.tau_min
        return self.tau

    def state_dict(self) -> dict[str, Any]:
        return {"tau": self.tau}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.tau = float(state["tau"])
