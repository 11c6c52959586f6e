"""Q-table size against the number of robots: sequential (SQKF's tables) against team Q-learning.

Closed form from :mod:`sqkf.table_size`, measured by building the learners and counting their entries
(``q_table_entries()``). Sequential robot i holds |S|·m^i entries (dense over the index tuples; the
reachable ones are |S|·m!/(m−i)!); every team robot holds the joint table over the conflict-free joint
actions, |S|·m!/(m−n)!.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np

from analysis.figures import plt, save_exact
from sqkf import table_size
from sqkf.errors import ConfigError

#: Learners measured, by registry name, and the closed form each should equal.
MEASURED = {"sequential_q": "sequential", "team_q": "team", "independent_q": "independent"}


class TableSizes(NamedTuple):
    """Total Q-table entries over the robots for n = 1..len.

    Attributes:
        robots: (N,) numbers of robots.
        closed_form: name -> (N,) entries: ``sequential``, ``sequential_reachable``, ``team``, ``independent``.
        measured: name -> (M,) entries of the learners built for n = 1..M (``sequential``, ``team``,
            ``independent``).
    """

    robots: np.ndarray
    closed_form: dict[str, np.ndarray]
    measured: dict[str, np.ndarray]


def table_sizes(max_robots: int = 6, measure_up_to: int = 4, n_states: int = 2048, n_actions: int = 6) -> TableSizes:
    """Closed-form entries for 1..`max_robots` robots, and measured ones for 1..`measure_up_to`.

    Measuring builds each learner with dense tables: sequential n = 5 at |S| = 2048, m = 6 already takes
    16 M entries (128 MiB) for its last robot, so keep `measure_up_to` small.

    Raises:
        ConfigError: A count below 1, `measure_up_to` above `max_robots` or above 5, or more robots than
            actions for the team (no conflict-free joint action).
    """
    if min(max_robots, n_states, n_actions) < 1 or measure_up_to < 0:
        raise ConfigError(f"max_robots, n_states and n_actions must be >= 1 and measure_up_to >= 0, got "
                          f"{max_robots}, {n_states}, {n_actions}, {measure_up_to}")
    if measure_up_to > min(max_robots, 5):
        raise ConfigError(f"measure_up_to must be <= max_robots and <= 5 (memory), got {measure_up_to}")
    if max_robots > n_actions:
        raise ConfigError(f"max_robots must be <= n_actions ({n_actions}): with Ω empty more robots than "
                          f"pushing locations have no conflict-free joint action, got {max_robots}")
    robots = np.arange(1, max_robots + 1)
    closed = {
        "sequential": [table_size.sequential_entries(n_states, n, n_actions).total for n in robots],
        "sequential_reachable": [table_size.sequential_entries(n_states, n, n_actions, conflict_free=True).total
                                 for n in robots],
        "team": [table_size.team_entries(n_states, n, n_actions).total for n in robots],
        "independent": [table_size.independent_entries(n_states, n, n_actions).total for n in robots],
    }
    measured = {name: [] for name in MEASURED.values()}
    for n in range(1, measure_up_to + 1):
        for learner, name in MEASURED.items():
            measured[name].append(_measure(learner, n, n_states, n_actions))
    return TableSizes(robots, {k: np.asarray(v, dtype=np.int64) for k, v in closed.items()},
                      {k: np.asarray(v, dtype=np.int64) for k, v in measured.items()})


def _measure(learner: str, n_robots: int, n_states: int, n_actions: int) -> int:
    from sqkf import make_learner
    from sqkf.spec import TaskSpec

    spec = TaskSpec(n_states, tuple(tuple(range(n_actions)) for _ in range(n_robots)))
    built = make_learner(learner, spec, np.random.default_rng(0))
    return int(sum(built.q_table_entries()))


def table_size_figure(sizes: TableSizes, path: str | Path, n_states: int = 2048, n_actions: int = 6,
                      size_px: tuple[int, int] = (900, 600)) -> plt.Figure:
    """Log-scale entries against robots: closed-form lines, measured markers.

    Returns:
        The (closed) figure; lines carry gids ``closed_<name>`` and ``measured_<name>``.
    """
    fig, ax = plt.subplots(figsize=(size_px[0] / 120, size_px[1] / 120), dpi=120, layout="constrained")
    styles = {"sequential": ("C0", "sequential (dense, as stored)"),
              "sequential_reachable": ("C0", "sequential (reachable tuples)"),
              "team": ("C3", "team (conflict-free joint actions)"),
              "independent": ("C2", "single-agent")}
    for name, values in sizes.closed_form.items():
        color, label = styles[name]
        ax.plot(sizes.robots, values, color=color, ls=":" if name.endswith("reachable") else "-", lw=1.3,
                label=f"{label}, closed form", gid=f"closed_{name}")
    for name, values in sizes.measured.items():
        if values.size:
            ax.plot(sizes.robots[:values.size], values, ls="none", marker="o", mfc="none", ms=8,
                    color=styles[name][0], label=f"{name}, measured", gid=f"measured_{name}")
    ax.set_yscale("log")
    ax.set_xticks(sizes.robots)
    ax.set_xlabel("number of robots n")
    ax.set_ylabel("Q-table entries, all robots")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title(f"|S| = {n_states}, m = {n_actions} pushing locations, Ω empty", fontsize=10)
    save_exact(fig, path)
    return fig
