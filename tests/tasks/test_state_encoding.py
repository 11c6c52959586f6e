import math

import pytest

from sqkf.errors import ConfigError
from tasks import state_encoding as se


def test_round_trip_all_states():
    assert se.N_STATES == 2048
    seen = set()
    for s in range(se.N_STATES):
        g, bits = se.decode(s)
        assert 0 <= g < 8 and 0 <= bits < 256
        assert se.encode(g, bits) == s
        seen.add((g, bits))
    assert len(seen) == 2048


@pytest.mark.parametrize("k", range(8))
def test_goal_sector_worked_examples(k):
    # The box at (1, 2) faces world +y (yaw 90°): box-frame angle θ is world angle θ + 90°.
    pose = (1.0, 2.0, math.pi / 2)
    for offset_deg in (0.0, -22.0, 22.0):
        world = math.radians(k * 45.0 + offset_deg + 90.0)
        goal = (1.0 + 3.0 * math.cos(world), 2.0 + 3.0 * math.sin(world))
        assert se.goal_sector(pose, goal) == k
        assert se.encode_world(pose, goal, ()) == se.encode(k, 0)


def test_sector_boundaries_are_half_open():
    assert se.sector(math.cos(math.radians(22.4)), math.sin(math.radians(22.4))) == 0
    assert se.sector(math.cos(math.radians(22.6)), math.sin(math.radians(22.6))) == 1
    assert se.sector(math.cos(math.radians(-22.4)), math.sin(math.radians(-22.4))) == 0
    assert se.sector(math.cos(math.radians(-22.6)), math.sin(math.radians(-22.6))) == 7
    assert se.sector(-1.0, 0.0) == 4
    assert se.sector(-1.0, -1e-12) == 4
    assert se.sector(0.0, 0.0) == 0


@pytest.mark.parametrize("k", range(8))
def test_obstacle_sector_worked_examples(k):
    # The box at the origin with yaw 30°; an obstacle of radius 0.25 with its centre 2.0 m from the box
    # centre in box-frame direction k·45°. The box's rectangle reaches at most 0.72 m out, so the disc's
    # gap is at most 2.0 − 0.25 − 0.4 = 1.35 m <= 1.5 m: it is seen, in sector k only.
    yaw = math.radians(30.0)
    pose = (0.0, 0.0, yaw)
    world = yaw + math.radians(k * 45.0)
    obstacle = (2.0 * math.cos(world), 2.0 * math.sin(world), 0.25)
    assert se.obstacle_occupancy(pose, [obstacle]) == 1 << k
    # pushed out to 4 m it is beyond the sensing radius
    far = (4.0 * math.cos(world), 4.0 * math.sin(world), 0.25)
    assert se.obstacle_occupancy(pose, [far]) == 0


def test_sensing_radius_is_measured_from_the_disc_to_the_box_rectangle():
    pose = (0.0, 0.0, 0.0)
    r = 0.2
    # straight ahead: the front face is at x = 0.6
    assert se.obstacle_occupancy(pose, [(0.6 + 1.5 + r - 1e-9, 0.0, r)]) == 1
    assert se.obstacle_occupancy(pose, [(0.6 + 1.5 + r + 1e-6, 0.0, r)]) == 0
    # off the front-left corner (0.6, 0.4), along the diagonal: the gap is the corner distance
    u = 1.0 / math.sqrt(2.0)
    d = 1.5 + r
    near = (0.6 + (d - 1e-9) * u, 0.4 + (d - 1e-9) * u, r)
    far = (0.6 + (d + 1e-6) * u, 0.4 + (d + 1e-6) * u, r)
    assert se.obstacle_occupancy(pose, [near]) == 1 << 1
    assert se.obstacle_occupancy(pose, [far]) == 0


def test_several_obstacles_and_combined_state():
    pose = (0.5, -0.5, math.pi)  # box faces world −x
    obstacles = [(-1.5, -0.5, 0.3),  # ahead in the box frame: sector 0
                 (0.5, 1.0, 0.2),    # world +y is box −y: sector 6
                 (0.5, 1.2, 0.2),    # also sector 6
                 (3.5, 3.5, 0.3)]    # out of range
    bits = se.obstacle_occupancy(pose, obstacles)
    assert bits == (1 << 0) | (1 << 6)
    goal = (0.5, -4.0)  # world −y is box +y: sector 2
    assert se.encode_world(pose, goal, obstacles) == se.encode(2, bits) == 2 * 256 + bits


def test_bad_values_raise():
    with pytest.raises(ConfigError, match=r"goal_sector must lie in 0..7, got 8"):
        se.encode(8, 0)
    with pytest.raises(ConfigError, match=r"occupancy_bits must lie in 0..255, got 256"):
        se.encode(0, 256)
    with pytest.raises(ConfigError, match=r"state must lie in 0..2047, got 2048"):
        se.decode(2048)
