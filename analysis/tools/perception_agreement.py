"""How often does the perceived world state equal the privileged one? (issue 11, acceptance 3)

``python -m analysis.tools.perception_agreement`` runs ``--rounds`` randomized rounds (default 20) of the
decision-level MuJoCo world (``tasks.mujoco.decision_world``) with the ``realistic`` preset and the
``perceived`` state source (``tasks.mujoco.perception.state_source.PerceivedState``, put in place of the
world's source), the robots dead-reckoning. Each round starts from a random layout and runs ``--steps``
decision steps (default 3) of random conflict-free pushing locations. At the round's start and after
each step, the state the robots perceive (box pose from their cameras and lasers, obstacles from their
laser returns) is compared with the privileged state of the same moment (the simulated box pose and every
obstacle of the layout), both through ``tasks.state_encoding``: the goal sector, the obstacle-occupancy
bits, and the whole state s, each counted separately. A round in which nobody finds the box within the
search's bound counts as failed and adds no comparisons.
"""

from __future__ import annotations

import argparse
import os
import time

if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from tasks import state_encoding  # noqa: E402
from tasks.mujoco.decision_world import MujocoDecisionWorld  # noqa: E402
from tasks.mujoco.perception.state_source import BoxNotFoundError, PerceivedState  # noqa: E402
from tasks.mujoco.state_sources import PrivilegedState  # noqa: E402


def _states(world: MujocoDecisionWorld, source: PerceivedState, truth: PrivilegedState) -> tuple[int, int]:
    """(perceived s, privileged s) now."""
    task = world.task
    a, b = task.half_extents
    goal = world.goal
    perceived = state_encoding.encode_world(source.box_pose(), goal, source.obstacles().tolist(), (a, b),
                                            task.sensing_radius)
    privileged = state_encoding.encode_world(truth.box_pose(), goal, truth.obstacles().tolist(), (a, b),
                                             task.sensing_radius)
    return perceived, privileged


def run(rounds: int = 20, steps: int = 3, seed: int = 0, preset: str = "realistic", progress=print) -> dict:
    """Compare perceived and privileged states over ``rounds`` rounds; returns the counts."""
    world = MujocoDecisionWorld(preset=preset, state="sensed")
    source = PerceivedState(world.env)
    world.source = source
    truth = PrivilegedState(world.env)
    rng = np.random.default_rng(seed)
    n = len(world.task.robot_kinds)
    pairs: list[tuple[int, int]] = []
    failed = 0
    for r in range(rounds):
        t0 = time.perf_counter()
        try:
            world.reset(rng)
            pairs.append(_states(world, source, truth))
            for _ in range(steps):
                actions = tuple(int(a) for a in rng.choice(6, size=n, replace=False))
                result = world.step(actions)
                pairs.append(_states(world, source, truth))
                if result.terminated or result.truncated:
                    break
        except BoxNotFoundError:
            failed += 1
        progress(f"round {r + 1}/{rounds}: {len(pairs)} comparisons so far, {failed} failed rounds, "
                 f"{time.perf_counter() - t0:.0f} s")
    source.close()
    p = np.array(pairs, dtype=int).reshape(-1, 2)
    goal = p // state_encoding.N_OCCUPANCY
    occ = p % state_encoding.N_OCCUPANCY
    return {"comparisons": len(p), "failed_rounds": failed, "rounds": rounds,
            "goal_sector": float(np.mean(goal[:, 0] == goal[:, 1])) if len(p) else float("nan"),
            "obstacle_sectors": float(np.mean(occ[:, 0] == occ[:, 1])) if len(p) else float("nan"),
            "state": float(np.mean(p[:, 0] == p[:, 1])) if len(p) else float("nan")}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=20, help="randomized rounds (default 20)")
    parser.add_argument("--steps", type=int, default=3, help="decision steps per round (default 3)")
    parser.add_argument("--seed", type=int, default=0, help="run seed (default 0)")
    parser.add_argument("--preset", default="realistic", help="sensor noise preset (default realistic)")
    args = parser.parse_args(argv)
    res = run(args.rounds, args.steps, args.seed, args.preset)
    print(f"{res['rounds']} rounds ({res['failed_rounds']} failed: box not found), {res['comparisons']} states "
          f"compared, preset {args.preset}")
    print(f"goal sector agrees:      {res['goal_sector']:.1%}")
    print(f"obstacle sectors agree:  {res['obstacle_sectors']:.1%}")
    print(f"whole state agrees:      {res['state']:.1%}  (goal: at least 95%)")


if __name__ == "__main__":
    main()
