"""Random round layouts for both worlds: the box's start pose, the goal and the obstacles.

One sampler serves the planar and the MuJoCo world, and one stream of layouts per run seed, so that a
planar round and a MuJoCo round with the same seed start from the same layout, and every learner trained
with seed k meets the same layouts in the same order.

**Obstacles.** Two kinds, with the sizes of :data:`models.specs.OBSTACLES`: a ``"bin"`` (a cylinder of
radius ``bin_radius``, 0.25 m) and a ``"crate"`` (a ``crate_size`` box, 0.5 m × 0.4 m in the floor plane),
each at a uniform random yaw. An :class:`Obstacle` carries its footprint radius, the radius of its
circumscribed circle in the floor plane (0.25 m for a bin, 0.32 m for a crate). The planar world and the
state encoding model each obstacle as the disc of that radius (a crate a little larger than it is); the
MuJoCo world places the real shape at (x, y, yaw).

**Rules** (:func:`sample_layout`), the same for both worlds:

- **Robot room.** The robots stand at the box's pushing locations, so the box starts with
  ``task.robot_clearance`` (0.7 m) of clear floor around its rectangle: its centre stays
  ``box_radius + robot_clearance`` from the walls, and every obstacle's footprint stays that far from the
  box's rectangle.
- **Goal clearance.** The goal keeps the box, in any orientation, ``wall_clearance`` from the walls (its
  centre is ``box_radius + wall_clearance`` from them), and no obstacle comes within
  ``box_radius + wall_clearance`` of it, so the box fits at the goal.
- **On-path obstacle.** With probability ``task.path_obstacle_probability`` the first obstacle is centred on
  the start–goal line at 35–65 % of the way, offset sideways by up to ±0.5 m: far enough from both ends to
  leave the robot room and the goal clear on the usual 3–6 m rounds, close enough to the line that the box
  must be steered around it. The others, and a path obstacle that finds no place in 100 draws, are uniform.
- Obstacles keep ``wall_clearance`` from the walls and from each other. One that finds no place in 200 draws
  is left out.

**Streams.** :func:`layout_rng` gives the generator of a run's layouts, derived from the run seed and a
purpose (``"training"`` or ``"evaluation"``) and independent of every other random process of the run
(exploration, reward and action noise), so that changing a learner or a noise setting changes no layout.
The evaluation stream is disjoint from the training stream: its layouts never occur in training.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from models.specs import OBSTACLES
from sqkf.errors import ConfigError

#: Obstacle kinds, with the MuJoCo models of the same names.
OBSTACLE_KINDS = ("bin", "crate")

#: Streams of layouts a run may draw from; their generators are independent.
PURPOSES = ("training", "evaluation")

_MAX_TRIES = 200  # rejection-sampling attempts per goal or obstacle before giving up on it
_PATH_FRACTION = (0.35, 0.65)  # where on the start–goal line the on-path obstacle is centred
_PATH_OFFSET = 0.5  # largest sideways offset of the on-path obstacle from that line [m]
_STREAM_KEY = 0x1A7  # spawn key that separates the layout streams from the run's other generators


def footprint_radius(kind: str) -> float:
    """Radius of an obstacle kind's circumscribed circle in the floor plane [m], from ``models.specs``.

    Raises:
        ConfigError: `kind` is not one of :data:`OBSTACLE_KINDS`.
    """
    if kind == "bin":
        return float(OBSTACLES.bin_radius)
    if kind == "crate":
        return float(math.hypot(OBSTACLES.crate_size[0] / 2, OBSTACLES.crate_size[1] / 2))
    raise ConfigError(f"unknown obstacle kind {kind!r}; accepted kinds are {OBSTACLE_KINDS}")


class Obstacle(NamedTuple):
    """One obstacle of a layout, world frame.

    Attributes:
        kind: "bin" or "crate".
        x: Centre x [m].
        y: Centre y [m].
        yaw: Heading [rad] (a bin's is irrelevant).
        radius: Footprint radius [m], :func:`footprint_radius` of the kind: the disc that the planar world
            and the state encoding use.
    """

    kind: str
    x: float
    y: float
    yaw: float
    radius: float


class Layout(NamedTuple):
    """The layout of one round, world frame.

    Attributes:
        box_pose: (x [m], y [m], yaw [rad]) of the box at the start.
        goal: (x, y) of the goal point [m].
        obstacles: The round's obstacles.
    """

    box_pose: tuple[float, float, float]
    goal: tuple[float, float]
    obstacles: tuple[Obstacle, ...]

    @property
    def discs(self) -> tuple[tuple[float, float, float], ...]:
        """The obstacles as discs (x [m], y [m], radius [m]), as the planar world and the encoding see them."""
        return tuple((o.x, o.y, o.radius) for o in self.obstacles)


def layout_rng(seed: int, purpose: str = "training") -> np.random.Generator:
    """The generator of a run's layouts: the same for every learner and world with this `seed`.

    Args:
        seed: The run seed, an integer >= 0.
        purpose: "training" or "evaluation"; the two streams are independent of each other and of
            ``numpy.random.default_rng(seed)``, the run's exploration and noise generator.

    Raises:
        ConfigError: a negative or non-integer seed, or an unknown purpose.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f"seed must be an integer >= 0, got {seed!r}")
    if purpose not in PURPOSES:
        raise ConfigError(f"unknown layout purpose {purpose!r}; accepted: {', '.join(PURPOSES)}")
    sequence = np.random.SeedSequence(int(seed), spawn_key=(_STREAM_KEY, PURPOSES.index(purpose)))
    return np.random.Generator(np.random.PCG64(sequence))


class LayoutStream:
    """The sequence of layouts of one run: layout j is the same for every learner and world with this seed.

    Args:
        task: The task definition (a :class:`~tasks.box_task.BoxPushingTask`).
        seed: The run seed, an integer >= 0.
        purpose: "training" or "evaluation" (see :func:`layout_rng`).
    """

    def __init__(self, task, seed: int, purpose: str = "training") -> None:
        self.rng = layout_rng(seed, purpose)  # validates the seed and the purpose
        self.task = task
        self.seed = int(seed)
        self.purpose = purpose

    def next(self) -> Layout:
        """The next layout of the stream."""
        return sample_layout(self.task, self.rng)

    def take(self, count: int) -> list[Layout]:
        """The next `count` layouts."""
        return [self.next() for _ in range(count)]


def gap_to_box(box_pose: tuple[float, float, float], half_length: float, half_width: float, px: float,
               py: float) -> float:
    """Distance from a point to the box's rectangle [m] (0 inside).

    Args:
        box_pose: (x [m], y [m], yaw [rad]) of the box.
        half_length: Half the box's extent along its x axis [m].
        half_width: Half the box's extent along its y axis [m].
        px: The point's x [m].
        py: The point's y [m].
    """
    x, y, yaw = box_pose
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = px - x, py - y
    ex = max(abs(c * dx + s * dy) - half_length, 0.0)
    ey = max(abs(c * dy - s * dx) - half_width, 0.0)
    return math.hypot(ex, ey)


def sample_layout(task, rng: np.random.Generator) -> Layout:
    """Draw the layout of one round from `rng` (the rules are in the module docstring).

    Draw order: box x, y, yaw; goal; the obstacle count (uniform in ``task.obstacle_count_range``); whether
    the first obstacle is on the path; then per obstacle its kind (uniform over ``task.obstacle_kinds``),
    its place and its yaw.

    Args:
        task: The task definition (a :class:`~tasks.box_task.BoxPushingTask`).
        rng: The layout generator, e.g. :func:`layout_rng` or a :class:`LayoutStream`'s.

    Raises:
        ConfigError: `rng` is not a ``numpy.random.Generator``.
    """
    if not isinstance(rng, np.random.Generator):
        raise ConfigError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    half = task.arena_size / 2
    a, b = task.half_extents
    clear = task.wall_clearance
    box_lim = half - task.box_radius - task.robot_clearance
    goal_lim = half - task.box_radius - clear

    x = float(rng.uniform(-box_lim, box_lim))
    y = float(rng.uniform(-box_lim, box_lim))
    box_pose = (x, y, float(rng.uniform(-math.pi, math.pi)))
    goal = _sample_goal(task, rng, x, y, goal_lim)

    lo, hi = task.obstacle_count_range
    n_obstacles = int(rng.integers(lo, hi + 1))
    on_path = n_obstacles > 0 and bool(rng.random() < task.path_obstacle_probability)
    obstacles: list[Obstacle] = []
    for j in range(n_obstacles):
        kind = task.obstacle_kinds[int(rng.integers(len(task.obstacle_kinds)))]
        r = footprint_radius(kind)
        for attempt in range(_MAX_TRIES):
            if j == 0 and on_path and attempt < _MAX_TRIES // 2:
                ox, oy = _on_path_point(rng, box_pose, goal)
            else:
                olim = half - r - clear
                ox, oy = float(rng.uniform(-olim, olim)), float(rng.uniform(-olim, olim))
            if _fits(task, box_pose, goal, obstacles, ox, oy, r):
                obstacles.append(Obstacle(kind, ox, oy, float(rng.uniform(-math.pi, math.pi)), r))
                break
    return Layout(box_pose, goal, tuple(obstacles))


def _sample_goal(task, rng: np.random.Generator, x: float, y: float, lim: float) -> tuple[float, float]:
    for _ in range(_MAX_TRIES):
        gx, gy = float(rng.uniform(-lim, lim)), float(rng.uniform(-lim, lim))
        if math.hypot(gx - x, gy - y) >= task.min_start_goal_distance:
            return gx, gy
    # Only reachable for a minimum distance close to the arena's diagonal: the farthest corner.
    return (-lim if x > 0 else lim), (-lim if y > 0 else lim)


def _on_path_point(rng: np.random.Generator, box_pose: tuple[float, float, float],
                   goal: tuple[float, float]) -> tuple[float, float]:
    x, y = box_pose[0], box_pose[1]
    t = float(rng.uniform(*_PATH_FRACTION))
    side = float(rng.uniform(-_PATH_OFFSET, _PATH_OFFSET))
    lx, ly = goal[0] - x, goal[1] - y
    norm = math.hypot(lx, ly)
    return x + t * lx - side * ly / norm, y + t * ly + side * lx / norm


def _fits(task, box_pose, goal, obstacles, ox: float, oy: float, r: float) -> bool:
    """Whether an obstacle of footprint radius `r` at (ox, oy) keeps every clearance."""
    half, clear = task.arena_size / 2, task.wall_clearance
    if abs(ox) > half - r - clear or abs(oy) > half - r - clear:
        return False
    a, b = task.half_extents
    if gap_to_box(box_pose, a, b, ox, oy) < r + task.robot_clearance:
        return False
    if math.hypot(ox - goal[0], oy - goal[1]) < r + task.box_radius + clear:
        return False
    return all(math.hypot(ox - o.x, oy - o.y) >= r + o.radius + clear for o in obstacles)
