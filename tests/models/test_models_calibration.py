"""Drive calibration at nominal friction: straight-line speed, skid turn against ARIA, top speed.

Run with `-s` to see the measured values.
"""

from __future__ import annotations

import pytest

from analysis.tools import model_calibration as C
from models import specs as S
from sqkf.errors import ConfigError

ROBOTS = {"pioneer3dx": S.PIONEER3DX, "pioneer3at": S.PIONEER3AT}
TIMESTEPS = (0.002, 0.004)  # [s] the models' own and the MuJoCo world's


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


@pytest.mark.parametrize("robot", sorted(ROBOTS))
@pytest.mark.parametrize("timestep", TIMESTEPS)
def test_effective_track_within_15_percent_of_aria(robot, timestep):
    """ARIA's DiffConvFactor: 2 / 0.0056 = 0.357 m (3-DX), 2 / 0.0034 = 0.588 m (3-AT)."""
    s = ROBOTS[robot]
    track = C.effective_track_width(robot, timestep=timestep)
    print(
        f"\n{robot} at {timestep * 1e3:g} ms: effective track {track:.4f} m, ARIA {s.aria_track_width:.4f} m "
        f"({100 * (track / s.aria_track_width - 1):+.1f}%), geometric {2 * s.wheel_y:.3f} m"
    )
    assert track == pytest.approx(s.aria_track_width, rel=0.15)


@pytest.mark.parametrize("timestep", TIMESTEPS)
@pytest.mark.parametrize("wheel_speed", [2.0, 6.0])
def test_pioneer3at_skid_turn_reaches_coulomb_theory(timestep, wheel_speed):
    """With the encoders' wheel speeds the turn follows B + L^2 / B (0.574 m), and no wheel leaves the floor."""
    s = S.PIONEER3AT
    turn = C.spin("pioneer3at", wheel_speed, timestep)
    print(
        f"\npioneer3at spin at {wheel_speed} rad/s, {timestep * 1e3:g} ms: track from encoders "
        f"{turn.track_encoder:.4f} m, Coulomb {s.coulomb_track_width:.4f} m, commanded {turn.track_commanded:.4f} m, "
        f"steps without contact {100 * turn.contact_free:.1f}%"
    )
    assert turn.track_encoder == pytest.approx(s.coulomb_track_width, rel=0.03)
    assert turn.contact_free == 0.0


@pytest.mark.parametrize("robot", sorted(ROBOTS))
def test_spin_does_not_depend_on_the_timestep(robot):
    yaw = {dt: C.spin(robot, 4.0, dt).yaw_rate for dt in (0.001, 0.002, 0.004)}
    print(f"\n{robot} spin at 4 rad/s: yaw rate {', '.join(f'{dt * 1e3:g} ms {w:.4f}' for dt, w in yaw.items())} rad/s")
    assert max(yaw.values()) == pytest.approx(min(yaw.values()), rel=0.02)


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
    assert v == pytest.approx((left + right) * r / 2, abs=0.01)


def test_pioneer3at_documented_track_is_the_measured_one():
    measured = C.effective_track_width("pioneer3at")
    print(
        f"\npioneer3at effective track width: measured {measured:.4f} m, documented "
        f"{S.PIONEER3AT.effective_track_width} m, geometric {2 * S.PIONEER3AT.wheel_y} m"
    )
    assert measured == pytest.approx(S.PIONEER3AT.effective_track_width, rel=0.03)


@pytest.mark.parametrize("robot", sorted(ROBOTS))
def test_top_speed_within_3_percent_of_published(robot):
    v = C.top_speed(robot)
    print(f"\n{robot} top speed {v:.4f} m/s, published {ROBOTS[robot].top_speed} m/s")
    assert v == pytest.approx(ROBOTS[robot].top_speed, rel=0.03)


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


def test_calibration_rejects_bad_input():
    with pytest.raises(ConfigError, match=r"^unknown robot 'pioneer2'; expected one of: pioneer3dx, pioneer3at$"):
        C.spin("pioneer2", 4.0)
    with pytest.raises(ConfigError, match=r"^timestep must be a finite number in \(0, 0.01\] s, got inf$"):
        C.drive("pioneer3dx", 1.0, 1.0, timestep=float("inf"))
    with pytest.raises(ConfigError, match=r"^unknown push team 4; expected one of: 1, 2, 3$"):
        C.push_box(4)


def test_cli_prints_the_table_and_rejects_a_bad_timestep(capsys):
    assert C.main(["--timestep", "0.004"]) == 0
    out = capsys.readouterr().out
    print(out)
    assert "physics timestep 0.004 s" in out
    for text in ("| effective track, commanded", "ARIA 0.357", "ARIA 0.588", "| push force", "3 robot(s)"):
        assert text in out
    with pytest.raises(SystemExit) as err:
        C.main(["--timestep", "0"])
    assert err.value.code == 2
    assert "timestep must be a finite number in (0, 0.01] s, got 0.0" in capsys.readouterr().err
