"""Drive calibration at nominal friction: straight-line speed, yaw rate, top speed, effective track width.

Run with `-s` to see the measured values.
"""

from __future__ import annotations

import pytest

from models import calibrate as C
from models import specs as S

ROBOTS = {"pioneer3dx": S.PIONEER3DX, "pioneer3at": S.PIONEER3AT}


@pytest.mark.parametrize("robot", sorted(ROBOTS))
@pytest.mark.parametrize("wheel_speed", [2.0, 5.0])
def test_straight_speed_within_3_percent_of_kinematic(robot, wheel_speed):
    kinematic = wheel_speed * ROBOTS[robot].wheel_radius
    v, yaw = C.drive(robot, wheel_speed, wheel_speed)
    print(
        f"\n{robot} straight at {wheel_speed} rad/s: {v:.4f} m/s, kinematic {kinematic:.4f} m/s "
        f"({100 * (v / kinematic - 1):+.2f}%), yaw {yaw:+.2e} rad/s"
    )
    assert v == pytest.approx(kinematic, rel=0.03)
    assert abs(yaw) < 1e-3


@pytest.mark.parametrize("wheel_speed", [2.0, 6.0])
def test_pioneer3dx_spin_within_10_percent_of_kinematic(wheel_speed):
    s = S.PIONEER3DX
    kinematic = 2 * wheel_speed * s.wheel_radius / (2 * s.wheel_y)
    _, yaw = C.drive("pioneer3dx", -wheel_speed, wheel_speed)
    print(
        f"\npioneer3dx spin at {wheel_speed} rad/s: {yaw:.4f} rad/s, kinematic {kinematic:.4f} rad/s "
        f"({100 * (yaw / kinematic - 1):+.2f}%)"
    )
    assert yaw == pytest.approx(kinematic, rel=0.10)


@pytest.mark.parametrize("left,right", [(-2.0, 2.0), (-4.0, 4.0), (-6.0, 6.0), (2.0, 4.0), (3.0, 6.0), (6.0, 3.0)])
def test_pioneer3at_yaw_rate_matches_effective_track(left, right):
    s = S.PIONEER3AT
    r = s.wheel_radius
    predicted = (right - left) * r / s.effective_track_width
    v, yaw = C.drive("pioneer3at", left, right)
    kinematic = (right - left) * r / (2 * s.wheel_y)
    print(
        f"\npioneer3at wheels ({left}, {right}) rad/s: yaw {yaw:.4f} rad/s, predicted with track_eff "
        f"{s.effective_track_width} m: {predicted:.4f} ({100 * (yaw / predicted - 1):+.1f}%), kinematic "
        f"{kinematic:.4f} (ratio {yaw / kinematic:.3f}); v {v:.4f} m/s vs {(left + right) * r / 2:.4f}"
    )
    assert yaw == pytest.approx(predicted, rel=0.10)


def test_pioneer3at_documented_track_is_the_measured_one():
    measured = C.effective_track_width("pioneer3at")
    print(
        f"\npioneer3at effective track width: measured {measured:.4f} m, documented "
        f"{S.PIONEER3AT.effective_track_width} m, geometric {2 * S.PIONEER3AT.wheel_y} m"
    )
    assert measured == pytest.approx(S.PIONEER3AT.effective_track_width, rel=0.03)


@pytest.mark.parametrize("robot", sorted(ROBOTS))
def test_top_speed_within_10_percent_of_published(robot):
    v = C.top_speed(robot)
    print(f"\n{robot} top speed {v:.4f} m/s, published {ROBOTS[robot].top_speed} m/s")
    assert v == pytest.approx(ROBOTS[robot].top_speed, rel=0.10)


@pytest.mark.parametrize("robot", sorted(ROBOTS))
def test_recorded_calibration_values_are_current(robot):
    """The measured rows of the README tables (from models.specs) match a fresh measurement."""
    s = ROBOTS[robot]
    straight = C.drive(robot, 5.0, 5.0)[0] / (5.0 * s.wheel_radius)
    _, yaw = C.drive(robot, -4.0, 4.0)
    spin = yaw / (2 * 4.0 * s.wheel_radius / (2 * s.wheel_y))
    print(
        f"\n{robot}: straight ratio {straight:.4f} (recorded {s.measured_straight_ratio}), spin ratio "
        f"{spin:.4f} (recorded {s.measured_spin_ratio}), top speed recorded {s.measured_top_speed} m/s"
    )
    assert straight == pytest.approx(s.measured_straight_ratio, abs=0.005)
    assert spin == pytest.approx(s.measured_spin_ratio, abs=0.01)
    assert C.top_speed(robot) == pytest.approx(s.measured_top_speed, abs=0.005)
