"""Benchmark: the full MuJoCo task against bare ``mj_step`` on the same compiled model.

Run with ``python -m analysis.benchmarks.mujoco_task``. The task runs with three robots, wheel slip, the
``realistic`` sensor noise (laser and sonar cast at the sensing rate), dead reckoning, messages and random
wheel commands, and no camera. The same physics trajectory is then replayed from the same start state with
bare ``mujoco.mj_step`` calls and the same controls. Both are timed several times, interleaved, and the
fastest of each is kept, which cancels most of the noise of a shared machine. Everything runs on one core.

Where the time goes (3 robots, default settings; ratios to bare ``mj_step``, measured interleaved on a
shared 2-core machine, where single runs of this benchmark still scatter by +-0.1):

- before the per-step optimisation: median 1.59x over four runs (1.52-1.62x, one outlier 1.95x);
  1.25-1.34x without laser and sonar;
- now: median 1.37x (1.34-1.46x); 1.12-1.21x without laser and sonar. The goal of 1.25x is missed by
  about 0.1x; the real-time factor stays above 50x (about 70x).
- What is in the way, measured by stubbing parts out: the ray casts themselves (``mj_multiRay``, 543
  laser rays every second control step and 160 sonar rays every fourth, cast in ``ranging.RayScene``)
  cost 0.13-0.15x on their own, more than half the 0.25x budget (about 0.1-0.3 us per ray, a third to a
  half of it the fixed cost of a ray that hits nothing); their Python side (pose, corruption with
  dropouts and noise, messages) 0.05-0.13x; everything else per control step (proprioception, slip,
  dead reckoning, messages, observation assembly, the physics-step wrapper) 0.12-0.2x. The Python parts
  are a few dozen small numpy calls per control step, each a few microseconds right after the physics
  step, when numpy's code and data are out of the caches.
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


def run(control_steps: int = 200, repeats: int = 3, seed: int = 0, preset: str = "realistic",
        ranging: bool = True, **overrides) -> dict:
    """Time the task and bare ``mj_step`` on the same trajectory; ``ranging=False`` disables laser and sonar;
    ``overrides`` are ``MujocoTaskConfig`` fields."""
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
        t0 = time.perf_counter()
        for k, a in enumerate(actions):
            env.step(a)
            controls[k] = d.ctrl
        task_times.append(time.perf_counter() - t0)
        final_task = d.qpos.copy()
        mujoco.mj_setState(m, d, start, spec)
        mujoco.mj_forward(m, d)
        t0 = time.perf_counter()
        for k in range(control_steps):
            d.ctrl[:] = controls[k]
            for _ in range(n_sub):
                mujoco.mj_step(m, d)
        bare_times.append(time.perf_counter() - t0)
    n_steps = control_steps * n_sub
    task_step = min(task_times) / n_steps
    bare_step = min(bare_times) / n_steps
    return {
        "settings": settings(env),
        "physics_steps": n_steps,
        "task_us_per_step": task_step * 1e6,
        "bare_us_per_step": bare_step * 1e6,
        "ratio": task_step / bare_step,
        "task_rtf": m.opt.timestep / task_step,
        "bare_rtf": m.opt.timestep / bare_step,
        "same_trajectory": bool(np.allclose(final_task, d.qpos, atol=1e-6)),
        "ncon": int(d.ncon),
    }


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--control-steps", type=int, default=200, help="control steps per timing")
    parser.add_argument("--repeats", type=int, default=3, help="interleaved timings; the fastest counts")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--preset", default="realistic")
    parser.add_argument("--laser-beams", type=int, default=181, help="beams per 180 deg laser scan")
    parser.add_argument("--sensing-period", type=float, default=0.2, help="seconds between laser scans")
    args = parser.parse_args(argv)
    overrides = {"sensing": SensingConfig(laser_beams=args.laser_beams), "sensing_period": args.sensing_period}
    r = run(args.control_steps, args.repeats, args.seed, args.preset, **overrides)
    q = run(args.control_steps, args.repeats, args.seed, args.preset, ranging=False, **overrides)
    print(f"MuJoCo task benchmark ({r['physics_steps']} physics steps, best of {args.repeats}, one core)")
    print(f"  settings: {r['settings']}")
    print(f"  {'':36s}{'us/step':>10s}{'vs bare':>9s}{'real-time factor':>19s}")
    print(f"  {'bare mj_step':36s}{r['bare_us_per_step']:10.1f}{1.0:8.2f}x{r['bare_rtf']:18.0f}x")
    print(f"  {'full task (3 robots, noise)':36s}{r['task_us_per_step']:10.1f}{r['ratio']:8.2f}x{r['task_rtf']:18.0f}x")
    print(f"  {'  same without laser and sonar':36s}{q['task_us_per_step']:10.1f}{q['ratio']:8.2f}x"
          f"{q['task_rtf']:18.0f}x   (its own bare run: {q['bare_us_per_step']:.1f} us/step)")
    print(f"  task / bare = {r['ratio']:.2f}x (goal <= 1.25x); task real-time factor {r['task_rtf']:.0f}x "
          f"(goal >= 50x); replay follows the task's trajectory: {r['same_trajectory']}")


if __name__ == "__main__":
    main()
