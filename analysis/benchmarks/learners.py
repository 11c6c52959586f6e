"""Benchmark: where a planar decision step's time goes, learner by learner, compiled against reference.

Run with ``python -m analysis.benchmarks.learners``. It records the transitions of `rounds` planar rounds
under random conflict-free actions once, then replays them into each learner (``act`` on the recorded state,
``learn`` on the recorded transition), so every learner sees the same states and rewards and the world's
cost is left out. Each learner is timed with its compiled per-step path and with the un-compiled reference
(``compiled=False``; team Q has one path only), interleaved, best of `repeats`, and the world
step is timed on the same machine in the same run. The ``state_action`` key is also timed with the Kalman key
window (``--kalman-keys 256``, an approximation), with the distance of its r_i from the exact filter's on the
same transitions. The exact filter's step grows as O(n²) with the n keys it has seen, so each filtered
learner's line gives its filters' key counts at the end: a training run that sees more keys than these
transitions (`sqkf bench planar` trains 2,000 rounds) pays more per step than this benchmark shows.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

from analysis.config import TrainConfig
from analysis.factory import build_world, learner_params
from sqkf import make_learner

#: (learner, key mode, Kalman key window) timed; the key mode and the window (`kalman_keys`, 0: the exact
#: filter) matter for sqkf only.
VARIANTS = (("sqkf", "state", 0), ("sqkf", "state_action", 0), ("sqkf", "state_action", 256),
            ("sequential_q", "state", 0), ("independent_q", "state", 0), ("independent_q_chang", "state", 0),
            ("team_q", "state", 0))
COMPILED = ("sqkf", "sequential_q", "independent_q", "independent_q_chang")


def record(rounds: int, seed: int = 0) -> tuple[Any, list[tuple[int, tuple[int, ...], float, int, bool]], float]:
    """The world, `rounds` rounds of transitions under random conflict-free actions, and the world's
    seconds per step (random action choice included)."""
    world = build_world(TrainConfig(rounds=1))
    rng = np.random.default_rng(seed)
    sets = world.spec.action_sets
    out = []
    t0 = time.perf_counter()
    for _ in range(rounds):
        s = world.reset(rng)
        while True:
            taken: list[int] = []
            for aset in sets:
                free = [a for a in aset if a not in taken]
                taken.append(free[int(rng.integers(len(free)))])
            res = world.step(tuple(taken))
            out.append((s, tuple(taken), res.reward, res.state, res.terminated))
            s = res.state
            if res.terminated or res.truncated:
                break
    return world, out, (time.perf_counter() - t0) / len(out)


def _learner(world: Any, learner: str, key_mode: str, compiled: bool, kalman_keys: int = 0) -> Any:
    params = learner_params(TrainConfig(rounds=1, learner=learner, key_mode=key_mode, kalman_keys=kalman_keys))
    if learner in COMPILED:
        params["compiled"] = compiled
    return make_learner(learner, world.spec, np.random.default_rng(1), **params)


def time_learner(world: Any, transitions: list[Any], learner: str, key_mode: str, compiled: bool,
                 kalman_keys: int = 0) -> tuple[float, list[int]]:
    """Seconds per step of one fresh learner's act + learn over `transitions`, and the keys its Kalman
    filters hold at the end (the block size the exact filter's O(n²) step scales with; empty without one)."""
    agent = _learner(world, learner, key_mode, compiled, kalman_keys)
    act, learn = agent.act, agent.learn
    t0 = time.perf_counter()
    for s, a, g, s2, term in transitions:
        act(s)
        learn(s, a, g, s2, term)
    dt = (time.perf_counter() - t0) / len(transitions)
    filters = getattr(agent.reward_model, "filters", [])
    return dt, [f.n_active - 1 for f in filters if hasattr(f, "n_active")]


def window_error(world: Any, transitions: list[Any], key_mode: str, kalman_keys: int) -> dict[str, float]:
    """How far the key window's r_i lie from the exact filter's on the same transitions: mean and largest
    |r_window − r_exact| over steps and robots, next to the mean |r_exact| for scale."""
    exact = _learner(world, "sqkf", key_mode, True)
    window = _learner(world, "sqkf", key_mode, True, kalman_keys)
    diff, scale = [], []
    for s, a, g, s2, term in transitions:
        r = exact.learn(s, a, g, s2, term).local_rewards
        diff.append(np.abs(window.learn(s, a, g, s2, term).local_rewards - r))
        scale.append(np.abs(r))
    d = np.asarray(diff)
    return {"mean": float(d.mean()), "max": float(d.max()), "scale": float(np.mean(scale))}


def run(rounds: int = 300, repeats: int = 3) -> dict[str, Any]:
    """Per-step times [s]: ``world`` and, per ``learner[key]``, ``compiled`` and ``reference`` (None where the
    learner has one path only)."""
    world, transitions, world_s = record(rounds)
    out: dict[str, Any] = {"steps": len(transitions), "world": world_s, "learners": {}}
    for learner, key_mode, keys in VARIANTS:
        best: dict[bool, float] = {}
        paths = (True, False) if learner in COMPILED else (True,)
        for _ in range(repeats):
            for compiled in paths:
                dt, seen = time_learner(world, transitions, learner, key_mode, compiled, keys)
                best[compiled] = min(best.get(compiled, dt), dt)
        label = TrainConfig(rounds=1, learner=learner, key_mode=key_mode, kalman_keys=keys).variant
        out["learners"][label] = {"compiled": best[True], "reference": best.get(False), "filter_keys": seen}
        if keys:
            out["learners"][label]["window_error"] = window_error(world, transitions, key_mode, keys)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=300, help="planar rounds recorded (default: 300)")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs per learner and path; best is kept")
    args = parser.parse_args(argv)
    if args.rounds < 1 or args.repeats < 1:
        parser.error(f"--rounds and --repeats must be integers >= 1, got {args.rounds} and {args.repeats}")
    r = run(args.rounds, args.repeats)
    print(f"learner alone on {r['steps']:,} recorded planar steps, best of {args.repeats} "
          f"(world step {r['world'] * 1e6:.1f} us, random actions included)")
    for label, t in r["learners"].items():
        ref = t["reference"]
        extra = (f"   reference {ref * 1e6:7.1f} us/step (x{ref / t['compiled']:.1f})" if ref is not None
                 else "   (one path)")
        keys = f"   (filter keys at the end: {', '.join(map(str, t['filter_keys']))})" if t["filter_keys"] else ""
        print(f"  {label:27s} compiled {t['compiled'] * 1e6:7.1f} us/step{extra}{keys}")
        if "window_error" in t:
            e = t["window_error"]
            print(f"  {'':27s} its r_i against the exact filter's: mean |diff| {e['mean']:.4f}, largest "
                  f"{e['max']:.3f} (mean |r_i| {e['scale']:.3f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
