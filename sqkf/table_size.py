"""Closed-form Q-table entry counts for n robots with m actions each (the learning space of Section II)."""

from __future__ import annotations

import math
from typing import NamedTuple

from sqkf.errors import ConfigError


class TableSize(NamedTuple):
    """Entries per robot (sequence position order for sequential) and their total."""

    per_robot: tuple[int, ...]
    total: int


def _check(n_states: int, n_robots: int, n_actions: int) -> None:
    if n_states < 1 or n_robots < 1 or n_actions < 1:
        raise ConfigError(
            f"n_states, n_robots and n_actions must be >= 1, got {n_states}, {n_robots}, {n_actions}")


def sequential_entries(n_states: int, n_robots: int, n_actions: int,
                       conflict_free: bool = False) -> TableSize:
    """Robot at position i (1-based) has a dense table (|S|, m, .., m) with i action axes: |S|·m^i entries.

    This is what `SequentialQLearner` stores. The dense table also holds index tuples that Δ_i makes
    unreachable (an action repeated, Ω empty); they stay zero. `conflict_free=True` counts only the
    reachable tuples, |S|·m!/(m−i)! (0 when i > m).
    """
    _check(n_states, n_robots, n_actions)
    if conflict_free:
        per = tuple(n_states * math.perm(n_actions, i) for i in range(1, n_robots + 1))  # perm is 0 for i > m
    else:
        per = tuple(n_states * n_actions**i for i in range(1, n_robots + 1))
    return TableSize(per, sum(per))


def independent_entries(n_states: int, n_robots: int, n_actions: int) -> TableSize:
    """Each robot has Q_i(s, a_i): |S|·m entries."""
    _check(n_states, n_robots, n_actions)
    per = (n_states * n_actions,) * n_robots
    return TableSize(per, sum(per))


def team_entries(n_states: int, n_robots: int, n_actions: int, conflict_free: bool = True) -> TableSize:
    """Every robot holds a copy of the joint table.

    `TeamQLearner` stores only conflict-free joint actions: with Ω empty that is |S|·m!/(m−n)! entries per
    robot (0 when n > m). `conflict_free=False` gives the unrestricted |S|·m^n.
    """
    _check(n_states, n_robots, n_actions)
    if conflict_free:
        joint = math.perm(n_actions, n_robots)  # 0 when n > m
    else:
        joint = n_actions**n_robots
    per = (n_states * joint,) * n_robots
    return TableSize(per, sum(per))
