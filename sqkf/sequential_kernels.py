"""Sequential Q-learning's per-step arithmetic, compiled (numba, cached next to the sources).

`SequentialQLearner` calls these unless it was built with ``compiled=False``; its un-compiled methods stay as
the reference. The kernels repeat the reference's float operations one for one (the Boltzmann weights
exp((Q − max Q)/τ), their running sum, the CDF inversion at one uniform draw, eq. (2) and the running max),
so both paths give bit-identical tables and choices (`tests/sqkf/test_sqkf_compiled.py`).

Layout, shared with `SequentialQLearner`: all positions' tables lie in one flat float64 buffer `q`; position
p's table starts at ``seq_off[p]`` and holds its entry for state s and index tuple (k1..kp) at
``((s·m1 + k1)·m2 + k2)…``. Δ for each combination of earlier choices is a CSR list: for position p and the
code c = ((k1·m2 + k2)·m3 + …) of the indices chosen before it, the available indices into Λ are
``avail_idx[avail_ptr[code_off[p] + c] : avail_ptr[code_off[p] + c + 1]]``. ``reach[reach_off[p] + code]`` is
1 where position p's index tuple may enter the max of eq. (2) (see `SequentialQLearner`'s ``bootstrap``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def choose_sequential(state: int, tau: float, u: np.ndarray, q: np.ndarray, seq_robot: np.ndarray,
                      seq_m: np.ndarray, seq_off: np.ndarray, code_off: np.ndarray, avail_ptr: np.ndarray,
                      avail_idx: np.ndarray, action_ids: np.ndarray, weights: np.ndarray,
                      out: np.ndarray) -> int:
    """Boltzmann choice over Δ_i for every sequence position in turn (paper eq. (1) with τ).

    Args:
        state: s.
        tau: τ (> 0).
        u: (n_positions,) uniform draws in [0, 1), one per position.
        q, seq_robot, seq_m, seq_off, code_off, avail_ptr, avail_idx: The layout (module docstring).
        action_ids: (n_robots, max m) action id of each index into Λ_i.
        weights: (max m,) scratch.
        out: (n_robots,) the chosen actions (ids), world robot order, written here.

    Returns:
        −1, or the first position whose Δ is empty (`out` then holds the earlier positions' choices).
    """
    e = state
    c = 0
    for pos in range(seq_robot.shape[0]):
        robot = seq_robot[pos]
        m = seq_m[pos]
        base = seq_off[pos] + e * m
        lo = avail_ptr[code_off[pos] + c]
        hi = avail_ptr[code_off[pos] + c + 1]
        k_n = hi - lo
        if k_n == 0:
            return pos
        top = q[base + avail_idx[lo]]
        for k in range(1, k_n):
            val = q[base + avail_idx[lo + k]]
            if val > top:
                top = val
        acc = 0.0
        for k in range(k_n):
            acc += math.exp((q[base + avail_idx[lo + k]] - top) / tau)
            weights[k] = acc
        target = u[pos] * acc
        k = 0
        while k < k_n and not target < weights[k]:  # bisect_right: the first cumulative weight > target
            k += 1
        if k == k_n:
            k -= 1
        idx = avail_idx[lo + k]
        e = e * m + idx
        c = c * m + idx
        out[robot] = action_ids[robot, idx]
    return -1


@njit(cache=True)
def update_sequential(state: int, next_state: int, terminal: bool, ai: np.ndarray, r: np.ndarray, eps: float,
                      mu: float, q: np.ndarray, mx: np.ndarray, seq_robot: np.ndarray, seq_m: np.ndarray,
                      seq_off: np.ndarray, seq_row: np.ndarray, reach_off: np.ndarray, reach: np.ndarray) -> None:
    """Eq. (2) at every position, Q ← (1−ε)Q + ε(r_i + μ·max Q_i[s']), with the max kept up to date.

    Args:
        state, next_state: s, s'.
        terminal: Drop the bootstrap term.
        ai: (n_robots,) executed action indices into Λ_i, world robot order.
        r: (n_robots,) local rewards r_i, world robot order.
        eps, mu: ε, μ.
        q, seq_robot, seq_m, seq_off, reach_off, reach: The layout (module docstring).
        mx: (n_positions, |S|) max over the tuples that enter the max, per position and state; updated here.
        seq_row: (n_positions,) entries per state of each position's table.
    """
    keep = 1.0 - eps
    e = state
    for pos in range(seq_robot.shape[0]):
        robot = seq_robot[pos]
        row = seq_row[pos]
        e = e * seq_m[pos] + ai[robot]
        boot = 0.0 if terminal else mu * mx[pos, next_state]
        at = seq_off[pos] + e
        old = q[at]
        new = keep * old + eps * (r[robot] + boot)
        q[at] = new
        code = e - state * row
        if reach[reach_off[pos] + code]:
            cur = mx[pos, state]
            if new >= cur:
                mx[pos, state] = new
            elif old == cur:  # the max entry fell: rescan the state's row
                mx[pos, state] = row_max(q, seq_off[pos] + state * row, row, reach, reach_off[pos])


@njit(cache=True)
def row_max(q: np.ndarray, start: int, row: int, reach: np.ndarray, reach_at: int) -> float:
    """Max of q[start + code] over the codes with reach[reach_at + code] set (0.0 when there is none)."""
    best = 0.0
    found = False
    for code in range(row):
        if reach[reach_at + code]:
            val = q[start + code]
            if not found or val > best:
                best = val
                found = True
    return best
