"""Sequential Q-learning's per-step arithmetic, compiled (numba, cached next to the sources).

`SequentialQLearner` calls these unless it was built with ``compiled=False``; its un-compiled methods stay as
the reference. The kernels repeat the reference's float operations one for one (the Boltzmann weights
exp((Q − max Q)/τ), their running sum, the CDF inversion at one uniform draw, eq. (2) and the running max),
so both paths give bit-identical tables and choices (`tests/sqkf/test_sqkf_compiled.py`).

Layout, shared with `SequentialQLearner` (`layout`): all positions' tables lie in one flat float64 buffer
`q`; position p's table starts at its offset and holds the entry for state s and index tuple (k1..kp) at
``((s·m1 + k1)·m2 + k2)…``. Everything else the kernels read is one int64 array `lay` (one array, because
each array argument costs a numba call about 0.1 µs): ``lay[0]`` is the number of positions, and position
p's fields are ``lay[1 + FIELDS·p + f]`` for f in robot, m, table offset, entries per state, Δ start, reach
start and action-ids start. Δ for the code c = ((k1·m2 + k2)·m3 + …) of the indices chosen before p is
``lay[lay[d + c] : lay[d + c + 1]]`` with d the Δ start (a CSR list of indices into Λ, addressed inside
`lay`); ``lay[r + code]`` is 1 where p's index tuple with that code may enter the max of eq. (2) (see
`SequentialQLearner`'s ``bootstrap``), r the reach start; ``lay[a + k]`` is the action id of index k.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from sqkf.draw_kernels import draw_uniform
from sqkf.kalman_kernels import filter_step

FIELDS = 7
ROBOT, M, OFFSET, ROW, AVAIL, REACH, IDS = range(FIELDS)


def layout(seq_robot: list[int], m: list[int], offsets: list[int], avail: list[list[list[int]]],
           reach: list[list[bool]], action_sets: list[tuple[int, ...]]) -> np.ndarray:
    """The int64 `lay` array of the module docstring.

    Args:
        seq_robot: Robot at each position. m: Its action count. offsets: Its table's start in `q`.
        avail: Per position and code of earlier indices, the available indices into Λ.
        reach: Per position, per code of the position's whole index tuple, whether it enters the max.
        action_sets: Λ per robot (world order).
    """
    npos = len(seq_robot)
    lay: list[int] = [npos] + [0] * (FIELDS * npos)
    for p, robot in enumerate(seq_robot):
        f = 1 + FIELDS * p
        lay[f + ROBOT], lay[f + M], lay[f + OFFSET], lay[f + ROW] = robot, m[p], offsets[p], len(reach[p])
        lay[f + AVAIL] = len(lay)
        ptr_at = len(lay)
        lay += [0] * (len(avail[p]) + 1)
        for c, ok in enumerate(avail[p]):
            lay[ptr_at + c] = len(lay)
            lay += ok
        lay[ptr_at + len(avail[p])] = len(lay)
        lay[f + REACH] = len(lay)
        lay += [int(v) for v in reach[p]]
        lay[f + IDS] = len(lay)
        lay += list(action_sets[robot])
    return np.asarray(lay, dtype=np.int64)


@njit(cache=True)
def choose_sequential(state: int, tau: float, draw_fn: int, draw_state: int, q: np.ndarray, lay: np.ndarray,
                      weights: np.ndarray, out: np.ndarray) -> int:
    """Boltzmann choice over Δ_i for every sequence position in turn (paper eq. (1) with τ).

    Args:
        state: s.
        tau: τ (> 0).
        draw_fn, draw_state: The run generator's (`generator_draw`): each position with a non-empty Δ draws one
            uniform in [0, 1) from it, in sequence order, as ``rng.random()`` would.
        q, lay: The tables and the layout (module docstring).
        weights: (max m,) scratch.
        out: (n_robots,) the chosen actions (ids), world robot order, written here.

    Returns:
        The code of the joint action chosen, Σ_pos idx_pos·Π_{later positions} m (≥ 0; one code per joint
        action, so a caller can keep one answer per code), or −1 − pos for the first position pos whose Δ is
        empty (`out` then holds the earlier positions' choices).
    """
    e = state
    c = 0
    for pos in range(lay[0]):
        f = 1 + FIELDS * pos
        m = lay[f + M]
        base = lay[f + OFFSET] + e * m
        lo = lay[lay[f + AVAIL] + c]
        hi = lay[lay[f + AVAIL] + c + 1]
        k_n = hi - lo
        if k_n == 0:
            return -1 - pos
        top = q[base + lay[lo]]
        for k in range(1, k_n):
            val = q[base + lay[lo + k]]
            if val > top:
                top = val
        acc = 0.0
        for k in range(k_n):
            acc += math.exp((q[base + lay[lo + k]] - top) / tau)
            weights[k] = acc
        target = draw_uniform(draw_fn, draw_state) * acc
        k = 0
        while k < k_n and not target < weights[k]:  # bisect_right: the first cumulative weight > target
            k += 1
        if k == k_n:
            k -= 1
        idx = lay[lo + k]
        e = e * m + idx
        c = c * m + idx
        out[lay[f + ROBOT]] = lay[lay[f + IDS] + idx]
    return c


@njit(cache=True)
def update_sequential(state: int, next_state: int, terminal: int, ai: np.ndarray, r: np.ndarray, eps: float,
                      mu: float, q: np.ndarray, mx_flat: np.ndarray, lay: np.ndarray) -> None:
    """Eq. (2) at every position, Q ← (1−ε)Q + ε(r_i + μ·max Q_i[s']), with the max kept up to date.

    Args:
        state, next_state: s, s'.
        terminal: Nonzero: drop the bootstrap term (an int: a bool argument costs a numba call about 1 µs).
        ai: (n_robots,) executed action indices into Λ_i, world robot order.
        r: (n_robots,) local rewards r_i, world robot order.
        eps, mu: ε, μ.
        q, lay: The tables and the layout (module docstring).
        mx_flat: (n_positions·|S|,) max over the tuples that enter the max, per position and state (the flat
            view of the (n_positions, |S|) array); updated here.
    """
    mx = mx_flat.reshape((lay[0], mx_flat.shape[0] // lay[0]))
    keep = 1.0 - eps
    e = state
    for pos in range(lay[0]):
        f = 1 + FIELDS * pos
        robot = lay[f + ROBOT]
        row = lay[f + ROW]
        e = e * lay[f + M] + ai[robot]
        boot = 0.0 if terminal else mu * mx[pos, next_state]
        at = lay[f + OFFSET] + e
        old = q[at]
        new = keep * old + eps * (r[robot] + boot)
        q[at] = new
        reach = lay[f + REACH]
        if lay[reach + e - state * row]:
            cur = mx[pos, state]
            if new >= cur:
                mx[pos, state] = new
            elif old == cur:  # the max entry fell: rescan the state's row
                mx[pos, state] = row_max(q, lay[f + OFFSET] + state * row, row, lay, reach)


@njit(cache=True)
def learn_state_key(state: int, next_state: int, terminal: int, ai: np.ndarray, g: float, eps: float, mu: float,
                    q: np.ndarray, mx_flat: np.ndarray, lay: np.ndarray, r: np.ndarray, P_flat: np.ndarray,
                    W_flat: np.ndarray, x: np.ndarray, work: np.ndarray, fs: np.ndarray, noise_buf: np.ndarray,
                    ns: np.ndarray, j: int, n: int) -> int:
    """SQKF's whole learning step with the paper's ``state`` key in one call: the shared filter's step on g
    (`sqkf.kalman_kernels.filter_step`), r_i = x(s) for every robot, then eq. (2) at every position
    (`update_sequential`), the same operations in the same order as the two calls they replace.

    Args:
        state, next_state, terminal, ai, eps, mu, q, mx_flat, lay: See `update_sequential`.
        g: The global reward.
        r: (n_robots,) written here: the local rewards r_i = x(s).
        P_flat, W_flat, x, work, fs, noise_buf, ns, j, n: See `filter_step` (the filter's
            ``kernel_arrays``, the slot j of s and the active block size n).

    Returns:
        The flags of `filter_step` (what the filter's ``finish_step`` still has to do).
    """
    flags = filter_step(P_flat, W_flat, x, work, fs, noise_buf, ns, j, n, g)
    rj = x[j]
    for i in range(r.shape[0]):
        r[i] = rj
    update_sequential(state, next_state, terminal, ai, r, eps, mu, q, mx_flat, lay)
    return flags


@njit(cache=True)
def learn_choose_state_key(state: int, next_state: int, ai: np.ndarray, g: float, eps: float, mu: float,
                           q: np.ndarray, mx_flat: np.ndarray, lay: np.ndarray, r: np.ndarray, P_flat: np.ndarray,
                           W_flat: np.ndarray, x: np.ndarray, work: np.ndarray, fs: np.ndarray,
                           noise_buf: np.ndarray, ns: np.ndarray, j: int, n: int, tau: float, draw_fn: int,
                           draw_state: int, weights: np.ndarray, out: np.ndarray) -> tuple[int, int]:
    """`learn_state_key` on a non-terminal transition, then `choose_sequential` at s': the learning step and
    the next decision step's choice in one call (a training round that goes on), the same operations in the
    same order as the two calls they replace.

    Args:
        state, next_state, ai, g, eps, mu, q, mx_flat, lay, r, P_flat, W_flat, x, work, fs, noise_buf, ns, j,
            n: See `learn_state_key` (terminal is 0).
        tau: τ of the choice at s' (the temperature after this learning step).
        draw_fn, draw_state, weights, out: See `choose_sequential`.

    Returns:
        (the flags of `filter_step`, the code `choose_sequential` returns).
    """
    flags = learn_state_key(state, next_state, 0, ai, g, eps, mu, q, mx_flat, lay, r, P_flat, W_flat, x, work, fs,
                            noise_buf, ns, j, n)
    return flags, choose_sequential(next_state, tau, draw_fn, draw_state, q, lay, weights, out)


@njit(cache=True)
def row_max(q: np.ndarray, start: int, row: int, lay: np.ndarray, reach: int) -> float:
    """Max of q[start + code] over the codes with lay[reach + code] set (0.0 when there is none)."""
    best = 0.0
    found = False
    for code in range(row):
        if lay[reach + code]:
            val = q[start + code]
            if not found or val > best:
                best = val
                found = True
    return best
