"""Do the planar and the MuJoCo world agree on which robots move the box, and where to?

``python -m analysis.tools.world_agreement`` pushes the box from the same pushing locations in both worlds,
for every subset of the robots (each alone, each pair, all three), and prints one row per case: whether the
box moved in each world, the direction of its displacement in the box frame, and the ratio of the
displacements (MuJoCo / planar).

- **Planar**: one decision step of :class:`~tasks.planar.world.PlanarWorld` with the default
  :class:`~tasks.planar.config.PlanarConfig`, the box at the arena centre, no obstacles.
- **MuJoCo**: ``tasks.mujoco.make_env(preset="perfect", seed=0)`` with nominal physics (no randomization).
  The box is placed at the arena centre, each participating robot at
  ``task.pushing_pose(box, robot, location)`` with its bumper ``STANDOFF`` (5 mm) from the face, and every
  other robot parked in a corner, no obstacles. The participants drive straight at the face with the same
  wheel speed on both wheels, ``speed`` [m/s] over their wheel radius: first for ``settle`` seconds, which
  lets the start pass, then for the planar step's duration, over which the box's motion is measured. The
  planar world is quasi-static, so it is compared with the steady push of robots that all touch the box,
  not with the impact of a robot arriving.

"Moved" uses the round rules' stall thresholds: the box centre moved at least ``task.stall_distance`` or the
box turned at least ``task.stall_rotation``. The worlds agree on a case when both moved or both did not, and
when both moved, their directions lie within ``DIRECTION_TOLERANCE`` of each other (translations) or their
turns have the same sign (a turn with little translation has no meaningful direction).

**Borderline cases.** The table also prints the planar load L, the pushes' wrench relative to the box's
friction limit surface (L > 1 slides). Where L lies within ``BORDERLINE`` of 1, the pushes are within
10 % of what friction holds, finer than the models' measurements (the push forces are measured to a few
percent) and than the planar world's ellipsoidal limit surface. Such a case is printed and counted, but its
moved? verdict is not required to agree. Two cases sit there: two 3-DX at locations (0, 2) (L = 1.01) and
the 3-AT against a 3-DX at (0, 3) (L = 0.98). Both agree since the models use MuJoCo's elliptic friction
cone (``models.specs.PHYSICS.cone``): the pyramidal cone holds only μN/√2 against a push at 45° to the
contact frame's axes, and under it the two 3-DX at (0, 2) slid the box.

**The pushing contact.** The planar world's pushers push along the face normal only. The MuJoCo robots'
bumpers have friction with the box face (``models.specs.BUMPER_FRICTION``), which resists the face sliding
past a robot that does not turn with the box. It decides two cases: at bumper friction 0.1 the two 3-DX at
(0, 2) slide the box, at 0.3 and above the 3-AT no longer turns the box against a 3-DX at (2, 5) (L = 1.38).
"""

from __future__ import annotations

import argparse
import math
import sys
from itertools import combinations
from typing import NamedTuple

import numpy as np

from tasks.box_task import BoxPushingTask
from tasks.layout import Layout
from tasks.planar import PlanarConfig, PlanarWorld

#: Largest difference of the displacement directions of the two worlds that still agrees [deg].
DIRECTION_TOLERANCE = 30.0

#: A planar load L with |L − 1| below this is borderline (see the module docstring).
BORDERLINE = 0.1

#: Gap between each participant's bumper and the box face at the start [m]: every participant touches the
#: box within a few control steps, before the others have pushed it away (at the task's 0.05 m standoff a
#: 3-AT reached the box 0.8 s before a 3-DX on the opposite face and pushed it 0.2 m towards it; a 3-DX on
#: a long face never caught up with a box that the others pushed along that face).
STANDOFF = 0.005

#: Location sets per subset size: pushing locations in robot order (see :mod:`tasks.box_task`).
LOCATION_SETS: dict[int, tuple[tuple[int, ...], ...]] = {
    1: ((0,), (2,), (3,)),
    2: ((1, 2), (0, 3), (0, 2), (2, 5)),
    3: ((0, 1, 2), (1, 2, 3), (0, 4, 5)),
}

_BOX = (0.0, 0.0, 0.0)
_GOAL = (3.0, 3.0)


class Push(NamedTuple):
    """The box's motion over one push, box frame of its start pose.

    Attributes:
        dx: Displacement along the box's x axis [m].
        dy: Displacement along the box's y axis [m].
        dyaw: Turn [rad].
    """

    dx: float
    dy: float
    dyaw: float

    @property
    def distance(self) -> float:
        """Displacement of the box centre [m]."""
        return math.hypot(self.dx, self.dy)

    @property
    def direction(self) -> float:
        """Direction of the displacement in the box frame [deg], counter-clockwise from +x."""
        return math.degrees(math.atan2(self.dy, self.dx))

    def moved(self, task: BoxPushingTask) -> bool:
        """Whether the push moved or turned the box by at least the stall thresholds."""
        return self.distance >= task.stall_distance or abs(self.dyaw) >= task.stall_rotation


class Case(NamedTuple):
    """One row of the table: a subset of robots at given locations, pushed in both worlds."""

    robots: tuple[int, ...]
    locations: tuple[int, ...]
    planar: Push
    mujoco: Push
    load: float

    @property
    def borderline(self) -> bool:
        """Whether the planar load lies within BORDERLINE of the friction limit."""
        return abs(self.load - 1.0) < BORDERLINE

    def agrees(self, task: BoxPushingTask) -> bool:
        """Same moved? verdict and, when both moved, the same direction (or turn sign)."""
        moved_p, moved_m = self.planar.moved(task), self.mujoco.moved(task)
        if moved_p != moved_m:
            return False
        if not moved_p:
            return True
        if self.planar.distance >= task.stall_distance and self.mujoco.distance >= task.stall_distance:
            gap = abs(math.remainder(self.planar.direction - self.mujoco.direction, 360.0))
            return gap <= DIRECTION_TOLERANCE
        return math.copysign(1.0, self.planar.dyaw) == math.copysign(1.0, self.mujoco.dyaw)

    @property
    def ratio(self) -> float:
        """Box displacement MuJoCo / planar (NaN when the planar box stayed still)."""
        return self.mujoco.distance / self.planar.distance if self.planar.distance > 0 else math.nan


def subsets(n_robots: int) -> list[tuple[int, ...]]:
    """Every non-empty subset of the robots of size 1, 2 and 3, in order."""
    return [s for k in (1, 2, 3) if k <= n_robots for s in combinations(range(n_robots), k)]


def planar_push(task: BoxPushingTask, config: PlanarConfig, robots: tuple[int, ...],
                locations: tuple[int, ...]) -> Push:
    """One planar decision step of `robots` pushing at `locations`, the box at the arena centre."""
    kinds = tuple(task.robot_kinds[i] for i in robots)
    sub = BoxPushingTask(**{**_task_fields(task), "robot_kinds": kinds, "obstacle_count_range": (0, 0)})
    world = PlanarWorld(sub, config)
    world.reset_to(Layout(_BOX, _GOAL, ()), np.random.default_rng(0))
    x, y, yaw = (float(v) for v in world.step(locations).info["box_pose"])
    return Push(x, y, yaw)  # the box starts at the origin with yaw 0: world frame = box frame


def planar_load(task: BoxPushingTask, config: PlanarConfig, robots: tuple[int, ...],
                locations: tuple[int, ...]) -> float:
    """L, the pushes' load relative to the planar box's friction limit surface (L > 1 slides)."""
    from tasks.planar import physics

    fx = fy = tau = 0.0
    for robot, location in zip(robots, locations):
        force, loc = config.push_force(task.robot_kinds[robot]), task.pushing_locations[location]
        fx, fy, tau = fx + force * loc.normal[0], fy + force * loc.normal[1], tau + force * loc.torque_arm
    a, b = task.half_extents
    f_max, tau_max = physics.friction_limits(config.box_mass, config.box_friction, a, b, config.box_support)
    return math.sqrt((fx * fx + fy * fy) / f_max**2 + (tau / tau_max) ** 2)


def _task_fields(task: BoxPushingTask) -> dict:
    import dataclasses

    return {f.name: getattr(task, f.name) for f in dataclasses.fields(task)}


class MujocoPusher:
    """The MuJoCo world set up for scripted pushes (nominal physics, perfect sensing, no obstacles)."""

    def __init__(self) -> None:
        from tasks.mujoco import make_env
        from tasks.mujoco.config import Randomization

        self.env = make_env(preset="perfect", seed=0, randomization=Randomization.nominal(), robot_standoff=STANDOFF)
        self.env.reset()
        self.task = self.env.task
        self.definition: BoxPushingTask = self.task.config.definition

    def _parking(self, robot: int) -> tuple[float, float, float]:
        half = self.definition.arena_size / 2
        return (-half + 0.6, -half + 0.6 + 0.8 * robot, 0.0)

    def push(self, robots: tuple[int, ...], locations: tuple[int, ...], speed: float, duration: float,
             settle: float) -> Push:
        """Drive `robots` from their pushing poses at `locations` into the box for `settle` + `duration` [s];
        the box's motion over the last `duration`."""
        env, task = self.env, self.task
        env.reset()
        n = len(task.robots)
        poses = [self._parking(i) for i in range(n)]
        for robot, location in zip(robots, locations):
            poses[robot] = task.pushing_pose(_BOX, robot, location)
        task.place(env.physics, box=_BOX, robots=poses, obstacles=[], goal=_GOAL)
        commands = [np.zeros(2) for _ in range(n)]
        for robot in robots:
            commands[robot] = np.full(2, speed / task.robots[robot].wheel_radius)
        dt = env.control_timestep()
        for _ in range(round(settle / dt)):
            env.step(commands)
        start = self._box_pose()
        for _ in range(max(1, round(duration / dt))):
            env.step(commands)
        end = self._box_pose()
        c, s = math.cos(start[2]), math.sin(start[2])
        dx, dy = end[0] - start[0], end[1] - start[1]
        return Push(c * dx + s * dy, c * dy - s * dx, math.remainder(end[2] - start[2], 2 * math.pi))

    def _box_pose(self) -> tuple[float, float, float]:
        pos, quat = self.task.box.get_pose(self.env.physics)
        w, x, y, z = (float(v) for v in quat)
        return float(pos[0]), float(pos[1]), math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def measure(speed: float = 0.5, settle: float = 1.0,
            config: PlanarConfig | None = None) -> tuple[BoxPushingTask, list[Case]]:
    """Every case of the table: each subset of the robots at each location set of its size."""
    config = config if config is not None else PlanarConfig()
    pusher = MujocoPusher()
    task = pusher.definition
    cases = []
    for robots in subsets(len(task.robot_kinds)):
        for locations in LOCATION_SETS[len(robots)]:
            cases.append(Case(robots, locations, planar_push(task, config, robots, locations),
                              pusher.push(robots, locations, speed, config.step_duration, settle),
                              planar_load(task, config, robots, locations)))
    return task, cases


def table(task: BoxPushingTask, cases: list[Case]) -> str:
    """The cases as a Markdown table."""
    names = task.robot_names

    def fmt(push: Push) -> str:
        if not push.moved(task):
            return "no"
        return f"yes {push.distance:.3f} m {push.direction:+.0f}° {math.degrees(push.dyaw):+.1f}°"

    lines = ["| robots | locations | planar load L | planar: moved, distance, direction, turn | MuJoCo: moved, "
             "distance, direction, turn | MuJoCo/planar | agree |", "|---|---|---|---|---|---|---|"]
    for case in cases:
        ratio = f"{case.ratio:.2f}" if math.isfinite(case.ratio) else "-"
        verdict = "yes" if case.agrees(task) else ("borderline" if case.borderline else "NO")
        lines.append(f"| {', '.join(names[i] for i in case.robots)} | {case.locations} | {case.load:.2f} | "
                     f"{fmt(case.planar)} | {fmt(case.mujoco)} | {ratio} | {verdict} |")
    return "\n".join(lines)


def required_agreement(task: BoxPushingTask, cases: list[Case]) -> bool:
    """Whether every case that is not borderline agrees."""
    return all(case.agrees(task) for case in cases if not case.borderline)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m analysis.tools.world_agreement", description=__doc__.split(
        "\n\n")[0])
    parser.add_argument("--speed", type=float, default=0.5,
                        help="commanded robot speed [m/s] in the MuJoCo world (default: 0.5)")
    parser.add_argument("--settle", type=float, default=1.0,
                        help="seconds of pushing before the measured step, for the impact to pass (default: 1)")
    args = parser.parse_args(argv)
    if not (math.isfinite(args.settle) and 0.0 <= args.settle <= 10.0):
        parser.error(f"--settle must lie in [0, 10] s, got {args.settle}")
    if not (math.isfinite(args.speed) and 0.0 < args.speed <= 1.2):
        parser.error(f"--speed must lie in (0, 1.2] m/s, got {args.speed}")
    task, cases = measure(args.speed, args.settle)
    print(table(task, cases))
    agree = sum(case.agrees(task) for case in cases)
    borderline = sum(case.borderline and not case.agrees(task) for case in cases)
    print(f"\n{agree} of {len(cases)} cases agree (moved? and direction within {DIRECTION_TOLERANCE:g}°); "
          f"{borderline} borderline (planar load within {BORDERLINE:g} of the friction limit) do not; "
          f"{len(cases) - agree - borderline} others do not")
    return 0 if required_agreement(task, cases) else 1


if __name__ == "__main__":
    sys.exit(main())
