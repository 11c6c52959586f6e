"""The encoding that counts the arena's walls as obstacles (goal8_obstacle8_near1_walls)."""

import math

import numpy as np
import pytest

from tasks import state_encoding as se
from tasks.box_task import BoxPushingTask
from tasks.layout import LayoutStream

WALLS = se.ENCODINGS[se.WALLS_NAME]
NEAR = se.ENCODINGS[se.NEAR_NAME]
GOAL = (0.0, 3.0)


def test_a_box_far_from_every_wall_has_the_near1_state():
    rng = np.random.default_rng(3)
    for layout in LayoutStream(BoxPushingTask(), 2).take(50):
        x, y, _ = layout.box_pose
        if max(abs(x), abs(y)) + BoxPushingTask().box_radius + se.SENSING_RADIUS < 4.0:
            assert WALLS.encode_world(layout.box_pose, layout.goal, layout.discs) == \
                NEAR.encode_world(layout.box_pose, layout.goal, layout.discs)
    pose = (float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1)), float(rng.uniform(-math.pi, math.pi)))
    assert WALLS.encode_world(pose, GOAL, []) == NEAR.encode_world(pose, GOAL, [])


@pytest.mark.parametrize(("pose", "sector"), [
    ((3.0, 0.0, 0.0), 0),  # the wall x = +4 lies 0.4 m ahead of the front face: sector 0 (ahead)
    ((-3.0, 0.0, 0.0), 4),  # x = -4 behind
    ((0.0, 3.2, 0.0), 2),  # y = +4 to the left (0.4 m from the long face)
    ((0.0, 3.2, math.pi / 2), 0),  # turned a quarter: the same wall is ahead
])
def test_a_near_wall_sets_its_sector_bit_and_the_near_bit(pose, sector):
    goal_sector, bits, near = se.decode_near(WALLS.encode_world(pose, GOAL, []))
    assert bits == 1 << sector and near
    assert goal_sector == se.decode_near(NEAR.encode_world(pose, GOAL, []))[0]


def test_a_wall_within_sensing_range_but_beyond_the_near_radius():
    # Front face at x = 2.3: the wall x = +4 is 1.7 m away (> 1.5, unseen); at x = 2.6 it is 1.4 m away.
    assert se.decode_near(WALLS.encode_world((1.7, 0.0, 0.0), GOAL, []))[1] == 0
    _, bits, near = se.decode_near(WALLS.encode_world((2.0, 0.0, 0.0), GOAL, []))
    assert bits == 1 and not near


def test_walls_and_obstacles_together():
    pose, bin_behind = (3.0, 0.0, 0.0), (1.7, 0.0, 0.25)  # a bin 0.45 m behind the rear face
    _, bits, near = se.decode_near(WALLS.encode_world(pose, GOAL, [bin_behind]))
    assert bits == (1 << 0) | (1 << 4) and near


def test_the_task_binds_its_own_arena():
    small = BoxPushingTask(arena_size=7.0, state_encoding=se.WALLS_NAME)
    pose = (2.5, 0.0, 0.0)  # front face at 3.1: 0.4 m from the wall of a 7 m arena, 0.9 m from an 8 m one's
    _, bits, near = se.decode_near(small.encoding.encode_world(pose, GOAL, []))
    assert bits == 1 and near
    _, bits, near = se.decode_near(BoxPushingTask(state_encoding=se.WALLS_NAME).encoding.encode_world(pose, GOAL, []))
    assert bits == 1 and not near


def test_the_walls_are_judged_by_the_box_rectangles_true_distance_at_any_yaw():
    """Against the box's corners: a wall counts when the nearest corner lies within the sensing radius of it,
    and sets the near bit within 0.4 m, whatever the box's yaw (a tilted box's corner comes nearest)."""
    rng = np.random.default_rng(8)
    a, b = se.HALF_EXTENTS
    checked = near_seen = 0
    for _ in range(3000):
        pose = (float(rng.uniform(-3.2, 3.2)), float(rng.uniform(-3.2, 3.2)), float(rng.uniform(-math.pi, math.pi)))
        c, s = math.cos(pose[2]), math.sin(pose[2])
        corners = [(pose[0] + c * u - s * v, pose[1] + s * u + c * v) for u in (-a, a) for v in (-b, b)]
        gaps = {(1, 0): 4.0 - max(p[0] for p in corners), (-1, 0): 4.0 + min(p[0] for p in corners),
                (0, 1): 4.0 - max(p[1] for p in corners), (0, -1): 4.0 + min(p[1] for p in corners)}
        bits, near = 0, False
        for (dx, dy), gap in gaps.items():
            if gap <= se.SENSING_RADIUS:
                bits |= 1 << se.sector(c * dx + s * dy, c * dy - s * dx)
                near = near or gap <= se.NEAR_RADIUS
        _, got_bits, got_near = se.decode_near(WALLS.encode_world(pose, GOAL, []))
        assert (got_bits, got_near) == (bits, near), pose
        checked += 1
        near_seen += near
    assert near_seen > 100
