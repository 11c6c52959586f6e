"""Shortest paths over the planner's 8-connected grid, and their shortcuts, compiled (numba, cached next to
the sources).

The search runs on the implicit grid: no graph is built. A cell is free where its clearance (the distance of
its centre to the nearest shape, ``geometry_kernels.point_clearance``) is at least the required clearance;
a step between two free neighbours costs its length · (1 + w · exp(−(c − clearance) / 0.2 m)), c the clearance
of the cell stepped into, as ``planner`` documents. Cell clearances are computed when the search first touches
a cell and kept in a memo that every search of the same scene shares (NaN: not computed yet).

With a goal, the search is A* under the octile distance (a lower bound of every path's cost, since each
step costs at least its length), and it stops when the goal is settled; without one it is Dijkstra's search
to every reachable cell. Distances add up along a path in the same order in both, so a path's cost does not
depend on which search found it; where several paths cost exactly the same, the two may return different ones.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from tasks.mujoco.control.geometry_kernels import axes, clearance_with_axes, segment_clear_spaced

__all__ = ["NO_PREDECESSOR", "entry", "search", "shortcut"]

#: Predecessor of the start and of unreached cells (scipy's ``dijkstra`` convention).
NO_PREDECESSOR = -9999
_DI = np.array([-1, -1, -1, 0, 0, 1, 1, 1])
_DJ = np.array([-1, 0, 1, -1, 1, -1, 0, 1])


@njit(cache=True)
def _push(keys, items, size, key, item):
    k = size
    keys[k], items[k] = key, item
    while k > 0:
        parent = (k - 1) // 2
        if keys[parent] <= keys[k]:
            break
        keys[parent], keys[k] = keys[k], keys[parent]
        items[parent], items[k] = items[k], items[parent]
        k = parent
    return size + 1


@njit(cache=True)
def _pop(keys, items, size):
    item = items[0]
    size -= 1
    keys[0], items[0] = keys[size], items[size]
    k = 0
    while True:
        left, smallest = 2 * k + 1, k
        if left < size and keys[left] < keys[smallest]:
            smallest = left
        if left + 1 < size and keys[left + 1] < keys[smallest]:
            smallest = left + 1
        if smallest == k:
            break
        keys[smallest], keys[k] = keys[k], keys[smallest]
        items[smallest], items[k] = items[k], items[smallest]
        k = smallest
    return item, size


@njit(cache=True)
def _clear(memo, cells, cell, arena_half, discs, ax):
    c = memo[cell]
    if c != c:  # NaN: not computed yet
        c = clearance_with_axes(cells[cell, 0], cells[cell, 1], arena_half, discs, ax)
        memo[cell] = c
    return c


@njit(cache=True)
def search(n, cells, memo, arena_half, discs, rects, clearance, weight, lengths, start, goal, resolution):
    """Least-cost paths from cell ``start`` over the free cells of the n × n grid (cell k = i · n + j).

    Args:
        n: Cells per side.
        cells: (n², 2) cell centres [m].
        memo: (n²,) cell clearances of this scene, NaN where not computed yet; filled in as cells are touched.
        arena_half, discs, rects: The scene (``geometry_kernels``).
        clearance: Required clearance of a free cell [m].
        weight: The cost's clearance weight w [-].
        lengths: (8,) step lengths toward the neighbours (di, dj) in ``_DI``, ``_DJ`` order [m].
        start: The start cell (free).
        goal: The goal cell, or −1 for every reachable cell.
        resolution: Cell size [m] (for the octile distance).

    Returns:
        (n²,) path costs (inf where not reached) and (n²,) predecessors (``NO_PREDECESSOR`` at the start and
        where not reached). With a goal, only cells settled before it are final.
    """
    size_all = n * n
    dist = np.full(size_all, np.inf)
    pred = np.full(size_all, NO_PREDECESSOR)
    done = np.zeros(size_all, dtype=np.bool_)
    keys = np.empty(8 * size_all + 1)
    items = np.empty(8 * size_all + 1, dtype=np.int64)
    gi, gj = (goal // n, goal % n) if goal >= 0 else (0, 0)
    diagonal = (math.sqrt(2.0) - 1.0) * resolution * (1.0 - 1e-9)  # a hair low: rounding cannot overestimate
    straight = resolution * (1.0 - 1e-9)
    ax = axes(rects)
    factor = np.full(size_all, np.nan)  # 1 + w · exp(−(c − clearance) / 0.2 m) of each cell stepped into
    dist[start] = 0.0
    size = _push(keys, items, 0, 0.0, start)
    while size > 0:
        u, size = _pop(keys, items, size)
        if done[u]:
            continue
        done[u] = True
        if u == goal:
            break
        ui, uj = u // n, u % n
        for m in range(8):
            vi, vj = ui + _DI[m], uj + _DJ[m]
            if vi < 0 or vi >= n or vj < 0 or vj >= n:
                continue
            v = vi * n + vj
            if done[v]:
                continue
            f = factor[v]
            if f != f:
                c = _clear(memo, cells, v, arena_half, discs, ax)
                f = factor[v] = 1.0 + weight * math.exp(-(c - clearance) / 0.2) if c >= clearance else np.inf
            if f == np.inf:
                continue
            candidate = dist[u] + lengths[m] * f
            if candidate < dist[v]:
                dist[v] = candidate
                pred[v] = u
                key = candidate
                if goal >= 0:
                    a, b = abs(vi - gi), abs(vj - gj)
                    key += straight * max(a, b) + diagonal * min(a, b)
                size = _push(keys, items, size, key, v)
    return dist, pred


@njit(cache=True)
def _length(p, q):
    dx, dy = q[0] - p[0], q[1] - p[1]
    return math.sqrt(dx * dx + dy * dy)


@njit(cache=True)
def shortcut(path, clearance, start_clearance, check_step, short_leg, arena_half, discs, rects):
    """The planner's shortcuts of a path (k, 2) of cell centres between its start and end: greedy line of
    sight from each kept corner to the farthest one joined by a clear segment, then corners dropped that make
    a leg shorter than ``short_leg`` where the leg replacing them stays clear (the first leg at
    ``start_clearance``, the start's own). Segments are checked every ``check_step`` [m]."""
    ax = axes(rects)
    k = path.shape[0]
    out = np.empty((k, 2))
    out[0] = path[0]
    size, i = 1, 0
    while i < k - 1:
        j = k - 1
        while j > i + 1 and not segment_clear_spaced(path[i, 0], path[i, 1], path[j, 0], path[j, 1], check_step,
                                                     clearance, arena_half, discs, ax):
            j -= 1
        out[size] = path[j]
        size += 1
        i = j
    m = 1
    while m < size - 1:
        short = min(_length(out[m - 1], out[m]), _length(out[m], out[m + 1])) < short_leg
        need = clearance if m > 1 else start_clearance
        if short and segment_clear_spaced(out[m - 1, 0], out[m - 1, 1], out[m + 1, 0], out[m + 1, 1], check_step,
                                          need, arena_half, discs, ax):
            out[m:size - 1] = out[m + 1:size].copy()
            size -= 1
        else:
            m += 1
    return out[:size].copy()


@njit(cache=True)
def entry(n, cells, memo, arena_half, discs, rects, resolution, px, py, clearance, free_clearance, check_step):
    """The cell nearest (px, py), within 4 cells, whose clearance is at least ``free_clearance`` and which a
    segment keeping ``clearance`` (checked every ``check_step`` [m]) joins to the point; −1 where none."""
    ax = axes(rects)
    reach = 4 * resolution
    i, j = int(math.floor((px + arena_half) / resolution)), int(math.floor((py + arena_half) / resolution))
    found = np.empty(121, dtype=np.int64)
    distance = np.empty(121)
    size = 0
    for r in range(max(0, i - 5), min(n, i + 6)):
        for c in range(max(0, j - 5), min(n, j + 6)):
            cell = r * n + c
            dx, dy = cells[cell, 0] - px, cells[cell, 1] - py
            d = math.sqrt(dx * dx + dy * dy)
            if d < reach and _clear(memo, cells, cell, arena_half, discs, ax) >= free_clearance:
                found[size], distance[size] = cell, d
                size += 1
    order = np.argsort(distance[:size], kind="mergesort")
    for k in order:
        cell = found[k]
        if segment_clear_spaced(px, py, cells[cell, 0], cells[cell, 1], check_step, clearance, arena_half, discs, ax):
            return cell
    return -1
