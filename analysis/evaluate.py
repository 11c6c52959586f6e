"""Greedy evaluation of trained Q-tables in the planar world, and single-round rollouts for figures.

`sqkf evaluate RUN_DIR` loads ``RUN_DIR/qtables.npz`` (checked against the world's spec), plays
rounds with no exploration, with the greedy policy and with the paper's threshold-keep policy, and prints
success rate and steps for both. Both policies play the same layouts, the first `rounds` of the
evaluation stream ``LayoutStream(task, seed, "evaluation")``, which is disjoint from every training stream:
its layouts never occur in training.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sqkf.errors import ConfigError


@dataclass
class Rollout:
    """One round: the layout, the box pose after each step and the joint actions taken."""

    layout: Any
    poses: list[tuple[float, float, float]]
    actions: list[tuple[int, ...]]
    rewards: list[float]
    success: bool


def play_round(world: Any, policy: Any, rng: np.random.Generator, layout: Any = None) -> Rollout:
    """One round of `policy` (greedy or threshold-keep) in `world`, from `layout` (drawn from `rng` if None)."""
    state = world.reset(rng, layout)
    poses = [tuple(world.box_pose)]
    actions: list[tuple[int, ...]] = []
    rewards: list[float] = []
    last = None
    if hasattr(policy, "reset"):
        policy.reset()
    while True:
        decision = policy.act(state, last) if hasattr(policy, "threshold") else policy.act(state)
        result = world.step(decision.actions)
        poses.append(tuple(float(v) for v in result.info["box_pose"]))
        actions.append(tuple(result.info.get("actions", decision.actions)))
        rewards.append(result.reward)
        last = result.reward
        state = result.state
        if result.terminated or result.truncated:
            return Rollout(world.layout, poses, actions, rewards, bool(result.info["success"]))


def evaluate(qtables: str | Path, rounds: int = 200, seed: int = 10_000, threshold: float = 0.0,
             config: Any = None) -> dict[str, dict[str, float]]:
    """Success rate and mean steps of the greedy and the threshold-keep policy over `rounds` rounds.

    The layouts come from the evaluation stream of `seed`, which no training run draws from; the world's
    own noise from ``numpy.random.default_rng(seed)``.
    """
    from analysis.config import TrainConfig, config_from_dict
    from analysis.factory import build_world
    from sqkf import GreedyPolicy, ThresholdKeepPolicy
    from tasks.layout import LayoutStream

    path = Path(qtables)
    if path.is_dir():
        path = path / "qtables.npz"
    if not path.is_file():
        raise ConfigError(f"no Q-table file at {str(path)!r}; pass a run directory or a qtables.npz file")
    if rounds < 1:
        raise ConfigError(f"rounds must be >= 1, got {rounds}")
    if seed < 0:
        raise ConfigError(f"seed must be >= 0, got {seed}")
    if config is None:  # the world the tables were trained in, as recorded in the file's header
        from sqkf import load_q_tables

        saved = load_q_tables(path).header.get("metadata", {}).get("config")
        config = config_from_dict(saved, source=str(path)) if isinstance(saved, dict) else TrainConfig()
    world = build_world(config)
    greedy = GreedyPolicy.from_file(str(path), world.spec)
    layouts = LayoutStream(config.task, seed, "evaluation").take(rounds)
    out = {}
    for name, policy in (("greedy", greedy), ("threshold_keep", ThresholdKeepPolicy(greedy, threshold))):
        rng = np.random.default_rng(seed)
        results = [play_round(world, policy, rng, layout) for layout in layouts]
        out[name] = {"success_rate": float(np.mean([r.success for r in results])),
                     "mean_steps": float(np.mean([len(r.actions) for r in results])),
                     "action_changes_per_round": float(np.mean(
                         [sum(a != b for a, b in zip(r.actions, r.actions[1:])) for r in results]))}
    return out
