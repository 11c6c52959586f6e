"""Calibration of the MuJoCo models against the real robots: speeds, skid turn, push forces, box pushes, slip.

The measured rows of the models' README tables and of `models.specs` come from these functions; the tests in
tests/models/ re-run them and compare. `python -m analysis.tools.model_calibration` prints the table of model
against kinematics against ARIA (`--timestep` re-runs it at another physics timestep, e.g. the MuJoCo world's
4 ms).

Every measurement compiles its own world (the arena and the placed models) through `models.compose`, so it
never depends on state left by another.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np

from models import specs as S
from models.compose import Placement, compose
from sqkf.errors import ConfigError

__all__ = [
    "PUSH_TEAMS",
    "Placement",
    "PushResult",
    "Spin",
    "World",
    "build",
    "drive",
    "effective_track_width",
    "front_x",
    "main",
    "push_box",
    "push_force",
    "spin",
    "top_speed",
]

ROBOTS = {"pioneer3dx": S.PIONEER3DX, "pioneer3at": S.PIONEER3AT}
DRIVE_WHEELS = {
    "pioneer3dx": ("left_wheel", "right_wheel"),
    "pioneer3at": ("front_left_wheel", "rear_left_wheel", "front_right_wheel", "rear_right_wheel"),
}
LEFT = {"pioneer3dx": (0,), "pioneer3at": (0, 1)}  # indices into DRIVE_WHEELS / the actuators
SETTLE_S = 2.0  # [s] to reach steady state before averaging
AVERAGE_S = 1.0  # [s] of averaging
TRACK_WHEEL_SPEEDS = (2.0, 4.0, 6.0)  # [rad/s] spins in place averaged into the effective track


def _spec(robot: str):
    try:
        return ROBOTS[robot]
    except KeyError:
        raise ConfigError(f"unknown robot {robot!r}; expected one of: {', '.join(ROBOTS)}") from None


def _check_timestep(timestep: float | None) -> None:
    if timestep is not None and not (math.isfinite(timestep) and 0.0 < timestep <= 0.01):
        raise ConfigError(f"timestep must be a finite number in (0, 0.01] s, got {timestep!r}")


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

    def wheel_speeds(self, label: str, robot: str) -> np.ndarray:
        """Joint speeds [rad/s] of a robot's drive wheels, in `DRIVE_WHEELS` order (what the encoders see)."""
        return np.array([self.data.joint(f"{label}/{w}").qvel[0] for w in DRIVE_WHEELS[robot]])

    def rim_speed(self, label: str, robot: str) -> float:
        """Mean absolute rim speed [m/s] of a robot's drive wheels (|omega| r)."""
        return float(np.mean(np.abs(self.wheel_speeds(label, robot)))) * ROBOTS[robot].wheel_radius

    def wheels_without_contact(self, label: str, robot: str) -> int:
        """How many of a robot's drive wheels touch nothing at this step."""
        wheels = {self.model.geom(f"{label}/{w}_geom").id for w in DRIVE_WHEELS[robot]}
        touching = set()
        for c in self.data.contact[: self.data.ncon]:
            touching.update({int(c.geom1), int(c.geom2)} & wheels)
        return len(wheels - touching)

    def average(self, fn: Callable[[], float | np.ndarray], seconds: float = AVERAGE_S):
        """Mean of `fn()` sampled every physics step over `seconds`."""
        n = round(seconds / self.model.opt.timestep)
        total = 0.0
        for _ in range(n):
            mujoco.mj_step(self.model, self.data)
            total = total + fn()
        return total / n


def set_wheel_friction(model: mujoco.MjModel, sliding: float) -> None:
    """Sets the sliding friction of every drive-wheel geom: the parameter that owns wheel-floor friction.

    Wheel geoms have priority 1, so their friction, not the floor's, is used at wheel-floor contacts.
    """
    for g in range(model.ngeom):
        name = model.geom(g).name
        if name.endswith("wheel_geom") and not name.endswith("caster_wheel_geom"):
            model.geom_friction[g, 0] = sliding


def build(
    placements: list[Placement],
    wheel_friction: float | None = None,
    extra: Callable[[mujoco.MjSpec], None] | None = None,
    timestep: float | None = None,
) -> World:
    """Compiles the arena with `placements` (and `extra(spec)` edits) and resets it to the placed poses.

    Args:
        placements: the models to attach.
        wheel_friction: sliding friction of every drive wheel; None keeps the models' value.
        extra: edits of the composed spec before it is compiled.
        timestep: physics timestep [s]; None keeps the models' `models.specs.PHYSICS.timestep`.

    Raises:
        ConfigError: `timestep` is not a finite number in (0, 0.01] s.
    """
    _check_timestep(timestep)
    spec = compose(placements)
    if timestep is not None:
        spec.option.timestep = timestep
    if extra is not None:
        extra(spec)
    model = spec.compile()
    if wheel_friction is not None:
        set_wheel_friction(model, wheel_friction)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    robots = tuple((p.label or f"{p.name}{i}", p.name) for i, p in enumerate(placements) if p.name in ROBOTS)
    return World(model, data, robots)


def drive(
    robot: str, left: float, right: float, wheel_friction: float | None = None, timestep: float | None = None
) -> tuple[float, float]:
    """Steady forward speed [m/s] and yaw rate [rad/s] of a robot alone under constant wheel commands [rad/s]."""
    _spec(robot)
    world = build([Placement(robot, label="robot")], wheel_friction, timestep=timestep)
    world.set_wheels("robot", robot, left, right)
    world.step_for(SETTLE_S)
    v = world.average(lambda: world.forward_speed("robot"))
    # Yaw rate over a fresh window, from the same run continued.
    w = world.average(lambda: world.yaw_rate("robot"))
    return v, w


class Spin(NamedTuple):
    """A spin in place at steady state.

    Attributes:
        yaw_rate: mean yaw rate [rad/s].
        track_commanded: (v_r - v_l) / yaw rate [m] with the commanded rim speeds (what a controller uses).
        track_encoder: the same with the wheels' measured speeds (what ARIA's DiffConvFactor relates).
        contact_free: fraction of (physics step, drive wheel) pairs with the wheel touching nothing.
    """

    yaw_rate: float
    track_commanded: float
    track_encoder: float
    contact_free: float


def spin(robot: str, wheel_speed: float, timestep: float | None = None) -> Spin:
    """Spins a robot in place with wheel commands -`wheel_speed`, +`wheel_speed` [rad/s] (left, right)."""
    s = _spec(robot)
    world = build([Placement(robot, label="robot")], timestep=timestep)
    world.set_wheels("robot", robot, -wheel_speed, wheel_speed)
    world.step_for(SETTLE_S)
    n_wheels = len(DRIVE_WHEELS[robot])
    sums = world.average(
        lambda: np.array(
            [
                world.yaw_rate("robot"),
                world.wheels_without_contact("robot", robot) / n_wheels,
                *world.wheel_speeds("robot", robot),
            ]
        ),
        2 * AVERAGE_S,
    )
    yaw, free, speeds = float(sums[0]), float(sums[1]), sums[2:]
    left = np.isin(np.arange(n_wheels), LEFT[robot])
    encoder_diff = (speeds[~left].mean() - speeds[left].mean()) * s.wheel_radius
    return Spin(yaw, 2 * wheel_speed * s.wheel_radius / yaw, float(encoder_diff / yaw), free)


def effective_track_width(
    robot: str, wheel_speeds: Sequence[float] = TRACK_WHEEL_SPEEDS, timestep: float | None = None
) -> float:
    """Effective track [m] from spins in place: commanded (v_r - v_l) / yaw rate, mean over `wheel_speeds`."""
    return float(np.mean([spin(robot, w, timestep).track_commanded for w in wheel_speeds]))


def top_speed(robot: str, timestep: float | None = None) -> float:
    """Forward speed [m/s] at the wheel speed limit (the actuators' ctrlrange)."""
    w = _spec(robot).wheel_speed_max
    return drive(robot, w, w, timestep=timestep)[0]


def _add_fixed_wall(x: float) -> Callable[[mujoco.MjSpec], None]:
    def edit(spec: mujoco.MjSpec) -> None:
        body = spec.worldbody.add_body(name="fixed_wall", pos=[x + 0.05, 0, 0.5])
        # Frictionless (priority 3, above the bumpers' 2, owns the contact): measures the push alone, without
        # the wall's friction lifting the bumper and unloading the front wheels.
        body.add_geom(
            name="fixed_wall_geom",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.05, 1.0, 0.5],
            priority=3,
            condim=1,
        )

    return edit


def front_x(robot: str) -> float:
    """x of a robot's front bumper face in its base frame [m] (`models.specs`' `front_x`)."""
    return _spec(robot).front_x


def push_force(robot: str, wheel_friction: float | None = None, timestep: float | None = None) -> float:
    """Steady force [N] a robot exerts on a fixed frictionless wall at full wheel command.

    The force is limited by the wheel torque limit or by traction, whichever is lower.
    """
    wall_x = front_x(robot) + 0.02
    world = build([Placement(robot, label="robot")], wheel_friction, extra=_add_fixed_wall(wall_x), timestep=timestep)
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


def push_box(
    team: int, speed: float = PUSH_SPEED, wheel_friction: float | None = None, timestep: float | None = None
) -> PushResult:
    """Robots of `PUSH_TEAMS[team]` drive into the box's long face at `speed` [m/s]; means of the last 2 s.

    Raises:
        ConfigError: `team` is not a key of `PUSH_TEAMS`.
    """
    if team not in PUSH_TEAMS:
        raise ConfigError(f"unknown push team {team!r}; expected one of: {', '.join(map(str, PUSH_TEAMS))}")
    box_half_y = S.BOX.size[1] / 2
    placements = [Placement("box", label="box")]
    for i, (robot, x) in enumerate(PUSH_TEAMS[team]):
        y = -box_half_y - front_x(robot) - 0.01
        placements.append(Placement(robot, x, y, math.pi / 2, label=f"r{i}"))
    world = build(placements, wheel_friction, timestep=timestep)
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


def table(timestep: float | None = None, wheel_speed: float = 4.0) -> str:
    """The calibration table (Markdown): each robot's model value against kinematics and ARIA."""
    rows = [f"| at {wheel_speed:g} rad/s | Pioneer 3-DX | Pioneer 3-AT |", "|---|---|---|"]
    cells: dict[str, list[str]] = {k: [] for k in ("straight", "spin", "track", "encoder", "free", "top", "push")}
    pushes = {"pioneer3dx": S.PUSH.push_force_3dx, "pioneer3at": S.PUSH.push_force_3at}
    for robot, s in ROBOTS.items():
        kinematic_v = wheel_speed * s.wheel_radius
        v, _ = drive(robot, wheel_speed, wheel_speed, timestep=timestep)
        cells["straight"].append(f"{v:.4f} m/s (kinematic {kinematic_v:.4f}, {100 * (v / kinematic_v - 1):+.1f}%)")
        turn = spin(robot, wheel_speed, timestep)
        kinematic_w = 2 * wheel_speed * s.wheel_radius / (2 * s.wheel_y)
        aria_w = 2 * wheel_speed * s.wheel_radius / s.aria_track_width
        cells["spin"].append(f"{turn.yaw_rate:.3f} rad/s (kinematic {kinematic_w:.3f}, ARIA {aria_w:.3f})")
        track = effective_track_width(robot, timestep=timestep)
        cells["track"].append(
            f"{track:.3f} m (ARIA {s.aria_track_width:.3f}, {100 * (track / s.aria_track_width - 1):+.1f}%; "
            f"geometric {2 * s.wheel_y:.3f})"
        )
        cells["encoder"].append(f"{turn.track_encoder:.3f} m")
        cells["free"].append(f"{100 * turn.contact_free:.0f}%")
        top = top_speed(robot, timestep)
        cells["top"].append(f"{top:.3f} m/s (published {s.top_speed})")
        force = push_force(robot, timestep=timestep)
        cells["push"].append(f"{force:.1f} N (recorded {pushes[robot]})")
    labels = {
        "straight": "straight line",
        "spin": "spin in place",
        "track": f"effective track, commanded, mean of {', '.join(f'{w:g}' for w in TRACK_WHEEL_SPEEDS)} rad/s",
        "encoder": "effective track from the encoders' wheel speeds",
        "free": "drive-wheel steps without contact during the spin",
        "top": "top speed",
        "push": "push force against a fixed wall",
    }
    rows += [f"| {labels[k]} | {a} | {b} |" for k, (a, b) in cells.items()]
    return "\n".join(rows)


def box_lines(timestep: float | None = None) -> list[str]:
    """The box pushes (1, 2, 3 robots) and the slip of two 3-DX under lower wheel friction, one line each."""
    lines = [f"box: {S.BOX.mass:g} kg, friction {S.BOX.friction[0]:g}, sliding force {S.BOX.sliding_force:.1f} N"]
    for team, robots in PUSH_TEAMS.items():
        res = push_box(team, timestep=timestep)
        names = ", ".join(r for r, _ in robots)
        lines.append(
            f"{team} robot(s) ({names}) at {PUSH_SPEED} m/s: box {res.box_speed:.3f} m/s, "
            f"slip ratio {res.slip_ratio:.3f}"
        )
    for mu in (1.0, 0.6, 0.4, 0.3):
        res = push_box(2, wheel_friction=mu, timestep=timestep)
        lines.append(
            f"two 3-DX, wheel friction {mu}: box {res.box_speed:.3f} m/s, rim {res.rim_speed:.3f} m/s, "
            f"body {res.body_speed:.3f} m/s, slip ratio {res.slip_ratio:.3f}"
        )
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--timestep", type=float, default=None, help="physics timestep [s] (default: the models' own)"
    )
    args = parser.parse_args(argv)
    try:
        _check_timestep(args.timestep)
    except ConfigError as err:
        parser.error(str(err))
    dt = args.timestep if args.timestep is not None else S.PHYSICS.timestep
    print(f"physics timestep {dt:g} s, nominal friction\n")
    print(table(args.timestep))
    print()
    print("\n".join(box_lines(args.timestep)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
