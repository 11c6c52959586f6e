"""Benchmark: one decision step and one round of the decision-level MuJoCo world, and where the time goes.

Run with ``python -m analysis.benchmarks.decision_step [--state sensed] [--preset realistic]``. In one run it

1. times the MuJoCo task's own control step (``env.step`` with zero wheel commands: physics, sensors,
   observations), and bare ``mujoco.mj_step`` on a copy of the same state;
2. times one decision step in which every robot changes its pushing location (approach, synchronization,
   push), counting its control steps, and splits its wall time into bare physics (physics steps × the bare
   step cost), the rest of the task's step (``env.step`` time minus bare physics), and what the drive
   controllers and the decision level add (everything outside ``env.step``);
3. times one whole round of random conflict-free joint actions, ended by the round rules (goal, stall, or
   ``--round-steps`` decisions, 10 by default), split the same way.

The goal of issue 10: the controllers and the decision level add at most 30 % to the task's own step cost,
that is ``outside env.step`` / ``inside env.step`` <= 0.3. Everything runs on one core; times are the
process's CPU time (``time.process_time``), so that other work on a shared machine does not count.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np


class _Timed:
    """Wraps ``env.step``: counts the control steps and the time spent inside."""

    def __init__(self, step) -> None:
        self.inner = step
        self.calls = 0
        self.seconds = 0.0

    def __call__(self, action):
        start = time.process_time()
        out = self.inner(action)
        self.seconds += time.process_time() - start
        self.calls += 1
        return out


def bare_step_cost(env, steps: int = 2000) -> float:
    """Seconds per bare ``mj_step`` from a copy of the environment's current state."""
    m = env.physics.model.ptr
    d = mujoco.MjData(m)
    mujoco.mj_copyData(d, m, env.physics.data.ptr)
    start = time.process_time()
    mujoco.mj_step(m, d, steps)
    return (time.process_time() - start) / steps


def task_step_cost(world, steps: int = 200) -> float:
    """Seconds per control step of the MuJoCo task alone (zero wheel commands)."""
    env = world.env
    zeros = [np.zeros(2) for _ in env.task.robots]
    start = time.process_time()
    for _ in range(steps):
        env.step(zeros)
    return (time.process_time() - start) / steps


def _split(label: str, wall: float, timed: _Timed, substeps: int, bare: float, sim: float) -> str:
    physics = timed.calls * substeps * bare
    inside = timed.seconds
    outside = wall - inside
    return (f"{label}: CPU {wall:.2f} s for {sim:.1f} simulated s ({timed.calls} control steps); bare physics "
            f"{physics:.2f} s ({100 * physics / wall:.0f} %), rest of the task's step {inside - physics:.2f} s, "
            f"controllers + decision level {outside:.2f} s = {100 * outside / max(inside, 1e-12):.0f} % of the "
            f"task's own step time")


def main(argv: list[str] | None = None) -> int:
    from analysis.config import MujocoSettings
    from analysis.factory import build_mujoco_world
    from tasks.box_task import BoxPushingTask
    from tasks.layout import LayoutStream

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--state", default="sensed", help="world-state source (default: sensed)")
    parser.add_argument("--preset", default="realistic", help="sensor noise preset (default: realistic)")
    parser.add_argument("--seed", type=int, default=0, help="layout and world seed (default: 0)")
    parser.add_argument("--round-steps", type=int, default=10, help="decision cap of the timed round (default: 10)")
    args = parser.parse_args(argv)
    task = BoxPushingTask(max_decision_steps=args.round_steps)
    world = build_mujoco_world(task, MujocoSettings(preset=args.preset, state=args.state))
    rng = np.random.default_rng(args.seed)
    layouts = LayoutStream(task, args.seed)
    world.reset(rng, layouts.next())
    substeps = world.env.task.config.substeps
    own = task_step_cost(world)
    bare = bare_step_cost(world.env)
    print(f"MuJoCo task: {1e3 * own:.2f} ms per control step ({substeps} physics steps); bare mj_step "
          f"{1e6 * bare:.0f} us per physics step = {1e3 * bare * substeps:.2f} ms per control step")

    world.reset(rng, layouts.next())
    start_places = world.env.task.episode_parameters["pushing_locations"]
    actions = tuple((int(a) + 3) % 6 for a in start_places)  # every robot moves to the opposite face
    timed = _Timed(world.env.step)
    world.env.step = timed
    t0 = time.process_time()
    result = world.step(actions)
    print(_split(f"decision step {tuple(start_places)} -> {actions}", time.process_time() - t0, timed, substeps,
                 bare, result.info["duration"]))

    world.reset(rng, layouts.next())
    timed = _Timed(world.env.step.inner)
    world.env.step = timed
    t0 = time.process_time()
    steps = 0
    while True:
        steps += 1
        result = world.step(tuple(int(a) for a in rng.choice(6, size=3, replace=False)))
        if result.done:
            break
    print(_split(f"round of {steps} random decisions (success {result.info['success']})",
                 time.process_time() - t0, timed, substeps, bare, world.simulated_time))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
