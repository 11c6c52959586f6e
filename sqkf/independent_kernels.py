"""Single-agent Q-learning's per-step arithmetic, compiled (numba, cached next to the sources).

`IndependentQLearner` calls these unless it was built with ``compiled=False``; its un-compiled methods stay
as the reference. The kernels repeat the reference's float operations one for one (`boltzmann_index`'s
weights, their sum and CDF walk; the greedy move of a conflicting robot; eq. (2) with the row max), so both
paths give bit-identical tables and choices (`tests/sqkf/test_sqkf_compiled.py`).

Layout: robot i's table (|S|, m_i) lies in the flat buffer `q` from ``offsets[i]``; ``ids[i, k]`` is the
action id of index k into Λ_i, and ``shared[a]`` is 1 for the actions in Ω.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from sqkf.draw_kernels import draw_uniform


@njit(cache=True)
def choose_independent(state: int, tau: float, draw_fn: int, draw_state: int, u: np.ndarray, q: np.ndarray,
                       offsets: np.ndarray, m: np.ndarray, ids_flat: np.ndarray, shared: np.ndarray,
                       taken: np.ndarray, out: np.ndarray) -> int:
    """Every robot's Boltzmann choice over all of Λ_i, then the conflict rule in world robot order.

    Args:
        state: s. tau: τ (> 0).
        draw_fn, draw_state: The run generator's (`sqkf.draw_kernels.generator_draw`): one uniform in [0, 1) per robot
            is drawn from it into `u` ((n_robots,) scratch) before anything else, as ``rng.random(n_robots)``.
        q, offsets, m, shared: The layout (module docstring). ids_flat: ``ids`` of the layout, flattened (a
            1-D array argument costs a numba call about a quarter of what a 2-D one does).
        taken: (max action id + 1,) scratch.
        out: (n_robots,) the executed actions (ids), written here.

    Returns:
        The number of conflicts (robots moved), or −1 − i when robot i found no free action.
    """
    ids = ids_flat.reshape((m.shape[0], ids_flat.shape[0] // m.shape[0]))
    for robot in range(m.shape[0]):
        u[robot] = draw_uniform(draw_fn, draw_state)
    taken[:] = 0
    conflicts = 0
    for robot in range(m.shape[0]):
        base = offsets[robot] + state * m[robot]
        n = m[robot]
        top = q[base]
        for k in range(1, n):
            if q[base + k] > top:
                top = q[base + k]
        total = 0.0
        for k in range(n):
            total += math.exp((q[base + k] - top) / tau)
        t = u[robot] * total
        acc = 0.0
        k = n - 1
        for i in range(n - 1):
            acc += math.exp((q[base + i] - top) / tau)
            if t < acc:
                k = i
                break
        a = ids[robot, k]
        if taken[a]:
            best = -1
            for c in range(n):  # greedy among the free actions, first in Λ_i on ties
                if not taken[ids[robot, c]] and (best < 0 or q[base + c] > q[base + best]):
                    best = c
            if best < 0:
                return -1 - robot
            a = ids[robot, best]
            conflicts += 1
        out[robot] = a
        if not shared[a]:
            taken[a] = 1
    return conflicts


@njit(cache=True)
def update_independent(state: int, next_state: int, terminal: int, ai: np.ndarray, r: np.ndarray, eps: float,
                       mu: float, q: np.ndarray, offsets: np.ndarray, m: np.ndarray) -> None:
    """Eq. (2) for every robot's own table: Q_i(s, a_i) ← (1−ε)Q_i + ε(r_i + μ·max_a Q_i(s', a)).

    Args:
        state, next_state: s, s'. terminal: Nonzero: drop the bootstrap term (an int, cheaper to pass than a
            bool).
        ai: (n_robots,) executed action indices into Λ_i. r: (n_robots,) local rewards r_i.
        eps, mu: ε, μ. q, offsets, m: The layout (module docstring).
    """
    for robot in range(m.shape[0]):
        n = m[robot]
        boot = 0.0
        if not terminal:
            nxt = offsets[robot] + next_state * n
            top = q[nxt]
            for k in range(1, n):
                if q[nxt + k] > top:
                    top = q[nxt + k]
            boot = mu * top
        at = offsets[robot] + state * n + ai[robot]
        q[at] = (1.0 - eps) * q[at] + eps * (r[robot] + boot)
