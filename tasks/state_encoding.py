"""The world state s that both worlds hand to the learners: goal sector × obstacle occupancy (× a near bit).

Two named, versioned encodings (:data:`ENCODINGS`); a task selects one by name
(``BoxPushingTask.state_encoding``) and Q-table files record its name, version and |S|:

==========================  =======  ======  ================================================================
name                        version  |S|     s
==========================  =======  ======  ================================================================
``goal8_obstacle8``         1        2048    256 · goal_sector + occupancy_bits (the paper-like encoding)
``goal8_obstacle8_near1``   1        4096    the above + 2048 · near, near = 1 when an obstacle's disc lies
                                             within :data:`NEAR_RADIUS` (0.4 m) of the box (the default)
``goal8_obstacle8_near1_``  1        4096    ``goal8_obstacle8_near1`` where the arena's walls count as
``walls``                                    obstacles too (below)
==========================  =======  ======  ================================================================

Why walls (beyond the paper, for robots that need room). Where a robot can push only where its body fits
(``PlanarConfig.robot_room``, and always in the MuJoCo world), a box next to a wall cannot be pushed away from
it, yet the first two encodings do not see the walls. ``goal8_obstacle8_near1_walls`` counts each wall as an
obstacle: a wall whose line lies within the sensing radius of the box's rectangle sets the bit of the sector
of the direction from the box to the wall, and one within :data:`NEAR_RADIUS` the near bit. The
walls are the task's known arena (``BoxPushingTask.arena_size``), so every state source of both worlds adds them
the same way.

Why the near bit (beyond the paper). With ``goal8_obstacle8`` the state cannot tell an obstacle 1.5 m away
from one touching the box, so the same push sometimes pays and sometimes collides, and sequential Q locks
into joint actions whose pushes cancel in obstacle states (issue 12). One bit that says "an obstacle is
within 0.4 m of the box" doubles |S| and separates the two cases; 0.4 m is about the distance the box moves
in one or two decision steps.

**Sectors.** Directions are measured in the box frame, counter-clockwise from the box's +x axis (its long
axis). Sector k (k = 0..7) covers the half-open interval [k·45° − 22.5°, k·45° + 22.5°): sector 0 is
straight ahead (+x), 2 is left (+y), 4 is behind (−x) and 6 is right (−y). A point exactly at the box
centre has direction 0° (sector 0).

**Goal sector.** The sector of the direction from the box centre to the goal point.

**Obstacle occupancy.** Bit k (value 2**k) is set when at least one obstacle lies in sector k and within
sensing range. Each obstacle is given as a disc (x, y, radius) in the world frame; a box-shaped obstacle
is given as its circumscribed disc, so it is seen a little early. An obstacle is within sensing range when
the distance from its disc to the box's rectangle is at most the sensing radius (1.5 m, the paper's
sensing range): ``dist(centre, rectangle) − radius ≤ sensing_radius``, where dist is 0 inside the
rectangle. Its sector is that of the direction from the box centre to the obstacle's centre.

Everything here is plain Python on floats: the planar world calls it on every decision step.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from typing import NamedTuple

from models.specs import ARENA, BOX
from sqkf.errors import ConfigError

#: Name of the paper-like encoding (version 1), recorded in Q-table files.
NAME = "goal8_obstacle8"
#: Version recorded in Q-table files; bump it when the meaning of a state changes.
VERSION = 1
#: Number of direction sectors (45° each).
N_SECTORS = 8
#: Number of occupancy patterns, 2**N_SECTORS.
N_OCCUPANCY = 256
#: |S|.
N_STATES = N_SECTORS * N_OCCUPANCY
#: Default box half extents (half length along box x, half width along box y) [m], from ``models.specs.BOX``.
HALF_EXTENTS = (BOX.size[0] / 2, BOX.size[1] / 2)
#: Default sensing radius [m] (paper Section IV: the robots sense within 1.5 m).
SENSING_RADIUS = 1.5

#: Obstacles whose disc is this close to the box's rectangle set the near bit of ``goal8_obstacle8_near1`` [m].
NEAR_RADIUS = 0.4
#: Name of the encoding with the near bit.
NEAR_NAME = "goal8_obstacle8_near1"
#: |S| of the encoding with the near bit: 2 × 2048.
NEAR_N_STATES = 2 * N_STATES
#: The encoding a task uses unless it names another.
DEFAULT = NEAR_NAME

_INV_SECTOR = N_SECTORS / (2.0 * math.pi)  # sectors per radian


class StateEncoding(NamedTuple):
    """A named, versioned state encoding.

    Attributes:
        name: Recorded in Q-table files (with `version` and `n_states`); loading across names is an error.
        version: Bump it when the meaning of a state changes.
        n_states: |S|.
        encode_pose: ``encode_pose(x, y, yaw, goal_x, goal_y, obstacles, half_length, half_width,
            sensing_radius) -> s``, the worlds' per-step path (arguments as :func:`encode_pose`).
        description: One line for docs and error messages.
    """

    name: str
    version: int
    n_states: int
    encode_pose: Callable[..., int]
    description: str

    def encode_world(self, box_pose: Sequence[float], goal_xy: Sequence[float],
                     obstacles: Sequence[Sequence[float]], half_extents: Sequence[float] = HALF_EXTENTS,
                     sensing_radius: float = SENSING_RADIUS) -> int:
        """The state s of a world (arguments as :func:`encode_world`)."""
        x, y, yaw = box_pose
        return self.encode_pose(x, y, yaw, goal_xy[0], goal_xy[1], obstacles, half_extents[0], half_extents[1],
                                sensing_radius)


def sector(x: float, y: float) -> int:
    """The sector 0..7 of the direction (x, y) in the box frame (see the module docstring)."""
    return int(math.floor(math.atan2(y, x) * _INV_SECTOR + 0.5)) % N_SECTORS


def encode(goal_sector: int, occupancy_bits: int) -> int:
    """s = 256 · goal_sector + occupancy_bits.

    Raises:
        ConfigError: goal_sector outside 0..7 or occupancy_bits outside 0..255.
    """
    if not 0 <= goal_sector < N_SECTORS:
        raise ConfigError(f"goal_sector must lie in 0..{N_SECTORS - 1}, got {goal_sector}")
    if not 0 <= occupancy_bits < N_OCCUPANCY:
        raise ConfigError(f"occupancy_bits must lie in 0..{N_OCCUPANCY - 1}, got {occupancy_bits}")
    return goal_sector * N_OCCUPANCY + occupancy_bits


def decode(state: int) -> tuple[int, int]:
    """(goal_sector, occupancy_bits) of a state s.

    Raises:
        ConfigError: state outside 0..2047.
    """
    if not 0 <= state < N_STATES:
        raise ConfigError(f"state must lie in 0..{N_STATES - 1}, got {state}")
    return divmod(int(state), N_OCCUPANCY)


def goal_sector(box_pose: Sequence[float], goal_xy: Sequence[float]) -> int:
    """The sector of the goal seen from the box centre, in the box frame.

    Args:
        box_pose: (x [m], y [m], yaw [rad]) of the box in the world frame.
        goal_xy: (x, y) of the goal in the world frame [m].
    """
    x, y, yaw = box_pose
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = goal_xy[0] - x, goal_xy[1] - y
    return sector(c * dx + s * dy, c * dy - s * dx)


def obstacle_occupancy(box_pose: Sequence[float], obstacles: Sequence[Sequence[float]],
                       half_extents: Sequence[float] = HALF_EXTENTS,
                       sensing_radius: float = SENSING_RADIUS) -> int:
    """The occupancy bits of the 8 box-centred sectors.

    Args:
        box_pose: (x [m], y [m], yaw [rad]) of the box in the world frame.
        obstacles: Discs (x [m], y [m], radius [m]) in the world frame.
        half_extents: (half length, half width) of the box [m].
        sensing_radius: Largest disc-to-box distance that counts [m].

    Returns:
        Bit k set when an obstacle in sector k is within sensing range.
    """
    x, y, yaw = box_pose
    return _occupancy(x, y, math.cos(yaw), math.sin(yaw), obstacles, half_extents[0], half_extents[1],
                      sensing_radius)


def encode_world(box_pose: Sequence[float], goal_xy: Sequence[float], obstacles: Sequence[Sequence[float]],
                 half_extents: Sequence[float] = HALF_EXTENTS, sensing_radius: float = SENSING_RADIUS) -> int:
    """The state s of a world: goal sector and obstacle occupancy (arguments as above)."""
    x, y, yaw = box_pose
    return encode_pose(x, y, yaw, goal_xy[0], goal_xy[1], obstacles, half_extents[0], half_extents[1],
                       sensing_radius)


def encode_pose(x: float, y: float, yaw: float, goal_x: float, goal_y: float,
                obstacles: Sequence[Sequence[float]], half_length: float = HALF_EXTENTS[0],
                half_width: float = HALF_EXTENTS[1], sensing_radius: float = SENSING_RADIUS) -> int:
    """:func:`encode_world` on plain floats, without packing the pose (the worlds' per-step path)."""
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = goal_x - x, goal_y - y
    g = int(math.floor(math.atan2(c * dy - s * dx, c * dx + s * dy) * _INV_SECTOR + 0.5)) % N_SECTORS
    return g * N_OCCUPANCY + _occupancy(x, y, c, s, obstacles, half_length, half_width, sensing_radius)


def _occupancy(x: float, y: float, c: float, s: float, obstacles: Sequence[Sequence[float]], a: float,
               b: float, sensing_radius: float) -> int:
    bits = 0
    reach = math.sqrt(a * a + b * b) + sensing_radius  # beyond this plus the radius nothing can count
    for ox, oy, r in obstacles:
        dx, dy = ox - x, oy - y
        far = reach + r
        if dx * dx + dy * dy > far * far:
            continue
        bx, by = c * dx + s * dy, c * dy - s * dx  # obstacle centre in the box frame
        ex = abs(bx) - a
        ey = abs(by) - b
        if ex > 0.0:
            gap = math.sqrt(ex * ex + ey * ey) if ey > 0.0 else ex
        else:
            gap = ey if ey > 0.0 else 0.0
        if gap - r <= sensing_radius:
            bits |= 1 << (int(math.floor(math.atan2(by, bx) * _INV_SECTOR + 0.5)) % N_SECTORS)
    return bits


def near_obstacle(box_pose: Sequence[float], obstacles: Sequence[Sequence[float]],
                  half_extents: Sequence[float] = HALF_EXTENTS, near_radius: float = NEAR_RADIUS) -> bool:
    """Whether some obstacle's disc lies within `near_radius` of the box's rectangle.

    Args:
        box_pose: (x [m], y [m], yaw [rad]) of the box in the world frame.
        obstacles: Discs (x [m], y [m], radius [m]) in the world frame.
        half_extents: (half length, half width) of the box [m].
        near_radius: Largest disc-to-box distance that counts [m].
    """
    x, y, yaw = box_pose
    return _near(x, y, math.cos(yaw), math.sin(yaw), obstacles, half_extents[0], half_extents[1], near_radius)


def encode_near(v1_state: int, near: bool) -> int:
    """s of ``goal8_obstacle8_near1``: the ``goal8_obstacle8`` state plus 2048 when `near`.

    Raises:
        ConfigError: v1_state outside 0..2047.
    """
    if not 0 <= v1_state < N_STATES:
        raise ConfigError(f"v1_state must lie in 0..{N_STATES - 1}, got {v1_state}")
    return int(v1_state) + (N_STATES if near else 0)


def decode_near(state: int) -> tuple[int, int, bool]:
    """(goal_sector, occupancy_bits, near) of a ``goal8_obstacle8_near1`` state.

    Raises:
        ConfigError: state outside 0..4095.
    """
    if not 0 <= state < NEAR_N_STATES:
        raise ConfigError(f"state must lie in 0..{NEAR_N_STATES - 1}, got {state}")
    near, v1 = divmod(int(state), N_STATES)
    return (*divmod(v1, N_OCCUPANCY), bool(near))


def encode_pose_near(x: float, y: float, yaw: float, goal_x: float, goal_y: float,
                     obstacles: Sequence[Sequence[float]], half_length: float = HALF_EXTENTS[0],
                     half_width: float = HALF_EXTENTS[1], sensing_radius: float = SENSING_RADIUS) -> int:
    """:func:`encode_pose` plus 2048 when an obstacle lies within :data:`NEAR_RADIUS` of the box."""
    state = encode_pose(x, y, yaw, goal_x, goal_y, obstacles, half_length, half_width, sensing_radius)
    if state % N_OCCUPANCY == 0:  # no obstacle within the sensing radius, so none within the near radius
        return state
    near = _near(x, y, math.cos(yaw), math.sin(yaw), obstacles, half_length, half_width, NEAR_RADIUS)
    return state + N_STATES if near else state


def _near(x: float, y: float, c: float, s: float, obstacles: Sequence[Sequence[float]], a: float, b: float,
          near_radius: float) -> bool:
    for ox, oy, r in obstacles:
        dx, dy = ox - x, oy - y
        ex = abs(c * dx + s * dy) - a
        ey = abs(c * dy - s * dx) - b
        if ex > 0.0:
            gap = math.sqrt(ex * ex + ey * ey) if ey > 0.0 else ex
        else:
            gap = ey if ey > 0.0 else 0.0
        if gap - r <= near_radius:
            return True
    return False


#: Name of the encoding that also sees the arena's walls.
WALLS_NAME = "goal8_obstacle8_near1_walls"


def encode_pose_near_walls(x: float, y: float, yaw: float, goal_x: float, goal_y: float,
                           obstacles: Sequence[Sequence[float]], half_length: float = HALF_EXTENTS[0],
                           half_width: float = HALF_EXTENTS[1], sensing_radius: float = SENSING_RADIUS,
                           arena_half: float = ARENA.size / 2) -> int:
    """:func:`encode_pose_near` with the walls of an arena of half side `arena_half` [m] among the obstacles:
    a wall within `sensing_radius` of the box's rectangle sets the bit of the sector it faces, one within
    :data:`NEAR_RADIUS` the near bit."""
    state = encode_pose_near(x, y, yaw, goal_x, goal_y, obstacles, half_length, half_width, sensing_radius)
    c, s = math.cos(yaw), math.sin(yaw)
    ex = half_length * abs(c) + half_width * abs(s)  # the box's half extents on world x and y [m]
    ey = half_length * abs(s) + half_width * abs(c)
    for gap, dx, dy in ((arena_half - x - ex, 1.0, 0.0), (arena_half + x - ex, -1.0, 0.0),
                        (arena_half - y - ey, 0.0, 1.0), (arena_half + y - ey, 0.0, -1.0)):
        if gap <= sensing_radius:
            state |= 1 << sector(c * dx + s * dy, c * dy - s * dx)
            if gap <= NEAR_RADIUS:
                state |= N_STATES
    return state


#: The encodings a task may select, by name.
ENCODINGS: dict[str, StateEncoding] = {
    e.name: e for e in (
        StateEncoding(NAME, VERSION, N_STATES, encode_pose,
                      "goal sector (8) x obstacle occupancy of 8 sectors within the sensing radius"),
        StateEncoding(NEAR_NAME, 1, NEAR_N_STATES, encode_pose_near,
                      f"goal8_obstacle8 x one bit: an obstacle within {NEAR_RADIUS} m of the box"),
        StateEncoding(WALLS_NAME, 1, NEAR_N_STATES, encode_pose_near_walls,
                      "goal8_obstacle8_near1 with the arena's walls counted as obstacles"),
    )
}


def get_encoding(name: str, arena_half: float | None = None) -> StateEncoding:
    """The encoding registered under `name`; for :data:`WALLS_NAME` with `arena_half` given, one whose
    ``encode_pose`` sees the walls of that arena (half side [m]; default: ``models.specs.ARENA``'s).

    Raises:
        ConfigError: `name` is not in :data:`ENCODINGS`.
    """
    try:
        encoding = ENCODINGS[name]
    except (KeyError, TypeError):
        raise ConfigError(f"unknown state_encoding {name!r}; accepted: {', '.join(ENCODINGS)}") from None
    if name == WALLS_NAME and arena_half is not None and arena_half != ARENA.size / 2:
        encoding = encoding._replace(encode_pose=functools.partial(encode_pose_near_walls, arena_half=arena_half))
    return encoding
