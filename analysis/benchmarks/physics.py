"""Benchmark: physics steps per second of the full testbed, with and without contacts.

Run with ``python -m analysis.benchmarks.physics``. The scene is the arena with two Pioneer 3-DX and a
Pioneer 3-AT pushing the box, a bin and a crate (the contact-rich case the MuJoCo world runs). The same scene
is timed again with contacts disabled (``mjDSBL_CONTACT``: the robots fall through the floor, so only the
dynamics and actuation remain), and once more with elliptic friction cones, to show what the options cost.
"""

from __future__ import annotations

import argparse
import math
import time

import mujoco
import numpy as np

from analysis.tools import model_calibration as calibrate
from models.compose import Placement, compose

OPTION_NAMES = {
    "integrator": mujoco.mjtIntegrator,
    "cone": mujoco.mjtCone,
    "solver": mujoco.mjtSolver,
}


def testbed_model() -> mujoco.MjModel:
    """Arena, box, two 3-DX and a 3-AT on the box's long face, a bin and a crate."""
    placements = [Placement("box", 0.0, 0.0, label="box")]
    for i, (robot, x) in enumerate(calibrate.PUSH_TEAMS[3]):
        y = -0.4 - calibrate.front_x(robot) - 0.01
        placements.append(Placement(robot, x, y, math.pi / 2, label=f"r{i}"))
    placements += [Placement("bin", 1.5, 1.8), Placement("crate", -1.6, 1.5, 0.3)]
    return compose(placements).compile()


def steps_per_second(model: mujoco.MjModel, steps: int, seed: int = 0) -> tuple[float, int]:
    """Steps per second over `steps` steps with the robots driving into the box; and the warnings raised."""
    data = mujoco.MjData(model)
    rng = np.random.default_rng(seed)
    lo, hi = model.actuator_ctrlrange.T
    data.ctrl[:] = 0.4 * hi  # all robots push the box
    mujoco.mj_step(model, data, nstep=50)  # settle contacts before timing
    start = time.perf_counter()
    for chunk in range(steps // 50):
        if chunk % 10 == 0:
            data.ctrl[:] = np.clip(0.4 * hi + rng.normal(0.0, 1.0, model.nu), lo, hi)
        mujoco.mj_step(model, data, nstep=50)
    elapsed = time.perf_counter() - start
    return (steps // 50) * 50 / elapsed, int(data.warning.number.sum())


def describe(model: mujoco.MjModel) -> str:
    opt = model.opt
    names = {key: enum(getattr(opt, key)).name for key, enum in OPTION_NAMES.items()}
    return (
        f"timestep {opt.timestep} s, integrator {names['integrator']}, solver {names['solver']}, "
        f"cone {names['cone']}, iterations {opt.iterations}, ls_iterations {opt.ls_iterations}"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10000, help="physics steps timed per run")
    parser.add_argument("--repeats", type=int, default=3, help="runs per case; the fastest is reported")
    args = parser.parse_args(argv)
    if args.steps < 50:
        parser.error(f"--steps must be at least 50, got {args.steps}")
    if args.repeats < 1:
        parser.error(f"--repeats must be at least 1, got {args.repeats}")

    def best(model: mujoco.MjModel) -> tuple[float, int]:
        runs = [steps_per_second(model, args.steps) for _ in range(args.repeats)]
        return max(r[0] for r in runs), max(r[1] for r in runs)

    model = testbed_model()
    print(f"scene: arena, box, 2 x Pioneer 3-DX, Pioneer 3-AT, bin, crate (nbody {model.nbody}, nv {model.nv})")
    print(f"options: {describe(model)}")
    print(f"best of {args.repeats} runs of {args.steps} steps per case")
    with_contacts, warn_contacts = best(model)
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    without, warn_without = best(model)
    model.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    model.opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    elliptic, warn_elliptic = best(model)
    realtime = 1.0 / model.opt.timestep
    print(
        f"with contacts:      {with_contacts:9.0f} steps/s ({with_contacts / realtime:6.1f}x real time), "
        f"warnings {warn_contacts}"
    )
    print(f"without contacts:   {without:9.0f} steps/s ({without / realtime:6.1f}x real time), warnings {warn_without}")
    print(f"ratio without / with contacts: {without / with_contacts:.2f}")
    print(
        f"elliptic cones:     {elliptic:9.0f} steps/s (pyramidal / elliptic {with_contacts / elliptic:.2f}), "
        f"warnings {warn_elliptic}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
