"""The box's floor friction is isotropic (elliptic cone), and the bumpers own their contact friction."""

import math

import mujoco
import numpy as np
import pytest

from analysis.tools import model_calibration as C
from models import specs as S


def _box_speed_under_push(fraction: float, angle: float, cone: str | None = None, seconds: float = 2.0) -> float:
    """Speed [m/s] of the box alone after `seconds` of a horizontal push of `fraction` x its sliding force at
    `angle` [rad] to its x axis (and so to the box-floor contact frame's axes)."""

    def edit(spec: mujoco.MjSpec) -> None:
        if cone is not None:
            spec.option.cone = {"pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL,
                                "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC}[cone]

    world = C.build([C.Placement("box", label="box")], extra=edit)
    box = world.model.body("box/box").id
    force = fraction * S.BOX.sliding_force
    world.data.xfrc_applied[box, :2] = force * math.cos(angle), force * math.sin(angle)
    world.step_for(seconds)
    vel = np.zeros(6)
    mujoco.mj_objectVelocity(world.model, world.data, mujoco.mjtObj.mjOBJ_BODY, box, vel, 0)
    return float(np.hypot(vel[3], vel[4]))


def test_the_models_use_the_elliptic_cone():
    assert S.PHYSICS.cone == "elliptic"
    world = C.build([C.Placement("box", label="box")])
    assert world.model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC


@pytest.mark.parametrize("angle_deg", [0.0, 30.0, 45.0, 90.0])
def test_box_friction_holds_below_and_slides_above_the_sliding_force_in_every_direction(angle_deg):
    angle = math.radians(angle_deg)
    held, slid = _box_speed_under_push(0.9, angle), _box_speed_under_push(1.1, angle)
    print(f"\npush at {angle_deg:g} deg: 0.9 x sliding force -> {held:.4f} m/s, 1.1 x -> {slid:.4f} m/s")
    assert held < 0.005
    assert slid > 0.5


def test_a_pyramidal_cone_would_let_a_45_degree_push_slide_the_box():
    # mu N / sqrt(2) = 0.71 x the sliding force holds the box at 45 deg to the axes of a pyramidal cone.
    assert _box_speed_under_push(0.9, 0.0, cone="pyramidal") < 0.005
    assert _box_speed_under_push(0.9, math.pi / 4, cone="pyramidal") > 0.5


@pytest.mark.parametrize("robot", sorted(C.ROBOTS))
def test_bumper_box_contacts_use_the_bumper_friction(robot):
    """Priority 2 on the bumpers: the box's own friction (priority 1, 0.4) does not apply at the pushing contact."""
    s = C.ROBOTS[robot]
    y = -S.BOX.size[1] / 2 - s.front_x - 0.005
    world = C.build([C.Placement("box", label="box"), C.Placement(robot, 0.0, y, math.pi / 2, label="r")])
    w = 0.3 / s.wheel_radius
    world.set_wheels("r", robot, w, w)
    world.step_for(0.5)
    bumper, box = world.model.geom("r/bumper").id, world.model.geom("box/box_geom").id
    frictions = [
        world.data.contact[i].friction[0]
        for i in range(world.data.ncon)
        if {int(world.data.contact[i].geom1), int(world.data.contact[i].geom2)} == {bumper, box}
    ]
    assert frictions and all(f == pytest.approx(s.bumper_friction[0]) for f in frictions)
    assert s.bumper_friction[0] < S.BOX.friction[0]
