"""Pushing: maximum push forces, box speeds with one, two and three robots, and slip under low friction.

Run with `-s` to see the measured values.
"""

from __future__ import annotations

import pytest

from analysis.tools import model_calibration as C
from models import specs as S


@pytest.mark.parametrize(
    "robot,documented", [("pioneer3dx", S.PUSH.push_force_3dx), ("pioneer3at", S.PUSH.push_force_3at)]
)
def test_push_force_matches_documented(robot, documented):
    force = C.push_force(robot)
    print(
        f"\n{robot} push force against a fixed wall: {force:.2f} N (documented {documented} N; "
        f"box sliding force {S.BOX.sliding_force:.1f} N)"
    )
    assert force == pytest.approx(documented, rel=0.05)


@pytest.mark.parametrize("timestep", [None, 0.004])
def test_one_pioneer3dx_cannot_slide_the_box(timestep):
    assert S.PUSH.push_force_3dx < S.BOX.sliding_force < 2 * S.PUSH.push_force_3dx
    result = C.push_box(1, timestep=timestep)
    print(f"\none 3-DX, timestep {timestep}: box {result.box_speed:.4f} m/s")
    assert result.box_speed < 0.02


@pytest.mark.parametrize("timestep", [None, 0.004])
@pytest.mark.parametrize("team,documented", [(2, S.PUSH.box_speed_2), (3, S.PUSH.box_speed_3)])
def test_two_or_three_robots_push_the_box(team, documented, timestep):
    result = C.push_box(team, timestep=timestep)
    print(
        f"\nteam of {team}, timestep {timestep}: box {result.box_speed:.4f} m/s (documented {documented}, commanded "
        f"{C.PUSH_SPEED}), slip ratio {result.slip_ratio:.3f}"
    )
    assert result.box_speed > 0.6 * C.PUSH_SPEED
    assert result.box_speed == pytest.approx(documented, rel=0.05)


def test_lower_wheel_friction_raises_slip_in_a_hard_push():
    ratios = {}
    for mu, documented in S.PUSH.slip_ratios:
        result = C.push_box(2, wheel_friction=mu)
        ratios[mu] = result.slip_ratio
        print(
            f"\nwheel friction {mu}: rim {result.rim_speed:.4f} m/s, body {result.body_speed:.4f} m/s, "
            f"slip ratio {result.slip_ratio:.3f} (documented {documented}), box {result.box_speed:.4f} m/s"
        )
        assert result.slip_ratio == pytest.approx(documented, rel=0.15)  # slip near the traction limit is sensitive
    stalled = C.push_box(2, wheel_friction=S.PUSH.stall_friction)
    print(
        f"\nwheel friction {S.PUSH.stall_friction}: box {stalled.box_speed:.4f} m/s, slip ratio "
        f"{stalled.slip_ratio:.1f}"
    )
    mus = sorted(ratios, reverse=True)
    assert all(ratios[a] < ratios[b] for a, b in zip(mus, mus[1:]))
    assert stalled.box_speed < 0.05
    assert stalled.slip_ratio > 5 * ratios[mus[-1]]


def test_floor_friction_does_not_override_wheel_friction():
    """Priority 1 on the wheels: raising the floor friction leaves the wheel-floor contact friction alone."""
    world = C.build([C.Placement("pioneer3dx", label="robot")], wheel_friction=0.4)
    world.model.geom_friction[world.model.geom("floor").id, 0] = 2.0
    world.step_for(0.2)
    wheel = world.model.geom("robot/left_wheel_geom").id
    frictions = [
        world.data.contact[i].friction[0]
        for i in range(world.data.ncon)
        if wheel in (world.data.contact[i].geom1, world.data.contact[i].geom2)
    ]
    assert frictions and all(f == pytest.approx(0.4) for f in frictions)
