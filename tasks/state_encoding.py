"""The world state s that both worlds hand to the learners: goal sector × obstacle occupancy.

s = 256 · goal_sector + occupancy_bits, so |S| = 8 × 256 = 2048.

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

import math
from collections.abc import Sequence

from models.specs import BOX
from sqkf.errors import ConfigError

#: Name recorded in Q-table files.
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

_INV_SECTOR = N_SECTORS / (2.0 * math.pi)  # sectors per radian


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
