"""Benchmark: the full MuJoCo task against bare ``mj_step`` on the same compiled model.

Run with ``python -m analysis.benchmarks.mujoco_task``. The task runs with three robots, wheel slip, the
``realistic`` sensor noise (laser and sonar cast at the sensing rate), dead reckoning, messages and random
wheel commands, and no camera. The same physics trajectory is then replayed from the same start state with
bare ``mujoco.mj_step`` calls and the same controls. Both are timed ``--repeats`` times, interleaved: the
fastest of each gives the step costs and their ratio (the minimum is what the code costs; slower runs are
other work on the machine), and the median of the paired ratios (task run / the bare run right after it)
shows how much a shared machine moves them. Everything runs on one core. The timings count the process's
CPU time by default (``--clock cpu``), so that other work on a shared machine only shows through the cache
misses it causes; ``--clock wall`` uses the wall clock.

Where the time goes: ``--breakdown`` times the parts of a control step inside the running task (see
``breakdown``). On the 2-core development machine the ray casts (``mj_multiRay`` and the scene sync; 543
laser rays every second control step, 160 sonar rays every fourth) are the largest part, about 70 us of the
about 180 us the task adds to 890 us of bare physics per control step. Cutting the arena's 8 m walls into
2 m pieces in the ray scene took a team laser scan from about 108 to 80 us (every ray had tested every wall);
what is left is the fixed cost of a ray (two ``atan2`` and a loop over the scene's geoms, about 70 ns) and
the intersections with the box and the robots near it. The physics itself runs 20-30 us per control step
slower inside the task than in the bare loop: the Python in between evicts MuJoCo's code and data from the
caches, and the first substeps of each control step pay for it.

History (best-of ratios on the same machine): 1.59x before any optimisation, 1.36x after the first pass
(fewer numpy calls, a reduced ray scene), 1.31x with the team's scans cast and corrupted together, 1.26x
with the walls cut into pieces, 1.22x with the per-step sensing compiled (numba).
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from tasks.mujoco import SensingConfig, make_env

_OPTIONS = {"integrator": mujoco.mjtIntegrator, "cone": mujoco.mjtCone, "solver": mujoco.mjtSolver}


def settings(env) -> str:
    opt = env.physics.model.ptr.opt
    names = {k: e(getattr(opt, k)).name for k, e in _OPTIONS.items()}
    cfg = env.task.config
    return (f"timestep {opt.timestep} s, integrator {names['integrator']}, solver {names['solver']}, "
            f"cone {names['cone']}, iterations {opt.iterations}, ls_iterations {opt.ls_iterations}; "
            f"control {cfg.control_timestep} s ({cfg.substeps} substeps), sensing every {cfg.sensing_period} s, "
            f"laser {cfg.sensing.laser_beams} beams, sonar {cfg.sensing.sonar_rays} rays per cone")


#: The clocks a timing may use: the process's CPU time (default: time the machine's other work takes from this
#: process is not counted, only the cache misses it causes) or the wall clock.
CLOCKS = {"cpu": time.process_time, "wall": time.perf_counter}


def run(control_steps: int = 200, repeats: int = 10, seed: int = 0, preset: str = "realistic",
        ranging: bool = True, clock: str = "cpu", **overrides) -> dict:
    """Time the task and bare ``mj_step`` on the same trajectory; ``ranging=False`` disables laser and sonar;
    ``clock`` is a key of ``CLOCKS``; ``overrides`` are ``MujocoTaskConfig`` fields."""
    now = CLOCKS[clock]
    env = make_env(preset, seed=seed, time_limit=1e9, **overrides)
    for robot in env.task.robots:
        robot.observables.laser.enabled = ranging
        robot.observables.sonar.enabled = ranging
    env.reset()
    m, d = env.physics.model.ptr, env.physics.data.ptr
    specs = env.action_spec()
    commands = np.random.RandomState(seed + 1)
    actions = [[commands.uniform(s.minimum, s.maximum, size=s.shape) for s in specs] for _ in range(control_steps)]
    for _ in range(5):
        env.step([np.zeros(2)] * len(specs))
    n_sub = env.task.config.substeps
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    start = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, start, spec)
    task_times, bare_times = [], []
    controls = np.empty((control_steps, m.nu))
    for _ in range(repeats):
        mujoco.mj_setState(m, d, start, spec)
        mujoco.mj_forward(m, d)
        t0 = now()
        for k, a in enumerate(actions):
            env.step(a)
            controls[k] = d.ctrl
        task_times.append(now() - t0)
        final_task = d.qpos.copy()
        mujoco.mj_setState(m, d, start, spec)
        mujoco.mj_forward(m, d)
        t0 = now()
        for k in range(control_steps):
            d.ctrl[:] = controls[k]
            for _ in range(n_sub):
                mujoco.mj_step(m, d)
        bare_times.append(now() - t0)
    n_steps = control_steps * n_sub
    task_step = min(task_times) / n_steps
    bare_step = min(bare_times) / n_steps
    return {
        "settings": settings(env),
        "physics_steps": n_steps,
        "task_us_per_step": task_step * 1e6,
        "bare_us_per_step": bare_step * 1e6,
        "ratio": task_step / bare_step,
        "paired_ratios": [t / b for t, b in zip(task_times, bare_times)],
        "task_rtf": m.opt.timestep / task_step,
        "bare_rtf": m.opt.timestep / bare_step,
        "same_trajectory": bool(np.allclose(final_task, d.qpos, atol=1e-6)),
        "ncon": int(d.ncon),
    }


def _timed(calls: dict, key: str, fn, now=time.perf_counter):
    def timed(*args, **kwargs):
        t0 = now()
        out = fn(*args, **kwargs)
        calls[key] += now() - t0
        return out

    return timed


def breakdown(control_steps: int = 200, repeats: int = 5, seed: int = 0, preset: str = "realistic",
              clock: str = "cpu", **overrides) -> dict[str, float]:
    """Microseconds per control step in each part of the task's control step, timed inside the running task
    (fastest of ``repeats`` runs per part; each timer adds well under a microsecond), and the bare physics of
    the same trajectory. ``clock`` is a key of ``CLOCKS`` (a CPU-time reading costs about a microsecond more
    than a wall-clock one); ``overrides`` are ``MujocoTaskConfig`` fields."""
    now = CLOCKS[clock]
    env = make_env(preset, seed=seed, time_limit=1e9, **overrides)
    env.reset()
    m, d = env.physics.model.ptr, env.physics.data.ptr
    specs = env.action_spec()
    commands = np.random.RandomState(seed + 1)
    actions = [[commands.uniform(s.minimum, s.maximum, size=s.shape) for s in specs] for _ in range(control_steps)]
    sensors = env.task.sensors
    spent = dict.fromkeys(["physics in the task", "scans", "ray casts", "sensing", "observation"], 0.0)
    env._step_physics = _timed(spent, "physics in the task", env._step_physics, now)
    sensors.scan = _timed(spent, "scans", sensors.scan, now)
    for team in (sensors._laser_team, sensors._sonar_team):
        if team is not None:
            team.cast_raw = _timed(spent, "ray casts", team.cast_raw, now)
    sensors.sense = _timed(spent, "sensing", sensors.sense, now)
    updater = env._observation_updater
    updater.get_observation = _timed(spent, "observation", updater.get_observation, now)
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    start = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, start, spec)
    controls = np.empty((control_steps, m.nu))
    best: dict[str, float] = {}
    for _ in range(repeats):
        mujoco.mj_setState(m, d, start, spec)
        mujoco.mj_forward(m, d)
        for key in spent:
            spent[key] = 0.0
        t0 = now()
        for k, a in enumerate(actions):
            env.step(a)
            controls[k] = d.ctrl
        total = now() - t0
        mujoco.mj_setState(m, d, start, spec)
        mujoco.mj_forward(m, d)
        t0 = now()
        for k in range(control_steps):
            d.ctrl[:] = controls[k]
            for _ in range(env.task.config.substeps):
                mujoco.mj_step(m, d)
        bare = now() - t0
        run_parts = {**spent, "whole control step": total, "bare physics": bare}
        for key, value in run_parts.items():
            best[key] = min(best.get(key, np.inf), value / control_steps * 1e6)
    return best


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--control-steps", type=int, default=200, help="control steps per timing")
    parser.add_argument("--repeats", type=int, default=10, help="interleaved timings; the fastest counts")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--preset", default="realistic")
    parser.add_argument("--laser-beams", type=int, default=181, help="beams per 180 deg laser scan")
    parser.add_argument("--sensing-period", type=float, default=0.2, help="seconds between laser scans")
    parser.add_argument("--clock", choices=sorted(CLOCKS), default="cpu",
                        help="cpu: the process's CPU time (robust on a shared machine); wall: the wall clock")
    parser.add_argument("--breakdown", action="store_true",
                        help="also time the parts of a control step inside the running task")
    args = parser.parse_args(argv)
    for name in ("control_steps", "repeats", "laser_beams"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be an integer >= 1, got {getattr(args, name)}")
    overrides = {"sensing": SensingConfig(laser_beams=args.laser_beams), "sensing_period": args.sensing_period}
    r = run(args.control_steps, args.repeats, args.seed, args.preset, clock=args.clock, **overrides)
    q = run(args.control_steps, args.repeats, args.seed, args.preset, ranging=False, clock=args.clock, **overrides)
    print(f"MuJoCo task benchmark ({r['physics_steps']} physics steps per run, best of {args.repeats} "
          f"interleaved runs, one core, {args.clock} time)")
    print(f"  settings: {r['settings']}")
    print(f"  {'':36s}{'us/step':>10s}{'vs bare':>9s}{'real-time factor':>19s}")
    print(f"  {'bare mj_step':36s}{r['bare_us_per_step']:10.1f}{1.0:8.2f}x{r['bare_rtf']:18.0f}x")
    print(f"  {'full task (3 robots, noise)':36s}{r['task_us_per_step']:10.1f}{r['ratio']:8.2f}x{r['task_rtf']:18.0f}x")
    print(f"  {'  same without laser and sonar':36s}{q['task_us_per_step']:10.1f}{q['ratio']:8.2f}x"
          f"{q['task_rtf']:18.0f}x   (its own bare run: {q['bare_us_per_step']:.1f} us/step)")
    paired = np.sort(r["paired_ratios"])
    print(f"  paired runs (task / the bare run after it): median {np.median(paired):.2f}x, "
          f"range {paired[0]:.2f}-{paired[-1]:.2f}x over {len(paired)} pairs")
    print(f"  task / bare = {r['ratio']:.2f}x (goal <= 1.25x); task real-time factor {r['task_rtf']:.0f}x "
          f"(goal >= 50x); replay follows the task's trajectory: {r['same_trajectory']}")
    if args.breakdown:
        b = breakdown(args.control_steps, min(args.repeats, 5), args.seed, args.preset, clock=args.clock, **overrides)
        rest = (b["whole control step"] - b["physics in the task"] - b["scans"] - b["sensing"]
                - b["observation"])
        print(f"  per control step ({r['settings'].split('(')[1].split(')')[0]}), fastest of "
              f"{min(args.repeats, 5)} runs, us:")
        rows = [("bare physics", b["bare physics"]),
                ("physics in the task (minus bare: cold caches)", b["physics in the task"] - b["bare physics"]),
                ("ray casts (mj_multiRay, scene sync)", b["ray casts"]),
                ("rest of the scans (noise, readings, messages)", b["scans"] - b["ray casts"]),
                ("sensing (compiled), message exchange, readings", b["sensing"]),
                ("observation dicts", b["observation"]),
                ("everything else (checked commands, hooks, reward)", rest)]
        for label, value in rows:
            print(f"    {label:48s}{value:8.1f}")


if __name__ == "__main__":
    main()
