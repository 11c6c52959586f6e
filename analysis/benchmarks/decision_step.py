"""Benchmark: one decision step and one round of the decision-level MuJoCo world, and where the time goes.

Run with ``python -m analysis.benchmarks.decision_step [--state sensed] [--preset realistic] [--repeats 3]``.
In one run it

1. times the MuJoCo task's own control step (``env.step`` with zero wheel commands: physics, sensors,
   observations), and bare ``mujoco.mj_step`` on a copy of the same state;
2. times one decision step in which every robot changes its pushing location (approach, synchronization,
   push), counting its control steps, split into the approach with the synchronization (until the last push
   began) and the push, and its time into bare physics (physics steps × the bare step cost), the rest of the
   task's step (``env.step`` time minus bare physics), and what the drive controllers and the decision level
   add (everything outside ``env.step``), itself split into path planning, the collision filter, the rest of
   the approach's control, the world's per-control-step bookkeeping (state source, contacts) and the rest of
   the executor (pose views, laser checks, wheel commands);
3. times one whole round of random conflict-free joint actions, ended by the round rules (goal, stall, or
   ``--round-steps`` decisions, 10 by default), split the same way.

The goal of issue 10: the controllers and the decision level add at most 30 % to the task's own step cost,
that is ``outside env.step`` / ``inside env.step`` <= 0.3. Everything runs on one core. Times are the
process's CPU time (``time.process_time``, so that other work on a shared machine counts less) and wall time,
each the best of ``--repeats`` runs of the same seeded work (the runs do the same work: same seed, same
layouts, same decisions).
"""

from __future__ import annotations

import argparse
import time
from contextlib import contextmanager
from dataclasses import dataclass, field

import mujoco
import numpy as np

#: The parts of the controllers and decision level that are timed on their own: label, then (module,
#: class, method) of each method whose time counts toward it. Nested calls are not counted twice: the
#: clock of a part runs only while no other timed part is running inside it.
_PARTS = (
    ("path planning", (("tasks.mujoco.control.approach", "TeamApproach", "plan"),
                       ("tasks.mujoco.control.planner", "GridPlanner", "reachable"))),
    ("collision filter", (("tasks.mujoco.control.collision_filter", "CollisionFilter", "filter"),)),
    ("approach control", (("tasks.mujoco.control.approach", "TeamApproach", "step"),)),
    ("world bookkeeping", (("tasks.mujoco.decision_world", "MujocoDecisionWorld", "_on_control_step"),)),
)


@dataclass
class _Clock:
    """CPU seconds per part, exclusive of the timed parts nested inside it."""

    seconds: dict = field(default_factory=dict)
    stack: list = field(default_factory=list)
    mark: float = 0.0

    def enter(self, part: str) -> None:
        now = time.process_time()
        if self.stack:
            self.seconds[self.stack[-1]] = self.seconds.get(self.stack[-1], 0.0) + now - self.mark
        self.stack.append(part)
        self.mark = now

    def leave(self) -> None:
        now = time.process_time()
        part = self.stack.pop()
        self.seconds[part] = self.seconds.get(part, 0.0) + now - self.mark
        self.mark = now


@contextmanager
def _instrumented(clock: _Clock):
    """Wrap the methods of ``_PARTS`` (where they exist) so that ``clock`` times them; undo on exit."""
    import importlib

    undo = []
    for part, methods in _PARTS:
        for module, cls_name, name in methods:
            cls = getattr(importlib.import_module(module), cls_name, None)
            inner = getattr(cls, name, None) if cls is not None else None
            if inner is None:
                continue

            def timed(*args, _inner=inner, _part=part, **kwargs):
                clock.enter(_part)
                try:
                    return _inner(*args, **kwargs)
                finally:
                    clock.leave()

            setattr(cls, name, timed)
            undo.append((cls, name, inner))
    try:
        yield
    finally:
        for cls, name, inner in reversed(undo):
            setattr(cls, name, inner)


class _Timed:
    """Wraps ``env.step``: counts the control steps, the time spent inside, and the CPU time at each call's end."""

    def __init__(self, step, clock: _Clock) -> None:
        self.inner = step
        self.clock = clock
        self.calls = 0
        self.seconds = 0.0
        self.ends: list[float] = []

    def __call__(self, action):
        self.clock.enter("env.step")
        start = time.process_time()
        try:
            return self.inner(action)
        finally:
            end = time.process_time()
            self.clock.leave()
            self.seconds += end - start
            self.calls += 1
            self.ends.append(end)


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


@dataclass
class _Run:
    """One timed piece of work: CPU and wall seconds, the env.step timer, the parts, simulated seconds."""

    cpu: float
    wall: float
    timed: _Timed
    parts: dict
    sim: float
    label: str
    phases: tuple = ()


def _timed_run(world, rng=None, *, work, label_of) -> _Run:
    """Run ``work(world)`` (``work(world, rng)`` with an ``rng``) timed; ``label_of`` names it."""
    clock = _Clock()
    env = world.env
    inner = env.step
    timed = _Timed(inner, clock)
    env.step = timed
    try:
        with _instrumented(clock):
            clock.enter("executor and decision level")
            t0, w0 = time.process_time(), time.perf_counter()
            out = work(world) if rng is None else work(world, rng)
            cpu, wall = time.process_time() - t0, time.perf_counter() - w0
            clock.leave()
    finally:
        env.step = inner
    label, sim, phases = label_of(world, out, timed, t0)
    return _Run(cpu, wall, timed, clock.seconds, sim, label, phases)


def _best(runs: list[_Run]) -> _Run:
    """The run of least CPU time, with each part's least time over the runs (the same work each time)."""
    best = min(runs, key=lambda r: r.cpu)
    if len({(r.timed.calls, round(r.sim, 6)) for r in runs}) > 1:
        raise RuntimeError("the repeated runs did different work: "
                           + ", ".join(f"{r.timed.calls} control steps" for r in runs))
    parts = {k: min(r.parts.get(k, 0.0) for r in runs) for k in best.parts}
    return _Run(best.cpu, min(r.wall for r in runs), best.timed, parts, best.sim, best.label, best.phases)


def _report(run: _Run, substeps: int, bare: float) -> list[str]:
    physics = run.timed.calls * substeps * bare
    inside = run.timed.seconds
    outside = run.cpu - inside
    added = outside / max(inside, 1e-12)
    lines = [f"{run.label}: CPU {run.cpu:.2f} s (wall {run.wall:.2f} s) for {run.sim:.1f} simulated s "
             f"({run.timed.calls} control steps)"]
    lines += [f"  {name}: CPU {cpu:.2f} s for {sim:.1f} simulated s" for name, cpu, sim in run.phases]
    lines.append(f"  bare physics {physics:.2f} s ({100 * physics / run.cpu:.0f} %), rest of the task's step "
                 f"{inside - physics:.2f} s, controllers + decision level {outside:.2f} s")
    parts = [(name, run.parts.get(name, 0.0)) for name, _ in _PARTS]
    parts.append(("executor and decision level", run.parts.get("executor and decision level", 0.0)))
    lines.append("  of which " + ", ".join(f"{name} {cpu:.2f} s" for name, cpu in parts))
    verdict = "met" if added <= 0.3 else "missed"
    lines.append(f"  added cost over the task's own step: {100 * added:.0f} % (goal <= 30 %: {verdict})")
    return lines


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
    parser.add_argument("--repeats", type=int, default=3, help="runs of each timed piece; the best counts "
                        "(default: 3)")
    args = parser.parse_args(argv)
    for name in ("round_steps", "repeats"):
        if getattr(args, name) < 1:
            parser.exit(2, f"decision_step: --{name.replace('_', '-')} must be an integer >= 1, "
                           f"got {getattr(args, name)}\n")
    task = BoxPushingTask(max_decision_steps=args.round_steps)
    stream = LayoutStream(task, args.seed)
    layouts = [stream.next() for _ in range(3)]

    def start(k: int):
        """A fresh world for layout k (a world reset twice in one process need not repeat its noise)."""
        world = build_mujoco_world(task, MujocoSettings(preset=args.preset, state=args.state))
        rng = np.random.default_rng([args.seed, k])
        world.reset(rng, layouts[k])
        return world, rng

    world, _ = start(0)
    substeps = world.env.task.config.substeps
    own = min(task_step_cost(world) for _ in range(args.repeats))
    bare = min(bare_step_cost(world.env) for _ in range(args.repeats))
    print(f"MuJoCo task: {1e3 * own:.2f} ms per control step ({substeps} physics steps); bare mj_step "
          f"{1e6 * bare:.0f} us per physics step = {1e3 * bare * substeps:.2f} ms per control step "
          f"(CPU, best of {args.repeats})")

    reports: list = []

    def decision_step(world):
        executor = world.executor
        execute = executor.execute
        executor.execute = lambda *a, **k: reports.append(execute(*a, **k)) or reports[-1]
        places = tuple(int(a) for a in world.env.task.episode_parameters["pushing_locations"])
        actions = tuple((a + 3) % 6 for a in places)  # every robot moves to the opposite face
        return places, actions, world.step(actions)

    def label_step(world, out, timed, t0):
        places, actions, result = out
        duration = result.info["duration"]
        dt = float(world.env.task.control_timestep)
        # The control steps before the last push began are the approach and the synchronization.
        split = min(timed.calls, int(round(reports[-1].approach_duration / dt)))
        cut = timed.ends[split - 1] if split else t0
        phases = (("approach and synchronization", cut - t0, split * dt),
                  ("push (and settling)", timed.ends[-1] - cut if timed.ends else 0.0, duration - split * dt))
        return f"decision step {places} -> {actions}", duration, phases

    step_runs = [_timed_run(start(1)[0], work=decision_step, label_of=label_step) for _ in range(args.repeats)]
    print("\n".join(_report(_best(step_runs), substeps, bare)))

    def round_(world, rng):
        steps = 0
        while True:
            steps += 1
            result = world.step(tuple(int(a) for a in rng.choice(6, size=3, replace=False)))
            if result.done:
                return steps, result

    def label_round(world, out, timed, t0):
        steps, result = out
        return f"round of {steps} random decisions (success {result.info['success']})", world.simulated_time, ()

    round_runs = [_timed_run(*start(2), work=round_, label_of=label_round) for _ in range(args.repeats)]
    print("\n".join(_report(_best(round_runs), substeps, bare)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
