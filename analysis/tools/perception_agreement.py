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
search's bound counts as failed and adds no comparisons. The ``sensed`` source, fed the same observations,
is compared beside it: its box comes from the lasers alone (the docked start, then face tracking), its
obstacles from the same laser logic, so the difference between the two rows is what the cameras add.
Neither source reads the simulator's box pose.
"""

from __future__ import annotations

import argparse
import time

import numpy as np  # noqa: E402

from tasks import state_encoding  # noqa: E402
from tasks.mujoco.decision_world import MujocoDecisionWorld  # noqa: E402
from tasks.mujoco.perception.state_source import BoxNotFoundError, PerceivedState  # noqa: E402
from tasks.mujoco.state_sources import PrivilegedState, SensedState  # noqa: E402


class _Tee:
    """The world's source: the perceived one, with the sensed one fed the same observations beside it."""

    def __init__(self, perceived: PerceivedState, sensed: SensedState):
        self.perceived, self.sensed = perceived, sensed

    def reset(self) -> None:
        self.perceived.reset()
        self.sensed.reset()

    def observe(self, observation, corrections=None) -> None:
        self.perceived.observe(observation, corrections)
        self.sensed.observe(observation, corrections)

    def box_pose(self) -> np.ndarray:
        return self.perceived.box_pose()

    def obstacles(self) -> np.ndarray:
        return self.perceived.obstacles()


def _encode(world: MujocoDecisionWorld, source) -> int:
    task = world.task
    return state_encoding.encode_world(source.box_pose(), world.goal, source.obstacles().tolist(),
                                       task.half_extents, task.sensing_radius)


def _states(world: MujocoDecisionWorld, tee: _Tee, truth: PrivilegedState) -> tuple[int, int, int]:
    """(perceived s, privileged s, sensed s) now."""
    return _encode(world, tee.perceived), _encode(world, truth), _encode(world, tee.sensed)


def run(rounds: int = 20, steps: int = 3, seed: int = 0, preset: str = "realistic", progress=print) -> dict:
    """Compare perceived and privileged states over ``rounds`` rounds; returns the counts."""
    world = MujocoDecisionWorld(preset=preset, state="sensed")
    source = PerceivedState(world.env)
    tee = _Tee(source, SensedState(world.env))
    world.source = tee
    truth = PrivilegedState(world.env)
    rng = np.random.default_rng(seed)
    n = len(world.task.robot_kinds)
    pairs: list[tuple[int, int, int]] = []
    failed = 0
    for r in range(rounds):
        t0 = time.perf_counter()
        try:
            world.reset(rng)
            pairs.append(_states(world, tee, truth))
            for _ in range(steps):
                actions = tuple(int(a) for a in rng.choice(6, size=n, replace=False))
                result = world.step(actions)
                pairs.append(_states(world, tee, truth))
                if result.terminated or result.truncated:
                    break
        except BoxNotFoundError:
            failed += 1
        progress(f"round {r + 1}/{rounds}: {len(pairs)} comparisons so far, {failed} failed rounds, "
                 f"{time.perf_counter() - t0:.0f} s")
    source.close()
    p = np.array(pairs, dtype=int).reshape(-1, 3)
    goal = p // state_encoding.N_OCCUPANCY
    occ = p % state_encoding.N_OCCUPANCY
    out = {"comparisons": len(p), "failed_rounds": failed, "rounds": rounds}
    for name, col in (("perceived", 0), ("sensed", 2)):
        missed = np.array([bin(int(t) & ~int(o)).count("1") for o, t in zip(occ[:, col], occ[:, 1])])
        extra = np.array([bin(int(o) & ~int(t)).count("1") for o, t in zip(occ[:, col], occ[:, 1])])
        out[name] = {"goal_sector": float(np.mean(goal[:, col] == goal[:, 1])),
                     "obstacle_sectors": float(np.mean(occ[:, col] == occ[:, 1])),
                     "state": float(np.mean(p[:, col] == p[:, 1])),
                     "missed_bits": int(missed.sum()), "extra_bits": int(extra.sum())}
    return out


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
    if not res["comparisons"]:
        return
    for name in ("perceived", "sensed"):
        r = res[name]
        print(f"{name:>9}: goal sector {r['goal_sector']:.1%}, obstacle sectors {r['obstacle_sectors']:.1%}, "
              f"whole state {r['state']:.1%} agree with privileged (goal: at least 95%); occupied sectors "
              f"missed {r['missed_bits']}, extra {r['extra_bits']}")


if __name__ == "__main__":
    main()
