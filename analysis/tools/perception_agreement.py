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
Neither source reads the simulator's box pose. ``--causes`` also prints what each differing obstacle
sector came from (``_causes``, from ground truth: this tool is analysis), and how often the obstacle
sectors agree but for obstacles that no robot's laser has hit yet (which the privileged state knows
from the start and a robot cannot). The robots plan their approaches on the perceived obstacles, so the
tool also prints the steps' approach contacts (robot–robot, robot–box before pushing, robot–obstacle,
``tasks.mujoco.contacts``): a map that dropped a real obstacle shows there.

**Two numbers, two targets.** The privileged state knows every obstacle within the sensing radius of the
box from the round's start; the robots know an obstacle only once a laser return has landed on it (the
paper's robots sense within 1.5 m and share what they see). So the strict agreement mixes two things:
what the robots could not know yet, and what perception got wrong. The tool keeps both numbers:

- **strict** (``obstacle_sectors``): the sensed or perceived bits against the privileged ones. It is what
  the learner gets, issue 11 states its 95 % goal on it, and it is never dropped. It cannot reach 100 %
  by design: a state whose in-range obstacle no laser has reached yet differs.
- **excused** (``obstacle_sectors_but_unsensed``): a state also counts as agreeing when every difference is
  an obstacle that no robot's laser return has hit yet this round (``_Tee.hit``: the returns placed from
  the robots' true poses, within 5 cm of the obstacle's footprint circle). This is the honest target for
  the perception itself: a perfect perception reaches 100 % on it, and a phantom, a misplaced disc, or an
  obstacle that a laser hit and the map then lost ("sensed, not kept") all still count against it. The
  95 % is reported against both; the strict one is the issue's.
"""

from __future__ import annotations

import math
import time
from collections import Counter

import numpy as np  # noqa: E402

from analysis.subcommand import OneLineParser  # noqa: E402
from tasks import state_encoding  # noqa: E402
from tasks.mujoco import preset_names  # noqa: E402
from tasks.mujoco.decision_world import MujocoDecisionWorld  # noqa: E402
from tasks.mujoco.perception.obstacle_map import points_to_world  # noqa: E402
from tasks.mujoco.perception.state_source import BoxNotFoundError, PerceivedState  # noqa: E402
from tasks.mujoco.state_sources import PrivilegedState, SensedState  # noqa: E402

#: A return this close to an obstacle's footprint circle hit it (a crate's sides lie inside the circle) [m].
_HIT = 0.05


class _Tee:
    """The world's source: the perceived one, with the sensed one fed the same observations beside it; it
    also notes which of the layout's obstacles some robot's laser has hit so far this round (ground truth:
    the returns placed from the robots' true poses, analysis only)."""

    def __init__(self, perceived: PerceivedState, sensed: SensedState):
        self.perceived, self.sensed = perceived, sensed
        self.hit: set[int] = set()

    def reset(self) -> None:
        self.perceived.reset()
        self.sensed.reset()
        self.hit = set()

    def observe(self, observation, corrections=None) -> None:
        self.perceived.observe(observation, corrections)
        self.sensed.observe(observation, corrections)
        self._note_hits(observation)

    def _note_hits(self, observation) -> None:
        """Add the obstacles that this step's returns land on (within ``_HIT`` of their footprint circle)."""
        env = self.sensed.env
        placed = env.task.episode_parameters.get("obstacles", [])
        if len(self.hit) == len(placed):
            return
        true = env.task.true_poses(env.physics)
        for laser, obs, pose in zip(self.sensed.lasers, observation, true):
            hits = points_to_world(laser.points(np.asarray(obs["laser"], dtype=float))[0], pose)
            for k, (_, x, y, r) in enumerate(placed):
                if k not in self.hit and len(hits) and np.min(np.hypot(hits[:, 0] - x, hits[:, 1] - y)) <= r + _HIT:
                    self.hit.add(k)

    def box_pose(self) -> np.ndarray:
        return self.perceived.box_pose()

    def obstacles(self) -> np.ndarray:
        return self.perceived.obstacles()


def _sector_discs(box, discs, half_extents, radius) -> dict[int, list]:
    """The discs (k, 3) that set each occupancy bit of a box at ``box``."""
    out: dict[int, list] = {}
    for d in discs:
        bits = state_encoding.encode_world(box, (box[0] + 1.0, box[1]), [tuple(d)], half_extents, radius)
        bits %= state_encoding.N_OCCUPANCY
        for k in range(state_encoding.N_SECTORS):
            if bits & (1 << k):
                out.setdefault(k, []).append(np.asarray(d, dtype=float))
    return out


def _rectangle_distance(point, box, half_extents) -> float:
    c, s = math.cos(box[2]), math.sin(box[2])
    dx, dy = point[0] - box[0], point[1] - box[1]
    bx, by = c * dx + s * dy, -s * dx + c * dy
    return math.hypot(max(abs(bx) - half_extents[0], 0.0), max(abs(by) - half_extents[1], 0.0))


def _causes(world: MujocoDecisionWorld, source, truth: PrivilegedState, hit: set[int] | None = None) -> Counter:
    """Why the source's occupancy bits differ from the privileged ones (analysis only: reads ground truth).

    An extra bit is counted once per disc that sets it, by what the disc lies at: a true obstacle (its
    disc, place or size sets another sector or reaches into range: "boundary"), the box, a robot, a wall,
    or nothing. A missed bit is counted per true obstacle that sets it: one the source knows of elsewhere
    ("boundary"), one that no robot's laser has hit yet ("never sensed"; ``hit``: the indices of the
    layout's obstacles some return has hit, None: all of them unhit), or one that a laser hit but that the
    source has not kept ("sensed, not kept": the map dropped or explained its returns)."""
    task = world.task
    half, radius = task.half_extents, task.sensing_radius
    box, true_box = source.box_pose(), truth.box_pose()
    mine = _sector_discs(box, source.obstacles(), half, radius)
    real = _sector_discs(true_box, truth.obstacles(), half, radius)
    obstacles, robots = truth.obstacles(), world.env.task.true_poses(world.env.physics)
    arena = task.arena_size / 2
    out: Counter = Counter()
    for k in set(mine) - set(real):
        for x, y, r in mine[k]:
            if any(math.hypot(x - ox, y - oy) <= r + orad + 0.1 for ox, oy, orad in obstacles):
                out["extra: a true obstacle (boundary)"] += 1
            elif _rectangle_distance((x, y), true_box, half) <= 0.35:
                out["extra: the box"] += 1
            elif min(math.hypot(x - px, y - py) for px, py, _ in robots) <= 0.5:
                out["extra: a robot"] += 1
            elif arena - max(abs(x), abs(y)) <= 0.35:
                out["extra: a wall"] += 1
            else:
                out["extra: nothing"] += 1
    known = source.obstacles()
    for k in set(real) - set(mine):
        for ox, oy, orad in real[k]:
            near = any(math.hypot(x - ox, y - oy) <= r + orad + 0.1 for x, y, r in known)
            index = int(np.argmin([math.hypot(ox - x, oy - y) for x, y, _ in obstacles]))
            if near:
                out["missed: known elsewhere (boundary)"] += 1
            elif hit is not None and index in hit:
                out["missed: sensed, not kept"] += 1
            else:
                out["missed: never sensed"] += 1
    return out


def _encode(world: MujocoDecisionWorld, source) -> int:
    task = world.task
    return state_encoding.encode_world(source.box_pose(), world.goal, source.obstacles().tolist(),
                                       task.half_extents, task.sensing_radius)


def _states(world: MujocoDecisionWorld, tee: _Tee, truth: PrivilegedState) -> tuple[int, int, int]:
    """(perceived s, privileged s, sensed s) now."""
    return _encode(world, tee.perceived), _encode(world, truth), _encode(world, tee.sensed)


def run(rounds: int = 20, steps: int = 3, seed: int = 0, preset: str = "realistic", progress=print) -> dict:
    """Compare perceived and privileged states over ``rounds`` rounds; returns the counts, with the
    causes of the obstacle-sector differences (``_causes``) per source."""
    world = MujocoDecisionWorld(preset=preset, state="sensed")
    source = PerceivedState(world.env)
    tee = _Tee(source, SensedState(world.env))
    world.source = tee
    truth = PrivilegedState(world.env)
    rng = np.random.default_rng(seed)
    n = len(world.task.robot_kinds)
    pairs: list[tuple[int, int, int]] = []
    causes = {"perceived": Counter(), "sensed": Counter()}
    unsensed_only = {"perceived": 0, "sensed": 0}  # states that differ by never-sensed obstacles alone
    failed = 0
    contacts: Counter = Counter()  # approach contacts of the steps (the planner drives on the perceived map)

    def compare() -> None:
        pairs.append(_states(world, tee, truth))
        for name, source in (("perceived", tee.perceived), ("sensed", tee.sensed)):
            found = _causes(world, source, truth, tee.hit)
            causes[name].update(found)
            unsensed_only[name] += bool(found) and set(found) == {"missed: never sensed"}

    for r in range(rounds):
        t0 = time.perf_counter()
        try:
            world.reset(rng)
            compare()
            for _ in range(steps):
                actions = tuple(int(a) for a in rng.choice(6, size=n, replace=False))
                result = world.step(actions)
                contacts.update(result.info.get("approach_contacts", {}))
                compare()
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
    out = {"comparisons": len(p), "failed_rounds": failed, "rounds": rounds,
           "approach_contacts": {k: int(contacts[k]) for k in ("robot_robot", "robot_box", "robot_obstacle")}}
    for name, col in (("perceived", 0), ("sensed", 2)):
        missed = np.array([bin(int(t) & ~int(o)).count("1") for o, t in zip(occ[:, col], occ[:, 1])])
        extra = np.array([bin(int(o) & ~int(t)).count("1") for o, t in zip(occ[:, col], occ[:, 1])])
        out[name] = {"goal_sector": float(np.mean(goal[:, col] == goal[:, 1])),
                     "obstacle_sectors": float(np.mean(occ[:, col] == occ[:, 1])),
                     "state": float(np.mean(p[:, col] == p[:, 1])),
                     "missed_bits": int(missed.sum()), "extra_bits": int(extra.sum()),
                     "causes": dict(causes[name].most_common()),
                     "obstacle_sectors_but_unsensed": float(np.mean(occ[:, col] == occ[:, 1]))
                     + unsensed_only[name] / max(len(p), 1)}
    return out


def main(argv=None) -> None:
    parser = OneLineParser(prog="python -m analysis.tools.perception_agreement",
                           description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=20, help="randomized rounds (default 20)")
    parser.add_argument("--steps", type=int, default=3, help="decision steps per round (default 3)")
    parser.add_argument("--seed", type=int, default=0, help="run seed (default 0)")
    parser.add_argument("--preset", default="realistic", help="sensor noise preset (default realistic)")
    parser.add_argument("--causes", action="store_true",
                        help="also print what each differing obstacle sector came from (ground truth)")
    args = parser.parse_args(argv)
    if args.rounds < 1:
        parser.error(f"--rounds must be at least 1, got {args.rounds}")
    if args.steps < 0:
        parser.error(f"--steps must be at least 0, got {args.steps}")
    if args.preset not in preset_names():
        parser.error(f"unknown --preset {args.preset!r}; accepted: {', '.join(preset_names())}")
    res = run(args.rounds, args.steps, args.seed, args.preset)
    print(f"{res['rounds']} rounds ({res['failed_rounds']} failed: box not found), {res['comparisons']} states "
          f"compared, preset {args.preset}")
    print("approach contacts (robots driving on the perceived map): "
          + ", ".join(f"{k.replace('_', '–')} {v}" for k, v in res["approach_contacts"].items()))
    if not res["comparisons"]:
        return
    for name in ("perceived", "sensed"):
        r = res[name]
        print(f"{name:>9}: goal sector {r['goal_sector']:.1%}, obstacle sectors {r['obstacle_sectors']:.1%}, "
              f"whole state {r['state']:.1%} agree with privileged (goal: at least 95%); occupied sectors "
              f"missed {r['missed_bits']}, extra {r['extra_bits']}")
        if args.causes:
            print(f"           obstacle sectors agree but for obstacles no robot's laser has hit yet (excused; the "
                  f"strict number is above): {r['obstacle_sectors_but_unsensed']:.1%}")
            print("           " + "; ".join(f"{k} {v}" for k, v in r["causes"].items()))


if __name__ == "__main__":
    main()
