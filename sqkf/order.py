"""The robots' sequence for sequential choice: fixed (paper) or adaptive (an option the paper mentions)."""

from __future__ import annotations

from typing import Any

import numpy as np

from sqkf._validate import positive_int
from sqkf.errors import ConfigError

ORDERS = ("fixed", "adaptive")


class RobotOrder:
    """Which robot chooses at each sequence position.

    - ``fixed`` (default, the paper's): one permutation of the robots, drawn once from the run's rng at
      construction with `rng.permutation`, never changed.
    - ``adaptive``: starts from the same random permutation; every `reorder_every` steps the robots are
      re-sorted by the mean local reward r_i they learned from over those steps, best first (a stable sort, so
      ties keep the current order).

    Args:
        n_robots: n.
        rng: The run's generator.
        order: ``fixed`` or ``adaptive``.
        reorder_every: K, steps between re-sorts (adaptive only).
    """

    def __init__(self, n_robots: int, rng: np.random.Generator, order: str = "fixed",
                 reorder_every: int = 500) -> None:
        if order not in ORDERS:
            raise ConfigError(f"order must be one of {list(ORDERS)}, got {order!r}")
        self.kind = order
        self.reorder_every = positive_int("reorder_every", reorder_every)
        self.sequence: list[int] = [int(i) for i in rng.permutation(n_robots)]  # sequence[pos] = robot
        self._sum = [0.0] * n_robots
        self._count = 0

    def observe(self, local_rewards: list[float]) -> bool:
        """Record one step's r_i (world robot order); return True if the sequence changed."""
        if self.kind == "fixed":
            return False
        for i, r in enumerate(local_rewards):
            self._sum[i] += r
        self._count += 1
        if self._count < self.reorder_every:
            return False
        means = self._sum
        new = sorted(self.sequence, key=lambda robot: -means[robot])
        self._sum = [0.0] * len(means)
        self._count = 0
        changed = new != self.sequence
        self.sequence = new
        return changed

    def state_dict(self) -> dict[str, Any]:
        return {"sequence": np.asarray(self.sequence, dtype=np.int64),
                "reward_sums": np.asarray(self._sum), "count": self._count}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        seq = [int(i) for i in np.asarray(state["sequence"]).tolist()]
        if sorted(seq) != list(range(len(self._sum))):
            raise ConfigError(f"robot sequence must be a permutation of 0..{len(self._sum) - 1}, got {seq}")
        self.sequence = seq
        self._sum = [float(v) for v in np.asarray(state["reward_sums"]).tolist()]
        self._count = int(state["count"])
