"""Robustness of the MuJoCo world: randomized episodes under random wheel commands.

Run with ``python -m analysis.robustness --episodes 100``. Each episode draws a new layout (box, goal,
obstacles) and new physics (wheel and box friction, box mass, motor strength) from the run's seed, then
drives every robot with uniformly random wheel commands, one new command per control step. It counts MuJoCo
warnings (``data.warning[i].number``, by kind), physics errors, non-finite observations or states, and
episodes whose box reached the goal. A healthy world prints zero warnings, errors and NaNs.
"""

from __future__ import annotations

import argparse
import sys
import time

import mujoco
import numpy as np
from dm_control.rl import control

from sqkf.errors import SQKFError
from tasks.mujoco import make_env

WARNING_NAMES = [n for n in mujoco.mjtWarning.__members__ if n != "mjNWARNING"]


def run(episodes: int, steps: int = 100, seed: int = 0, preset: str = "realistic") -> dict:
    """Counts over ``episodes`` randomized episodes of ``steps`` control steps each."""
    env = make_env(preset, seed=seed)
    commands = np.random.RandomState(seed + 1)
    specs = env.action_spec()
    counts = {"episodes": 0, "control_steps": 0, "physics_errors": 0, "nonfinite": 0, "goal_reached": 0,
              "warnings": dict.fromkeys(WARNING_NAMES, 0), "obstacles": 0,
              "wheel_friction": [np.inf, -np.inf], "box_mass": [np.inf, -np.inf]}
    for _ in range(episodes):
        ts = env.reset()
        params = env.task.episode_parameters
        counts["obstacles"] += len(params["obstacles"])
        for key in ("wheel_friction", "box_mass"):
            counts[key] = [min(counts[key][0], params[key]), max(counts[key][1], params[key])]
        for _ in range(steps):
            action = [commands.uniform(s.minimum, s.maximum, size=s.shape) for s in specs]
            try:
                ts = env.step(action)
            except control.PhysicsError:
                counts["physics_errors"] += 1
                break
            counts["control_steps"] += 1
            finite = all(np.all(np.isfinite(v)) for obs in ts.observation for v in obs.values())
            if not finite or not np.all(np.isfinite(env.physics.data.qpos)):
                counts["nonfinite"] += 1
            if ts.last():
                counts["goal_reached"] += int(env.task.should_terminate_episode(env.physics))
                break
        for i, name in enumerate(WARNING_NAMES):
            counts["warnings"][name] += int(env.physics.data.warning[i].number)
        counts["episodes"] += 1
    return counts


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=100, help="number of randomized episodes")
    parser.add_argument("--steps", type=int, default=100, help="control steps per episode (0.1 s each)")
    parser.add_argument("--seed", type=int, default=0, help="seed of layouts, physics and commands")
    parser.add_argument("--preset", default="realistic", help="sensor noise preset")
    args = parser.parse_args(argv)
    try:
        if args.episodes < 1 or args.steps < 1:
            raise SystemExit("error: --episodes and --steps must be >= 1")
        start = time.perf_counter()
        c = run(args.episodes, args.steps, args.seed, args.preset)
    except SQKFError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    elapsed = time.perf_counter() - start
    warnings = {k: v for k, v in c["warnings"].items() if v}
    print(f"episodes {c['episodes']}, control steps {c['control_steps']} ({c['control_steps'] * 0.1:.0f} s "
          f"simulated) in {elapsed:.1f} s, preset {args.preset}, seed {args.seed}")
    print(f"  randomized: wheel friction {c['wheel_friction'][0]:.3f}..{c['wheel_friction'][1]:.3f}, "
          f"box mass {c['box_mass'][0]:.2f}..{c['box_mass'][1]:.2f} kg, {c['obstacles']} obstacles in all")
    print(f"  MuJoCo warnings {sum(c['warnings'].values())} {warnings or ''}".rstrip())
    print(f"  physics errors {c['physics_errors']}, non-finite steps {c['nonfinite']}, "
          f"goal reached {c['goal_reached']}")
    return 0 if not (warnings or c["physics_errors"] or c["nonfinite"]) else 1


if __name__ == "__main__":
    sys.exit(main())
