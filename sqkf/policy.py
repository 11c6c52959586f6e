"""Policies from trained Q-tables: greedy sequential choice and the paper's keep-unless-bad rule."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from sqkf.errors import ConfigError, NoAvailableActionError
from sqkf.learner import Decision
from sqkf.qtable_file import QTableFile, load_q_tables
from sqkf.spec import TaskSpec
from sqkf.team import valid_joint_actions

_SEQUENTIAL = ("sqkf", "sqkf_credit", "sequential_q")
_INDEPENDENT = ("independent_q", "independent_q_chang")


class GreedyPolicy:
    """Greedy choice from trained tables, no exploration.

    - sequential tables (``sqkf``, ``sequential_q``): robots choose in `robot_order`; robot i takes
      argmax over Δ_i of Q_i(s, a^1..a^{i−1}, ·).
    - independent tables (``independent_q``, ``independent_q_chang``): the same sequential greedy choice over
      Δ_i with Q_i(s, ·), in `robot_order`, so no conflicts arise.
    - team (``team_q``): argmax over the conflict-free joint actions.

    Ties go to the first action in Λ_i (or the first joint action).

    Args:
        spec: The task spec (Λ_i, Ω).
        tables: Tables in world robot order, as `Learner.q_tables()` gives them.
        learner: The learner name the tables come from.
        robot_order: Sequence of robots (world indices); default 0..n−1.
    """

    def __init__(self, spec: TaskSpec, tables: Sequence[np.ndarray], learner: str,
                 robot_order: Sequence[int] | None = None) -> None:
        self.spec = spec
        self.learner = learner
        self.tables = [np.asarray(t, dtype=float) for t in tables]
        n = spec.n_robots
        self.robot_order = list(range(n)) if robot_order is None else [int(i) for i in robot_order]
        if sorted(self.robot_order) != list(range(n)):
            raise ConfigError(f"robot_order must be a permutation of 0..{n - 1}, got {robot_order}")
        if learner == "team_q":
            self._joint = valid_joint_actions(spec.action_sets, spec.omega)
            if len(self.tables) != 1 or self.tables[0].shape != (spec.n_states, len(self._joint)):
                raise ConfigError(f"team table must have shape {(spec.n_states, len(self._joint))}")
        elif learner in _SEQUENTIAL or learner in _INDEPENDENT:
            if len(self.tables) != spec.n_robots:
                raise ConfigError(f"expected {spec.n_robots} tables, got {len(self.tables)}")
        else:
            accepted = sorted((*_SEQUENTIAL, *_INDEPENDENT, "team_q"))
            raise ConfigError(f"unknown learner {learner!r}; accepted: {accepted}")

    @classmethod
    def from_file(cls, path: str, spec: TaskSpec) -> GreedyPolicy:
        """Load a Q-table file, checking it against `spec`."""
        f: QTableFile = load_q_tables(path, expected=spec)
        return cls(spec, f.tables, f.header["learner"], f.header["robot_order"])

    def act(self, state: int) -> Decision:
        spec = self.spec
        if self.learner == "team_q":
            return Decision(self._joint[int(np.argmax(self.tables[0][state]))], 0)
        sequential = self.learner in _SEQUENTIAL
        actions = [0] * spec.n_robots
        blocked: set[int] = set()
        idx: list[int] = []
        for pos, robot in enumerate(self.robot_order):
            aset = spec.action_sets[robot]
            row = self.tables[robot][(state, *idx)] if sequential else self.tables[robot][state]
            avail = [k for k, a in enumerate(aset) if a not in blocked]
            if not avail:
                raise NoAvailableActionError(
                    f"no action available for robot {robot} at sequence position {pos}")
            k = max(avail, key=lambda c: row[c])
            idx.append(k)
            actions[robot] = aset[k]
            if aset[k] not in spec.omega:
                blocked.add(aset[k])
        return Decision(tuple(actions), 0)


class ThresholdKeepPolicy:
    """The paper's real-robot rule: keep the last joint action unless the last reward fell below a threshold.

    Moving to a new pushing location is slow on real robots, so the joint action changes only when it stops
    paying: on the first step, or when the last reward < `threshold`, the robots choose anew with `base`;
    otherwise they repeat the previous joint action.

    Args:
        base: The greedy policy to choose anew with.
        threshold: Reward below which the robots choose anew.
    """

    def __init__(self, base: GreedyPolicy, threshold: float) -> None:
        self.base = base
        self.threshold = float(threshold)
        self._last: Decision | None = None

    def reset(self) -> None:
        """Forget the previous joint action (call at the start of a round)."""
        self._last = None

    def act(self, state: int, last_reward: float | None = None) -> Decision:
        """Joint action for `state`; `last_reward` is the reward of the previous step (None on the first)."""
        if self._last is None or last_reward is None or last_reward < self.threshold:
            self._last = self.base.act(state)
        return self._last
