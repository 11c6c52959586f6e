"""The box-pushing task that both worlds share: arena, box, goal, obstacles, robots and pushing locations.

The paper leaves the task's geometry out; the defaults below are this testbed's choices (DESIGN §3).

Frames: the world frame has its origin at the arena centre, x east, y north, yaw ψ counter-clockwise from
+x. The box frame has its origin at the box centre and its x axis along the box's long side.

Actions (pushing locations) in the box frame, for the default box (length L = 1.2 m along x, width
W = 0.8 m along y) and long-face offset 0.3 m. A robot pushes at the contact point along the face's inward
normal; the torque column is the z moment r × n per newton of push (counter-clockwise positive).

==  ==============  ================  ==============  ==============
id  face            contact [m]       push normal     torque [m]
==  ==============  ================  ==============  ==============
0   rear  (−x)      (−0.6,  0.0)      (+1,  0)         0.0
1   right (−y)      (−0.3, −0.4)      ( 0, +1)        −0.3
2   right (−y)      (+0.3, −0.4)      ( 0, +1)        +0.3
3   front (+x)      (+0.6,  0.0)      (−1,  0)         0.0
4   left  (+y)      (+0.3, +0.4)      ( 0, −1)        −0.3
5   left  (+y)      (−0.3, +0.4)      ( 0, −1)        +0.3
==  ==============  ================  ==============  ==============

So 0 pushes the box forward (+x), 1+2 push it sideways (+y) without turning, 2+5 turn it in place
counter-clockwise and 1+4 clockwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

from models.specs import ARENA, BOX
from sqkf.errors import ConfigError
from sqkf.spec import TaskSpec
from tasks import state_encoding as encodings
from tasks.layout import OBSTACLE_KINDS
from tasks.reward import RewardWeights
from tasks.round_rules import RoundRules

#: Robot kinds a task may name: the Pioneer 3-AT (four wheels, skid steer) and the Pioneer 3-DX.
ROBOT_KINDS = ("p3at", "p3dx")

#: Number of pushing locations (actions) on the box.
N_PUSHING_LOCATIONS = 6


class PushingLocation(NamedTuple):
    """One pushing location (action) in the box frame.

    Attributes:
        action: The action id, 0..5.
        face: "rear" (−x), "right" (−y), "front" (+x) or "left" (+y).
        contact: Contact point (x, y) on the box boundary, box frame [m].
        normal: Unit inward normal (x, y) of the face: the push direction, box frame.
        torque_arm: z moment about the box centre per newton of push, r × n [m] (CCW positive).
    """

    action: int
    face: str
    contact: tuple[float, float]
    normal: tuple[float, float]
    torque_arm: float


@dataclass(frozen=True)
class BoxPushingTask:
    """The task definition shared by the planar and the MuJoCo world.

    The arena size, the box size, the goal radius and the obstacle kinds' sizes default to the models'
    single source, :mod:`models.specs` (``ARENA``, ``BOX``, ``OBSTACLES``): the MuJoCo world compiles its
    models from the same numbers. ``tests/test_single_source.py`` checks every copy.

    Attributes:
        arena_size: Side of the square arena [m]; walls run along its boundary, centred on the origin.
        box_length: Box extent along its x axis (the long axis) [m].
        box_width: Box extent along its y axis [m].
        box_height: Box height [m] (visual and MuJoCo only).
        long_face_offset: |x| of the two pushing locations on each long face [m].
        goal_radius: A round succeeds when the box centre comes this close to the goal point [m].
        sensing_radius: Obstacles count in the state when their surface is this close to the box [m].
        min_start_goal_distance: Least distance between the box's start centre and the goal [m].
        wall_clearance: Least gap between the box at the goal and a wall, and between obstacles and walls or
            each other [m].
        robot_clearance: Clear floor kept around the start box's rectangle, free of walls and obstacles, for
            the robots at the pushing locations [m] (a Pioneer standing behind a face reaches about 0.6 m
            out).
        obstacle_count_range: (min, max) number of obstacles per round, inclusive.
        obstacle_kinds: Obstacle kinds drawn uniformly per obstacle, among "bin" and "crate" (sizes from
            ``models.specs.OBSTACLES``; see :mod:`tasks.layout`).
        path_obstacle_probability: Chance that the first obstacle is placed near the straight start–goal
            line, so that the box must be steered around it.
        robot_kinds: Kind of each robot, in the world's robot order. Robot 0 is the Pioneer 3-AT, which
            pushes harder; robots 1 and 2 are Pioneer 3-DX.
        max_decision_steps: Cap on decision steps per round; a round that reaches it is truncated.
        stall_window: K, decision steps over which a stall is judged (see :mod:`tasks.round_rules`).
        stall_distance: A stall is a box that moved less than this over the last K steps [m] ...
        stall_rotation: ... and turned less than this [rad].
        reward_weights: Weights of the global reward's terms.
        state_encoding: Name of the state encoding both worlds hand to the learners, one of
            ``tasks.state_encoding.ENCODINGS``: goal8_obstacle8_near1 (default, |S| = 4096: the paper-like
            goal8_obstacle8 plus a bit for an obstacle within 0.4 m of the box), goal8_obstacle8 (|S| = 2048)
            or goal8_obstacle8_near1_walls (|S| = 4096: the default with the arena's walls as obstacles).
    """

    arena_size: float = ARENA.size
    box_length: float = BOX.size[0]
    box_width: float = BOX.size[1]
    box_height: float = BOX.size[2]
    long_face_offset: float = 0.3
    goal_radius: float = ARENA.goal_radius
    sensing_radius: float = encodings.SENSING_RADIUS
    min_start_goal_distance: float = 3.0
    wall_clearance: float = 0.3
    robot_clearance: float = 0.7
    obstacle_count_range: tuple[int, int] = (1, 4)
    obstacle_kinds: tuple[str, ...] = OBSTACLE_KINDS
    path_obstacle_probability: float = 0.5
    robot_kinds: tuple[str, ...] = ("p3at", "p3dx", "p3dx")
    max_decision_steps: int = 100
    stall_window: int = 10
    stall_distance: float = 0.01
    stall_rotation: float = 0.02
    reward_weights: RewardWeights = field(default_factory=RewardWeights)
    state_encoding: str = encodings.DEFAULT

    def __post_init__(self) -> None:
        _ = self.encoding  # validates the encoding's name first: it is the cheapest check
        for name in ("arena_size", "box_length", "box_width", "box_height", "goal_radius",
                     "sensing_radius"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(f"{name} must be a finite number > 0 [m], got {value!r}")
        if self.box_length < self.box_width:
            raise ConfigError(
                f"box_length ({self.box_length} m) must be >= box_width ({self.box_width} m): "
                "the box's long axis is its x axis"
            )
        if not 0.0 < self.long_face_offset < self.box_length / 2:
            raise ConfigError(
                f"long_face_offset must lie in (0, box_length/2 = {self.box_length / 2}) m, "
                f"got {self.long_face_offset}"
            )
        for name in ("wall_clearance", "robot_clearance"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
                raise ConfigError(f"{name} must be a finite number >= 0 [m], got {value!r}")
        if self.box_radius + self.robot_clearance >= self.arena_size / 2:
            raise ConfigError(
                f"robot_clearance must be < arena_size/2 - box_radius = "
                f"{self.arena_size / 2 - self.box_radius:.3f} m, got {self.robot_clearance}"
            )
        usable = self.arena_size - 2 * (self.box_radius + self.wall_clearance)
        if not 0.0 < self.min_start_goal_distance < usable:
            raise ConfigError(
                f"min_start_goal_distance must lie in (0, {usable:.3f}) m for an arena of "
                f"{self.arena_size} m, got {self.min_start_goal_distance}"
            )
        count_range = self.obstacle_count_range
        if not (isinstance(count_range, (tuple, list)) and len(count_range) == 2):
            raise ConfigError(f"obstacle_count_range must be (min, max) integers, got {count_range!r}")
        object.__setattr__(self, "obstacle_count_range", tuple(count_range))
        lo, hi = self.obstacle_count_range
        if not (isinstance(lo, int) and isinstance(hi, int) and 0 <= lo <= hi):
            raise ConfigError(
                f"obstacle_count_range must be (min, max) integers with 0 <= min <= max, "
                f"got {self.obstacle_count_range}"
            )
        kinds = tuple(self.obstacle_kinds) if isinstance(self.obstacle_kinds, (tuple, list)) else ()
        if not kinds or any(kind not in OBSTACLE_KINDS for kind in kinds):
            raise ConfigError(
                f"obstacle_kinds must be a non-empty sequence of {OBSTACLE_KINDS}, got {self.obstacle_kinds!r}"
            )
        object.__setattr__(self, "obstacle_kinds", kinds)
        if not 0.0 <= self.path_obstacle_probability <= 1.0:
            raise ConfigError(
                f"path_obstacle_probability must lie in [0, 1], got {self.path_obstacle_probability}"
            )
        kinds = tuple(self.robot_kinds)
        if not 1 <= len(kinds) <= N_PUSHING_LOCATIONS:
            raise ConfigError(
                f"robot_kinds must name 1..{N_PUSHING_LOCATIONS} robots (one pushing location each), "
                f"got {len(kinds)}"
            )
        for kind in kinds:
            if kind not in ROBOT_KINDS:
                raise ConfigError(f"unknown robot kind {kind!r}; accepted kinds are {ROBOT_KINDS}")
        object.__setattr__(self, "robot_kinds", kinds)
        _ = self.round_rules  # validates the goal radius, the step cap and the stall thresholds
        if not isinstance(self.reward_weights, RewardWeights):
            raise ConfigError(f"reward_weights must be a RewardWeights, got {type(self.reward_weights).__name__}")

    @property
    def encoding(self) -> encodings.StateEncoding:
        """The selected state encoding (name, version, |S|, per-step encoder)."""
        return encodings.get_encoding(self.state_encoding, self.arena_size / 2)

    @property
    def round_rules(self) -> RoundRules:
        """The goal radius, step cap and stall thresholds, as both worlds apply them."""
        return RoundRules(self.goal_radius, self.max_decision_steps, self.stall_window, self.stall_distance,
                          self.stall_rotation)

    @property
    def half_extents(self) -> tuple[float, float]:
        """(box_length/2, box_width/2) [m]."""
        return (self.box_length / 2, self.box_width / 2)

    @property
    def box_radius(self) -> float:
        """Radius of the box's circumscribed circle, half its diagonal [m]."""
        return math.hypot(self.box_length / 2, self.box_width / 2)

    @property
    def pushing_locations(self) -> tuple[PushingLocation, ...]:
        """The 6 pushing locations, indexed by action id (see the module's table)."""
        a, b, c = self.box_length / 2, self.box_width / 2, self.long_face_offset
        table = (
            ("rear", (-a, 0.0), (1.0, 0.0)),
            ("right", (-c, -b), (0.0, 1.0)),
            ("right", (c, -b), (0.0, 1.0)),
            ("front", (a, 0.0), (-1.0, 0.0)),
            ("left", (c, b), (0.0, -1.0)),
            ("left", (-c, b), (0.0, -1.0)),
        )
        return tuple(
            PushingLocation(i, face, contact, normal, contact[0] * normal[1] - contact[1] * normal[0])
            for i, (face, contact, normal) in enumerate(table)
        )

    @property
    def robot_names(self) -> tuple[str, ...]:
        """Unique robot names, e.g. ("p3at", "p3dx_1", "p3dx_2")."""
        names = []
        for i, kind in enumerate(self.robot_kinds):
            same = [j for j, k in enumerate(self.robot_kinds) if k == kind]
            names.append(kind if len(same) == 1 else f"{kind}_{same.index(i) + 1}")
        return tuple(names)

    @property
    def spec(self) -> TaskSpec:
        """|S| of the selected encoding, Λ_i = {0..5} for each robot, Ω empty, and the encoding's name and version."""
        actions = tuple(range(N_PUSHING_LOCATIONS))
        encoding = self.encoding
        return TaskSpec(
            n_states=encoding.n_states,
            action_sets=tuple(actions for _ in self.robot_kinds),
            omega=frozenset(),
            robot_names=self.robot_names,
            state_encoding=encoding.name,
            state_encoding_version=encoding.version,
        )
