"""Relocalization against the arena walls from a laser scan."""

import math

import numpy as np

from tasks.mujoco.control.docking import LaserMount
from tasks.mujoco.control.wall_fix import wall_correction

MOUNT = LaserMount(0.1, 0.0, 0.0, 1.5)
H = 4.0


def scan(pose, beams=181, box=None):
    """Ranges to the arena walls (and optionally an axis-aligned box (x0, x1, y0, y1)) from the true pose."""
    x, y, th = pose
    ox, oy = x + MOUNT.x * math.cos(th), y + MOUNT.x * math.sin(th)
    out = []
    for a in th + MOUNT.yaw + np.linspace(-math.pi / 2, math.pi / 2, beams):
        d = np.array([math.cos(a), math.sin(a)])
        best = MOUNT.max_range
        for axis in (0, 1):
            for side in (-H, H):
                if abs(d[axis]) > 1e-9:
                    t = (side - (ox, oy)[axis]) / d[axis]
                    if 0 < t < best:
                        best = t
        if box is not None:
            x0, x1, y0, y1 = box
            for axis, lo, hi in ((0, x0, x1), (1, y0, y1)):
                for side in (lo, hi):
                    if abs(d[axis]) > 1e-9:
                        t = (side - (ox, oy)[axis]) / d[axis]
                        p = np.array([ox, oy]) + t * d
                        other = 1 - axis
                        bounds = (y0, y1) if other == 1 else (x0, x1)
                        if 0 < t < best and bounds[0] <= p[other] <= bounds[1]:
                            best = t
        out.append(best if best < MOUNT.max_range else MOUNT.max_range)
    return np.array(out)


def test_a_wall_ahead_fixes_the_coordinate_across_it():
    true = (3.0, 0.5, 0.0)  # facing the wall x = +4, 1 m ahead
    ranges = scan(true)
    estimate = (3.3, 0.3, math.radians(1.5))  # drifted 0.3 m toward the wall, 0.2 m along it
    shift = wall_correction(ranges, MOUNT, estimate, H)
    assert abs(estimate[0] + shift[0] - true[0]) < 0.02
    assert shift[1] == 0.0, "along the wall nothing is observable"


def test_a_corner_fixes_both_coordinates():
    true = (-3.2, -3.3, math.radians(-135.0))  # facing the corner (-4, -4)
    estimate = (-3.0, -3.6, math.radians(-136.0))
    shift = wall_correction(scan(true), MOUNT, estimate, H)
    assert np.allclose(np.add(estimate[:2], shift), true[:2], atol=0.03)


def test_no_wall_in_range_or_only_the_box_gives_no_fix():
    assert not wall_correction(scan((0.0, 0.0, 0.3)), MOUNT, (0.1, 0.0, 0.3), H).any()
    # A box face 1 m ahead, parallel to a wall far away, is not a wall: its returns are left out.
    box = (1.0, 2.2, -0.4, 0.4)
    ranges = scan((0.0, 0.0, 0.0), box=box)
    rect = (1.6, 0.0, 0.0, 0.6, 0.4)
    assert not wall_correction(ranges, MOUNT, (0.0, 0.0, 0.0), H, box_rect=rect).any()


def test_a_heading_far_off_the_wall_is_not_trusted():
    true = (3.0, 0.5, 0.0)
    shift = wall_correction(scan(true), MOUNT, (3.1, 0.5, math.radians(15.0)), H)
    assert not shift.any()


def test_a_wall_at_the_edge_of_reach_is_seen_from_an_estimate_drifted_away_from_it():
    # The wall at x = +4 lies 1.45 m from the laser, just within its 1.5 m range; the estimate puts the robot
    # 0.4 m farther away, so the returns land 0.4 m short of the wall, still within the window: a fix.
    true = (2.45, 0.0, 0.0)
    estimate = (2.05, 0.0, 0.0)
    shift = wall_correction(scan(true), MOUNT, estimate, H)
    assert abs(estimate[0] + shift[0] - true[0]) < 0.02
    # Beyond the window's reach, nothing is taken for the wall.
    assert not wall_correction(scan(true), MOUNT, (1.8, 0.0, 0.0), H).any()
