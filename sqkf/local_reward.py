"""How a learner turns the global reward g into each robot's local reward r_i (paper Section II, step vi)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any

from sqkf.errors import ConfigError
from sqkf.kalman import KalmanRewardEstimator

KEY_MODES = ("state", "state_action")


class LocalRewardModel(ABC):
    """Strategy: g → (r_1 .. r_n), world robot order."""

    @abstractmethod
    def local_rewards(self, state: int, action_indices: Sequence[int], g: float) -> list[float]:
        """r_i per robot. `action_indices[i]` is robot i's executed action as an index into Λ_i."""

    def state_dict(self) -> dict[str, Any]:
        return {}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        del state


class GlobalReward(LocalRewardModel):
    """r_i = g for every robot: no credit assignment (the unfiltered baselines and ablations)."""

    def __init__(self, n_robots: int) -> None:
        self.n_robots = n_robots

    def local_rewards(self, state: int, action_indices: Sequence[int], g: float) -> list[float]:
        return [float(g)] * self.n_robots


class KalmanLocalReward(LocalRewardModel):
    """r_i = x(key), the estimate of a `KalmanRewardEstimator` fed with g.

    Key modes:

    - ``state`` (paper, default): key = s, K = |S|. Every robot's filter would receive the same (s, g) at
      every step and so hold identical numbers; one filter is shared by all robots, which gives the same
      results at 1/n of the cost.
    - ``state_action``: key = (s, a_i) flattened as s·m_i + index(a_i), K = |S|·m_i; one filter per robot, so
      a robot can separate its own action's contribution.

    Args:
        n_states: |S|.
        action_set_sizes: m_i per robot, world order.
        key_mode: ``state`` or ``state_action``.
        **filter_params: Passed to every `KalmanRewardEstimator` (sigma_w2, mu_b, estimate_noise, window,
            sigma_w2_min).
    """

    def __init__(self, n_states: int, action_set_sizes: Sequence[int], key_mode: str = "state",
                 **filter_params: Any) -> None:
        if key_mode not in KEY_MODES:
            raise ConfigError(f"key_mode must be one of {list(KEY_MODES)}, got {key_mode!r}")
        self.key_mode = key_mode
        self.n_robots = len(action_set_sizes)
        self._m = [int(m) for m in action_set_sizes]
        if key_mode == "state":
            self.filters = [KalmanRewardEstimator(n_states, **filter_params)]
        else:
            self.filters = [KalmanRewardEstimator(n_states * m, **filter_params) for m in self._m]

    def local_rewards(self, state: int, action_indices: Sequence[int], g: float) -> list[float]:
        g = float(g)
        if self.key_mode == "state":
            return [self.filters[0].update(state, g)] * self.n_robots
        m = self._m
        return [f.update(state * m[i] + action_indices[i], g) for i, f in enumerate(self.filters)]

    def state_dict(self) -> dict[str, Any]:
        return filters_state_dict(self.filters)

    def load_state_dict(self, state: dict[str, Any]) -> None:
        load_filters_state_dict(self.filters, state)


def filters_state_dict(filters: Sequence[Any]) -> dict[str, Any]:
    """The state of a list of filters as one flat dict, keys prefixed ``filter<i>/``."""
    out: dict[str, Any] = {}
    for i, f in enumerate(filters):
        out.update({f"filter{i}/{k}": v for k, v in f.state_dict().items()})
    return out


def load_filters_state_dict(filters: Sequence[Any], state: dict[str, Any]) -> None:
    """Restore each filter from a dict made by :func:`filters_state_dict`."""
    for i, f in enumerate(filters):
        p = f"filter{i}/"
        f.load_state_dict({k[len(p):]: v for k, v in state.items() if k.startswith(p)})
