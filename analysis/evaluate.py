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


# --------------------------------------------------------------------------- the MuJoCo world: the paper's experiment

MUJOCO_POLICIES = ("threshold", "greedy")
"""Policies of ``sqkf evaluate --world mujoco``: the paper's threshold-keep rule (default) or greedy."""

TRIAL_FIELDS = ("trial", "success", "completion_time_s", "decisions", "action_switches", "robot_robot",
                "robot_box", "robot_obstacle", "push_robot_robot", "box_collisions", "localization_error_m",
                "heading_error_deg",
                "start_goal_distance_m", "goal_distance_m", "failure", "wall_time_s")
"""Columns of ``trials.csv``: per trial, the paper's measures (times in simulated seconds but wall_time_s);
``failure`` is empty or why the round was ended (``box_not_found``)."""

DECISION_FIELDS = ("trial", "step", "actions", "reward", "duration_s", "time_s", "box_x", "box_y", "box_yaw",
                   "goal_distance_m", "collision", "moved", "pushed_at", "fell_back", "known_obstacles", "failure")
"""Columns of ``decisions.csv`` (the data of the paper's Fig. 3): each decision and the box pose after it;
``pushed_at`` is where each robot pushed from (its chosen location unless ``fell_back``: no room or no way there)."""


def experiment_task(task: Any) -> Any:
    """The paper's experiment layout rules: exactly one obstacle, on the box's path to the goal."""
    import dataclasses

    return dataclasses.replace(task, obstacle_count_range=(1, 1), path_obstacle_probability=1.0)


def check_trial_settings(trials: int, state: str, preset: str, seed: int) -> None:
    """Check the settings every MuJoCo experiment run takes: trial count, state source, noise preset, seed.

    Raises:
        ConfigError: one line, what was wrong and what is accepted.
    """
    from analysis.config import NOISE_PRESETS, STATE_SOURCES

    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise ConfigError(f"--trials must be an integer >= 1, got {trials!r}")
    if state not in STATE_SOURCES:
        raise ConfigError(f"unknown state source {state!r}; accepted: {', '.join(STATE_SOURCES)}")
    if preset not in NOISE_PRESETS:
        raise ConfigError(f"unknown noise preset {preset!r}; accepted: {', '.join(NOISE_PRESETS)}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"--seed must be an integer >= 0, got {seed!r}")


def _check_mujoco_args(qtables: str | Path, out: str | Path, trials: int, policy: str, state: str, preset: str,
                       seed: int, record: str | Path | None = None, record_trial: int = 0) -> Path:
    """The Q-table file of `qtables`, after every argument has been checked (nothing is written before)."""
    from analysis.io.recording import check_new_recording

    path = Path(qtables)
    if not path.exists():
        raise ConfigError(f"no run directory or Q-table file at {str(path)!r}")
    if path.is_dir():
        path = path / "qtables.npz"
    if not path.is_file():
        raise ConfigError(f"no Q-table file at {str(path)!r}; pass a run directory of `sqkf train` or a qtables.npz")
    if policy not in MUJOCO_POLICIES:
        raise ConfigError(f"unknown policy {policy!r}; accepted: {', '.join(MUJOCO_POLICIES)}")
    check_trial_settings(trials, state, preset, seed)
    if record is not None:
        check_new_recording(record)
        if isinstance(record_trial, bool) or not isinstance(record_trial, int) or not 0 <= record_trial < trials:
            raise ConfigError(f"--record-trial must be an integer in 0..{trials - 1} (a trial of --trials "
                              f"{trials}), got {record_trial!r}")
    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ConfigError(f"output directory {str(out)!r} already exists and is not empty; choose another --out")
    return path


def mujoco_trial(world: Any, policy: Any, rng: np.random.Generator, layout: Any, trial: int,
                 threshold_keep: bool, recording: Any = None) -> tuple[dict, list[dict], list[tuple]]:
    """One trial in the MuJoCo world: its row of ``trials.csv``, its decisions and its box path (t, x, y, yaw).

    `recording`: an ``analysis.io.mujoco_recording.MujocoRoundRecorder`` that records the trial as it goes
    (each decision with ``kept`` under the threshold-keep rule), or None.
    """
    import time

    start = time.perf_counter()
    state = world.reset(rng, layout)
    if hasattr(policy, "reset"):
        policy.reset()
    if recording is not None:
        recording.start(state)
    last, previous, switches = None, None, 0
    contacts = {"robot_robot": 0, "robot_box": 0, "robot_obstacle": 0, "push_robot_robot": 0}
    decisions: list[dict] = []
    path = [(trial, 0.0, *world.box_pose)]
    d_start = float(np.hypot(world.box_pose[0] - world.goal[0], world.box_pose[1] - world.goal[1]))
    collisions, t = 0, 0.0
    while True:
        decision = policy.act(state, last) if threshold_keep else policy.act(state)
        if recording is not None:
            extra = {"kept": previous is not None and last >= policy.threshold} if threshold_keep else {}
            recording.decision(len(decisions), state, decision, getattr(policy, "base", policy), **extra)
        result = world.step(decision.actions)
        if recording is not None:
            recording.result(result)
        info = result.info
        if previous is not None:
            switches += sum(a != b for a, b in zip(info["actions"], previous))
        previous, last, state = info["actions"], result.reward, result.state
        for kind in contacts:
            contacts[kind] += info["approach_contacts"][kind]
        collisions += int(info["collision"])
        step_start, t = t, t + info["duration"]
        k = len(info["box_path"])
        path += [(trial, step_start + (j + 1) * info["duration"] / k, *p) for j, p in enumerate(info["box_path"])]
        x, y, yaw = info["box_pose"]
        decisions.append({"trial": trial, "step": info["step"], "actions": " ".join(map(str, info["actions"])),
                          "reward": result.reward, "duration_s": info["duration"], "time_s": t, "box_x": x,
                          "box_y": y, "box_yaw": yaw, "goal_distance_m": info["goal_distance"],
                          "collision": int(info["collision"]), "moved": " ".join(str(int(m)) for m in info["moved"]),
                          "pushed_at": " ".join(map(str, info["pushed_at"])),
                          "fell_back": " ".join(str(int(f)) for f in info["fell_back"]),
                          "known_obstacles": len(info["known_obstacles"]), "failure": info["failure"] or ""})
        if result.terminated or result.truncated:
            break
    row = {"trial": trial, "success": int(info["success"]), "completion_time_s": t, "decisions": len(decisions),
           "action_switches": switches, **contacts, "box_collisions": collisions,
           "localization_error_m": float(np.mean(info["localization_error"])),
           "heading_error_deg": float(np.degrees(np.mean(info["heading_error"]))),
           "start_goal_distance_m": d_start, "goal_distance_m": info["goal_distance"],
           "failure": info["failure"] or "", "wall_time_s": time.perf_counter() - start}
    return row, decisions, path


def evaluate_mujoco(qtables: str | Path, out: str | Path, trials: int = 15, policy: str = "threshold",
                    state: str = "sensed", preset: str = "realistic", seed: int = 10_000, threshold: float = 0.0,
                    wheel_friction: float = 0.0, max_steps: int = 0, progress: bool = False,
                    record: str | Path | None = None, record_trial: int = 0) -> dict[str, Any]:
    """The paper's experiment: planar-trained (or fine-tuned) Q-tables carried out by the robots in physics.

    Each trial starts from the next layout of the evaluation stream of `seed` under :func:`experiment_task`
    (one obstacle on the path; with the ``sensed`` state it is unknown until a laser sees it); `max_steps` > 0
    caps the decisions per trial below the task's own cap (for short studies). Writes
    ``trials.csv``, ``decisions.csv`` (Fig. 3 data) and ``box_path.csv`` into `out` after every trial, and
    ``summary.json`` at the end.

    `record`: a new ``.mcap`` file that receives trial `record_trial` (0-based; default the first), recorded
    as it is played (``analysis.io.mujoco_recording``); the other trials are not recorded, and recording
    changes none of the trials' numbers.

    Raises:
        ConfigError: a missing run directory, ``trials < 1``, an unknown policy, state or preset, a used
            `out`, a `record` path that is not a new ``.mcap`` file in an existing folder, or a
            `record_trial` outside the trials; QTableFileError: tables of another state encoding, action
            set or task. Nothing is written.
    """
    import dataclasses
    import json

    from analysis.config import TrainConfig, config_from_dict
    from analysis.factory import build_mujoco_world
    from sqkf import GreedyPolicy, ThresholdKeepPolicy, load_q_tables
    from sqkf.atomic import atomic_write_text
    from tasks.layout import LayoutStream

    path = _check_mujoco_args(qtables, out, trials, policy, state, preset, seed, record, record_trial)
    saved = load_q_tables(path).header.get("metadata", {}).get("config")
    config = config_from_dict(saved, source=str(path)) if isinstance(saved, dict) else TrainConfig()
    settings = dataclasses.replace(config.mujoco, state=state, preset=preset, wheel_friction=float(wheel_friction))
    task = experiment_task(config.task)
    if max_steps:
        task = dataclasses.replace(task, max_decision_steps=int(max_steps))
    greedy = GreedyPolicy.from_file(str(path), task.spec)  # checks encoding, action sets and Ω first
    chosen = ThresholdKeepPolicy(greedy, threshold) if policy == "threshold" else greedy
    world = build_mujoco_world(task, settings)
    layouts = LayoutStream(task, seed, "evaluation").take(trials)
    rng = np.random.default_rng(seed)
    rows, decisions, paths = [], [], []
    arguments = {"qtables": str(path), "trials": trials, "policy": policy, "state": state, "preset": preset,
                 "seed": seed, "threshold": threshold, "wheel_friction": wheel_friction, "max_steps": max_steps,
                 "record_trial": record_trial}
    for k, layout in enumerate(layouts):
        if record is not None and k == record_trial:
            row, steps, box_path = _recorded_trial(world, chosen, rng, layout, k, policy == "threshold", record,
                                                   {"evaluate": arguments, "train": config.to_dict()}, seed)
        else:
            row, steps, box_path = mujoco_trial(world, chosen, rng, layout, k, policy == "threshold")
        rows.append(row)
        decisions += steps
        paths += box_path
        _write_tables(Path(out), rows, decisions, paths)  # after every trial: a killed run keeps its trials
        if progress:
            import sys

            print(f"trial {k}: " + ", ".join(f"{n} {row[n]:.3g}" if isinstance(row[n], float) else f"{n} {row[n]}"
                                             for n in TRIAL_FIELDS[1:]), file=sys.stderr)
    summary = _summary(rows, policy, state, preset, seed, threshold, str(path))
    atomic_write_text(Path(out) / "summary.json", json.dumps(summary, indent=2) + "\n")
    return summary


def _recorded_trial(world: Any, policy: Any, rng: np.random.Generator, layout: Any, trial: int,
                    threshold_keep: bool, record: str | Path, meta: dict[str, Any], seed: int
                    ) -> tuple[dict, list[dict], list[tuple]]:
    """:func:`mujoco_trial`, recorded into the new MCAP file `record` as it is played."""
    from analysis.io.mujoco_recording import MujocoRoundRecorder, recording_metadata
    from analysis.io.recording import Recorder

    with Recorder(record, config=recording_metadata(world, trial=trial, **meta), seed=seed) as rec:
        recording = MujocoRoundRecorder(world, rec)
        try:
            return mujoco_trial(world, policy, rng, layout, trial, threshold_keep, recording)
        finally:
            recording.stop()


def _summary(rows: list[dict], policy: str, state: str, preset: str, seed: int, threshold: float,
             qtables: str) -> dict[str, Any]:
    ok = [r for r in rows if r["success"]]
    times = [r["completion_time_s"] for r in ok]
    return {"qtables": qtables, "policy": policy, "state": state, "preset": preset, "seed": seed,
            "threshold": threshold, "trials": len(rows), "successes": len(ok),
            "completion_time_s": {"min": min(times, default=None), "max": max(times, default=None),
                                  "mean": float(np.mean(times)) if times else None},  # None: no success
            "decisions": int(sum(r["decisions"] for r in rows)),
            "action_switches": int(sum(r["action_switches"] for r in rows)),
            "approach_collisions": {k: int(sum(r[k] for r in rows)) for k in ("robot_robot", "robot_box",
                                                                             "robot_obstacle")},
            "push_robot_robot": int(sum(r["push_robot_robot"] for r in rows)),
            "box_collisions": int(sum(r["box_collisions"] for r in rows)),
            "mean_localization_error_m": float(np.mean([r["localization_error_m"] for r in rows])),
            "wall_time_s": float(sum(r["wall_time_s"] for r in rows))}


def _write_tables(out: Path, rows: list[dict], decisions: list[dict], paths: list[tuple]) -> None:
    """``trials.csv``, ``decisions.csv`` and ``box_path.csv`` of the trials so far, each written atomically."""
    import csv
    import io

    from sqkf.atomic import atomic_write_text

    out.mkdir(parents=True, exist_ok=True)
    for name, fields, data in (("trials.csv", TRIAL_FIELDS, rows), ("decisions.csv", DECISION_FIELDS, decisions)):
        buf = io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=fields)
        writer.writeheader()
        writer.writerows(data)
        atomic_write_text(out / name, buf.getvalue())
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(("trial", "time_s", "box_x", "box_y", "box_yaw"))
    writer.writerows(paths)
    atomic_write_text(out / "box_path.csv", buf.getvalue())
