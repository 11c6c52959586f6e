"""`sqkf bench`: the speed goals, each printed next to its baseline from the same run.

- planar: SQKF decision steps per second in the planar world on one core, for the ``state`` and the
  ``state_action`` key (exact, and with the approximate Kalman key window ``--kalman-keys 256``), next to
  the world stepped alone with random actions (the learner's share is the ratio; world and training runs
  alternate and the best of each is kept, so a machine shared with other work slows both alike; each rate is
  also given per second of CPU time, which such a machine inflates less than the wall clock); where a
  ``state``-key training step's time goes (world step, learner, resets and loop; one more run, timed per
  call); then each learner alone per step, compiled and reference (`analysis.benchmarks.learners`);
- train: the wall time of a 10,000-round SQKF training (goal: at most 30 s);
- kalman: the fast Kalman reward filter against filterpy at |S| + 1 = 2049 (goal: at least 200x);
- physics / mujoco: the MuJoCo models' and task's benchmarks.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

STEPS_GOAL = 20_000
#: SQKF training at least this share of the world-alone rate.
SHARE_GOAL = 0.5
#: The state_action key's goal [decision steps/s].
STATE_ACTION_GOAL = 10_000
TRAIN_GOAL_S = 30.0
#: The Kalman key window timed beside the exact state_action filter (`--kalman-keys`, an approximation).
WINDOW_KEYS = 256


def _one_core() -> str:
    if hasattr(os, "sched_setaffinity"):
        cpu = min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpu})
        return f"pinned to CPU {cpu}"
    return "not pinned (no sched_setaffinity on this OS)"


def _world_alone(config: Any, rounds: int) -> tuple[float, int, float]:
    """Steps per second of the bare world with random conflict-free actions (wall clock), the steps taken, and
    the steps per second of CPU time."""
    from analysis.factory import build_world

    world = build_world(config)
    rng = np.random.default_rng(0)
    sets = world.spec.action_sets
    n_steps, t0, c0 = 0, time.perf_counter(), time.process_time()
    for _ in range(rounds):
        world.reset(rng)
        while True:
            taken: list[int] = []
            for s in sets:  # random conflict-free actions, like a learner's output
                free = [a for a in s if a not in taken]
                taken.append(free[int(rng.integers(len(free)))])
            res = world.step(tuple(taken))
            n_steps += 1
            if res.terminated or res.truncated:
                break
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return n_steps / wall, n_steps, n_steps / cpu


def _training(config: Any) -> tuple[float, int, float]:
    """Decision steps per second of one `sqkf train` run (its training loop; wall clock), its decision steps,
    and its decision steps per second of CPU time."""
    from analysis.train import train

    with tempfile.TemporaryDirectory() as tmp:
        result = train(config, Path(tmp) / "run", progress=False, write_figures=False)
    return result.decision_steps / result.wall_time, result.decision_steps, result.session_steps / result.cpu_time


def training_split(config: Any) -> dict[str, float]:
    """Where a training step's time goes [s per decision step], from one more run of the training loop
    (`analysis.train.play_learning_round`) with a timer around each call: ``step`` (the world), ``learner``
    (its ``act`` at a round's start, ``learn_act`` while the round goes on: the learning step and the next
    choice in one call, and ``learn`` at its end), ``rest`` (resets, layouts and the loop itself) and
    ``total``. The timers add about 0.1 µs a call, so this run is not the one whose rate is reported."""
    from types import SimpleNamespace

    from analysis.factory import build_learner, build_world
    from analysis.train import play_learning_round
    from tasks.layout import LayoutStream

    world = build_world(config)
    rng = np.random.default_rng(config.seed)
    layouts = LayoutStream(config.task, config.seed)
    learner = build_learner(config, world.spec, rng)
    clock = {"step": 0.0, "learner": 0.0}
    now = time.perf_counter

    def timed(name: str, fn: Any) -> Any:
        def call(*args: Any) -> Any:
            t0 = now()
            out = fn(*args)
            clock[name] += now() - t0
            return out
        return call

    timed_world = SimpleNamespace(reset=world.reset, step=timed("step", world.step))
    timed_learner = SimpleNamespace(act=timed("learner", learner.act), learn=timed("learner", learner.learn),
                                    learn_act=timed("learner", learner.learn_act))
    steps, t0 = 0, now()
    for _ in range(config.rounds):
        steps += len(play_learning_round(timed_world, timed_learner, rng, layouts.next())[0])
    total = now() - t0
    out = {name: value / steps for name, value in clock.items()}
    out["rest"] = (total - sum(clock.values())) / steps
    out["total"] = total / steps
    return out


def bench_planar(rounds: int = 2000, repeats: int = 3, key_mode: str = "state",
                 kalman_keys: int = 0) -> dict[str, float]:
    """Decision steps per second of SQKF training vs the bare world with random actions, best of `repeats`
    alternating runs of each (`kalman_keys`: the filter's key window, 0 for the exact filter)."""
    from analysis.config import TrainConfig

    config = TrainConfig(rounds=rounds, checkpoint_every=0, key_mode=key_mode, eval_every=0,  # training alone
                         kalman_keys=kalman_keys)
    world_rate, rate, steps, world_cpu, cpu = 0.0, 0.0, 0, 0.0, 0.0
    for _ in range(repeats):
        w, _, w_cpu = _world_alone(config, rounds)
        r, steps, r_cpu = _training(config)
        world_rate, world_cpu, rate, cpu = max(world_rate, w), max(world_cpu, w_cpu), max(rate, r), max(cpu, r_cpu)
    return {"sqkf_steps_per_s": rate, "world_only_steps_per_s": world_rate, "rounds": rounds,
            "sqkf_decision_steps": steps, "repeats": repeats, "sqkf_cpu_steps_per_s": cpu,
            "world_only_cpu_steps_per_s": world_cpu}


def _print_planar(r: dict[str, float], key_mode: str, goal: float) -> None:
    share = r["sqkf_steps_per_s"] / r["world_only_steps_per_s"]
    print(f"\n[planar] key {key_mode}: {r['rounds']} rounds, {r['sqkf_decision_steps']} SQKF decision steps, "
          f"best of {r['repeats']} alternating runs")
    print(f"  world alone, random actions : {r['world_only_steps_per_s']:>10,.0f} steps/s")
    print(f"  SQKF training (world+learner): {r['sqkf_steps_per_s']:>10,.0f} steps/s   "
          f"(x{share:.2f} of the world alone, goal >= {SHARE_GOAL}: {'met' if share >= SHARE_GOAL else 'MISSED'}; "
          f"goal >= {goal:,.0f}: {'met' if r['sqkf_steps_per_s'] >= goal else 'MISSED'}, "
          f"x{r['sqkf_steps_per_s'] / goal:.2f} of goal)")
    cpu_share = r["sqkf_cpu_steps_per_s"] / r["world_only_cpu_steps_per_s"]
    print(f"  per second of CPU time (the same runs; less inflated where other work shares the core): world "
          f"alone {r['world_only_cpu_steps_per_s']:,.0f}, SQKF {r['sqkf_cpu_steps_per_s']:,.0f} steps/s "
          f"(x{cpu_share:.2f})")


def _print_split(split: dict[str, float]) -> None:
    us = {k: v * 1e6 for k, v in split.items()}
    print(f"  where a training step goes (one more run, a timer around each call): world step {us['step']:.1f}, "
          f"learner (choice and learning) {us['learner']:.1f}, resets and loop {us['rest']:.1f} "
          f"(total {us['total']:.1f} us/step)")


def bench_train(rounds: int = 10_000) -> dict[str, float]:
    from analysis.config import TrainConfig
    from analysis.train import train

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        result = train(TrainConfig(rounds=rounds, eval_every=0), Path(tmp) / "run", progress=False)  # training alone
        wall = time.perf_counter() - t0
    return {"wall_s": wall, "loop_s": result.wall_time, "loop_cpu_s": result.cpu_time, "rounds": rounds,
            "decision_steps": result.decision_steps}


def main(which: str = "default", quick: bool = False) -> int:
    print(f"sqkf bench ({_one_core()})")
    if which in ("default", "planar", "all"):
        rounds, repeats = (200, 1) if quick else (2000, 3)
        _print_planar(bench_planar(rounds, repeats, "state"), "state", STEPS_GOAL)
        from analysis.config import TrainConfig

        _print_split(training_split(TrainConfig(rounds=rounds, checkpoint_every=0, eval_every=0)))
        _print_planar(bench_planar(rounds, 1, "state_action"), "state_action", STATE_ACTION_GOAL)
        _print_planar(bench_planar(rounds, 1, "state_action", WINDOW_KEYS), f"state_action, --kalman-keys "
                      f"{WINDOW_KEYS} (approximate filter)", STATE_ACTION_GOAL)
        from analysis.benchmarks import learners

        print()
        learners.main(["--rounds", "50" if quick else "300", "--repeats", "1" if quick else "3"])
    if which in ("default", "train", "all"):
        rounds = 1000 if quick else 10_000
        r = bench_train(rounds=rounds)
        verdict = ("met" if r["wall_s"] <= TRAIN_GOAL_S else "MISSED") if rounds == 10_000 else "n/a (quick)"
        print(f"\n[train] SQKF, {rounds:,} rounds, {r['decision_steps']:,} decision steps")
        print(f"  wall time {r['wall_s']:.1f} s (training loop {r['loop_s']:.1f} s, outputs and figures the rest); "
              f"goal <= {TRAIN_GOAL_S:.0f} s: {verdict}; the loop's CPU time {r['loop_cpu_s']:.1f} s")
    if which in ("default", "kalman", "all"):
        from analysis.benchmarks import kalman

        print("\n[kalman]")
        kalman.main(quick=quick)
    if which in ("physics", "all"):
        from analysis.benchmarks import physics

        print("\n[physics]")
        physics.main([])
    if which in ("mujoco", "all"):
        from analysis.benchmarks import mujoco_task

        print("\n[mujoco]")
        mujoco_task.main([])
    if which in ("sweep", "all"):
        from analysis.benchmarks import sweep

        print("\n[sweep]")
        sweep.main(["--cells", "2", "--rounds", "20"] if quick else [])
    return 0
