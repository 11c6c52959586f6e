"""Measurements that calibrate the models: speeds, yaw rates, push forces, box speeds, slip.

The measured rows of the README tables and `models.specs` come from these functions, and the tests in
tests/models/ re-run them and compare. `python -m models.calibrate` prints every measurement.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from models import specs as S
from models.compose import Placement, compose

__all__ = ["Placement", "World", "build", "drive", "push_box", "push_force", "top_speed"]

ROBOTS = {"pioneer3dx": S.PIONEER3DX, "pioneer3at": S.PIONEER3AT}
DRIVE_WHEELS = {
    "pioneer3dx": ("left_wheel", "right_wheel"),
    "pioneer3at": ("front_left_wheel", "rear_left_wheel", "front_right_wheel", "rear_right_wheel"),
}
LEFT = {"pioneer3dx": (0,), "pioneer3at": (0, 1)}  # indices into DRIVE_WHEELS / the actuators
SETTLE_S = 2.0  # [s] to reach steady state before averaging
AVERAGE_S = 1.0  # [s] of averaging


@dataclass(frozen=True)
class World:
    """A compiled world and its data, with the labels of the attached robots."""

    model: mujoco.MjModel
    data: mujoco.MjData
    robots: tuple[tuple[str, str], ...]  # (label, robot name)

    def step_for(self, seconds: float) -> None:
        mujoco.mj_step(self.model, self.data, nstep=round(seconds / self.model.opt.timestep))

    def set_wheels(self, label: str, robot: str, left: float, right: float) -> None:
        """Sets the left and right wheel commands [rad/s] of one robot."""
        for i, wheel in enumerate(DRIVE_WHEELS[robot]):
            self.data.actuator(f"{label}/{wheel}").ctrl[0] = left if i in LEFT[robot] else right

    def forward_speed(self, label: str) -> float:
        """Speed [m/s] of a robot's base along its own x axis."""
        body = self.data.body(f"{label}/base")
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_BODY, body.id, vel, 1)
        return float(vel[3])

    def yaw_rate(self, label: str) -> float:
        """Yaw rate [rad/s] of a robot's base about world z."""
        body = self.data.body(f"{label}/base")
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_BODY, body.id, vel, 0)
        return float(vel[2])

    def rim_speed(self, label: str, robot: str) -> float:
        """Mean absolute rim speed [m/s] of a robot's drive wheels (|omega| r)."""
        r = ROBOTS[robot].wheel_radius
        return float(np.mean([abs(self.data.joint(f"{label}/{w}").qvel[0]) * r for w in DRIVE_WHEELS[robot]]))

    def average(self, fn, seconds: float = AVERAGE_S) -> float:
        """Mean of `fn()` sampled every physics step over `seconds`."""
        n = round(seconds / self.model.opt.timestep)
        total = 0.0
        for _ in range(n):
            mujoco.mj_step(self.model, self.data)
            total += fn()
        return total / n


def set_wheel_friction(model: mujoco.MjModel, sliding: float) -> None:
    """Sets the sliding friction of every drive-wheel geom: the parameter that owns wheel-floor friction.

    Wheel geoms have priority 1, so their friction, not the floor's, is used at wheel-floor contacts.
    """
    for g in range(model.ngeom):
        name = model.geom(g).name
        if name.endswith("wheel_geom") and not name.endswith("caster_wheel_geom"):
            model.geom_friction[g, 0] = sliding


def build(placements: list[Placement], wheel_friction: float | None = None, extra=None) -> World:
    """Compiles the arena with `placements` (and `extra(spec)` edits) and resets it to the placed poses."""
    spec = compose(placements)
    if extra is not None:
        extra(spec)
    model = spec.compile()
    if wheel_friction is not None:
        set_wheel_friction(model, wheel_friction)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    robots = tuple((p.label or f"{p.name}{i}", p.name) for i, p in enumerate(placements) if p.name in ROBOTS)
    return World(model, data, robots)


def drive(robot: str, left: float, right: float, wheel_friction: float | None = None) -> tuple[float, float]:
    """Steady forward speed [m/s] and yaw rate [rad/s] of a robot alone under constant wheel commands."""
    world = build([Placement(robot, label="robot")], wheel_friction)
    world.set_wheels("robot", robot, left, right)
    world.step_for(SETTLE_S)
    v = world.average(lambda: world.forward_speed("robot"))
    # Yaw rate over a fresh window, from the same run continued.
    w = world.average(lambda: world.yaw_rate("robot"))
    return v, w


def top_speed(robot: str) -> float:
    """Forward speed [m/s] at the wheel speed limit (the actuators' ctrlrange)."""
    w = ROBOTS[robot].wheel_speed_max
    return drive(robot, w, w)[0]


def effective_track_width(robot: str, wheel_speeds: tuple[float, ...] = (2.0, 4.0, 6.0)) -> float:
    """Effective track [m] from spins in place: (v_r - v_l) / yaw rate, mean over `wheel_speeds` [rad/s]."""
    r = ROBOTS[robot].wheel_radius
    tracks = []
    for w in wheel_speeds:
        _, yaw = drive(robot, -w, w)
        tracks.append(2 * w * r / yaw)
    return float(np.mean(tracks))


def _add_fixed_wall(x: float):
    def edit(spec: mujoco.MjSpec) -> None:
        body = spec.worldbody.add_body(name="fixed_wall", pos=[x + 0.05, 0, 0.5])
        # Frictionless (priority 2 owns the contact): measures the push alone, without the wall's friction
        # lifting the bumper and unloading the front wheels.
        body.add_geom(
            name="fixed_wall_geom",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.05, 1.0, 0.5],
            priority=2,
            condim=1,
        )

    return edit


def front_x(robot: str) -> float:
    """x of a robot's front bumper face in its base frame [m]."""
    s = ROBOTS[robot]
    return s.body_offset_x + s.length / 2 if robot == "pioneer3dx" else s.length / 2


def push_force(robot: str, wheel_friction: float | None = None) -> float:
    """Steady force [N] a robot exerts on a fixed frictionless wall at full wheel command.

    The force is limited by the wheel torque limit or by traction, whichever is lower.
    """
    wall_x = front_x(robot) + 0.02
    world = build([Placement(robot, label="robot")], wheel_friction, extra=_add_fixed_wall(wall_x))
    w = ROBOTS[robot].wheel_speed_max
    world.set_wheels("robot", robot, w, w)
    world.step_for(SETTLE_S)
    wall = world.model.body("fixed_wall").id

    def wall_force() -> float:
        total = 0.0
        force = np.zeros(6)
        for i in range(world.data.ncon):
            c = world.data.contact[i]
            bodies = (world.model.geom_bodyid[c.geom1], world.model.geom_bodyid[c.geom2])
            if wall in bodies:
                mujoco.mj_contactForce(world.model, world.data, i, force)
                total += force[0]
        return total

    return world.average(wall_force)


@dataclass(frozen=True)
class PushResult:
    """Outcome of a box push: box speed, and the robots' rim and body speeds for the slip ratio."""

    box_speed: float  # [m/s] along the push direction (+y)
    rim_speed: float  # [m/s] mean over robots of the mean drive-wheel rim speed
    body_speed: float  # [m/s] mean over robots of the forward speed

    @property
    def slip_ratio(self) -> float:
        """Wheel rim speed over body speed (1 = no slip; inf when the robots stall with spinning wheels)."""
        return self.rim_speed / self.body_speed if self.body_speed > 1e-3 else math.inf


# Robots on the box's -y long face (x is the box's long axis), facing +y. Offsets keep a 1 cm gap between
# the 3-AT (0.497 m wide) and the 3-DX beside it.
PUSH_TEAMS = {
    1: (("pioneer3dx", 0.0),),
    2: (("pioneer3dx", -0.3), ("pioneer3dx", 0.3)),
    3: (("pioneer3dx", -0.45), ("pioneer3at", 0.0), ("pioneer3dx", 0.45)),
}
PUSH_SPEED = 0.5  # [m/s] commanded to every robot: below the 3-AT's 0.7 m/s top speed
PUSH_TIME_S = 6.0


def push_box(team: int, speed: float = PUSH_SPEED, wheel_friction: float | None = None) -> PushResult:
    """Robots of `PUSH_TEAMS[team]` drive into the box's long face at `speed` [m/s]; means of the last 2 s."""
    box_half_y = S.BOX.size[1] / 2
    placements = [Placement("box", label="box")]
    for i, (robot, x) in enumerate(PUSH_TEAMS[team]):
        y = -box_half_y - front_x(robot) - 0.01
        placements.append(Placement(robot, x, y, math.pi / 2, label=f"r{i}"))
    world = build(placements, wheel_friction)
    for label, robot in world.robots:
        w = speed / ROBOTS[robot].wheel_radius
        world.set_wheels(label, robot, w, w)
    world.step_for(PUSH_TIME_S - 2.0)
    box = world.model.body("box/box").id
    vel = np.zeros(6)

    def box_speed() -> float:
        mujoco.mj_objectVelocity(world.model, world.data, mujoco.mjtObj.mjOBJ_BODY, box, vel, 0)
        return float(vel[4])

    n = round(2.0 / world.model.opt.timestep)
    box_v = rim = body = 0.0
    for _ in range(n):
        mujoco.mj_step(world.model, world.data)
        box_v += box_speed()
        rim += np.mean([world.rim_speed(label, robot) for label, robot in world.robots])
        body += np.mean([world.forward_speed(label) for label, _ in world.robots])
    return PushResult(box_v / n, rim / n, body / n)


def main() -> None:
    for robot, s in ROBOTS.items():
        w = 4.0
        v, _ = drive(robot, w, w)
        print(f"{robot}: straight at {w} rad/s: {v:.4f} m/s (kinematic {w * s.wheel_radius:.4f})")
        _, yaw = drive(robot, -w, w)
        kinematic = 2 * w * s.wheel_radius / (2 * s.wheel_y)
        print(f"{robot}: spin at {w} rad/s: {yaw:.4f} rad/s (kinematic {kinematic:.4f})")
        print(f"{robot}: top speed {top_speed(robot):.4f} m/s (published {s.top_speed})")
        print(f"{robot}: push force {push_force(robot):.2f} N")
    print(f"pioneer3at: effective track width {effective_track_width('pioneer3at'):.4f} m")
    print(f"box sliding force {S.BOX.sliding_force:.2f} N")
    for team in PUSH_TEAMS:
        res = push_box(team)
        print(f"team {team}: box {res.box_speed:.4f} m/s, slip ratio {res.slip_ratio:.3f}")
    for mu in (1.0, 0.6, 0.4, 0.3):
        res = push_box(2, wheel_friction=mu)
        print(
            f"team 2, wheel friction {mu}: box {res.box_speed:.4f} m/s, rim {res.rim_speed:.4f}, "
            f"body {res.body_speed:.4f}, slip ratio {res.slip_ratio:.3f}"
        )


if __name__ == "__main__":
    main()
