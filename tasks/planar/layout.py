"""Random round layouts: the box's start pose, the goal and the disc obstacles, drawn from one generator."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from tasks.box_task import BoxPushingTask

_MAX_TRIES = 200  # rejection-sampling attempts per goal or obstacle before giving up on it


class Layout(NamedTuple):
    """The layout of one round, world frame.

    Attributes:
        box_pose: (x [m], y [m], yaw [rad]) of the box at the start.
        goal: (x, y) of the goal point [m].
        obstacles: Discs (x [m], y [m], radius [m]).
    """

    box_pose: tuple[float, float, float]
    goal: tuple[float, float]
    obstacles: tuple[tuple[float, float, float], ...]


def _gap_to_box(box_pose: tuple[float, float, float], a: float, b: float, px: float, py: float) -> float:
    """Distance from a point to the box's rectangle [m] (0 inside)."""
    x, y, yaw = box_pose
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = px - x, py - y
    ex = max(abs(c * dx + s * dy) - a, 0.0)
    ey = max(abs(c * dy - s * dx) - b, 0.0)
    return math.hypot(ex, ey)


def sample_layout(task: BoxPushingTask, rng: np.random.Generator) -> Layout:
    """Draw a layout for one round.

    - The box's centre is uniform over the arena, kept ``box_radius + wall_clearance`` from the walls,
      so that it starts clear of them in any orientation; its yaw is uniform in [−π, π).
    - The goal is uniform over the same area, at least ``min_start_goal_distance`` from the box centre.
    - The number of obstacles is uniform in ``obstacle_count_range``, their radii uniform in
      ``obstacle_radius_range``. With probability ``path_obstacle_probability`` the first one is centred
      on the start–goal line at 35–65 % of the way, offset sideways by up to ±0.5 m; the others (and a path
      obstacle that does not fit) are uniform over the arena. Each obstacle keeps ``wall_clearance`` from
      the walls, from the start box and from the other obstacles, and leaves room for the box at the goal
      (its centre is at least ``radius + box_radius + wall_clearance`` from the goal). An obstacle that
      finds no such place in 200 draws is left out.
    """
    half = task.arena_size / 2
    a, b = task.half_extents
    clear = task.wall_clearance
    lim = half - task.box_radius - clear

    x = float(rng.uniform(-lim, lim))
    y = float(rng.uniform(-lim, lim))
    box_pose = (x, y, float(rng.uniform(-math.pi, math.pi)))

    goal = None
    for _ in range(_MAX_TRIES):
        gx, gy = float(rng.uniform(-lim, lim)), float(rng.uniform(-lim, lim))
        if math.hypot(gx - x, gy - y) >= task.min_start_goal_distance:
            goal = (gx, gy)
            break
    if goal is None:  # only reachable for a min distance close to the arena's diagonal
        gx, gy = (-lim if x > 0 else lim), (-lim if y > 0 else lim)
        goal = (gx, gy)

    lo, hi = task.obstacle_count_range
    n_obstacles = int(rng.integers(lo, hi + 1))
    on_path = n_obstacles > 0 and bool(rng.random() < task.path_obstacle_probability)
    obstacles: list[tuple[float, float, float]] = []
    for j in range(n_obstacles):
        r = float(rng.uniform(*task.obstacle_radius_range))
        for attempt in range(_MAX_TRIES):
            if j == 0 and on_path and attempt < _MAX_TRIES // 2:
                t = float(rng.uniform(0.35, 0.65))
                side = float(rng.uniform(-0.5, 0.5))
                lx, ly = goal[0] - x, goal[1] - y
                norm = math.hypot(lx, ly)
                ox = x + t * lx - side * ly / norm
                oy = y + t * ly + side * lx / norm
            else:
                olim = half - r - clear
                ox, oy = float(rng.uniform(-olim, olim)), float(rng.uniform(-olim, olim))
            if abs(ox) > half - r - clear or abs(oy) > half - r - clear:
                continue
            if _gap_to_box(box_pose, a, b, ox, oy) < r + clear:
                continue
            if math.hypot(ox - goal[0], oy - goal[1]) < r + task.box_radius + clear:
                continue
            if any(math.hypot(ox - px, oy - py) < r + pr + clear for px, py, pr in obstacles):
                continue
            obstacles.append((ox, oy, r))
            break
    return Layout(box_pose, goal, tuple(obstacles))
