"""docs/results/v0_1_1.toml: the 0.1.1 planar training defaults, set back on the current code."""

import csv
import itertools
import json
import tomllib
from pathlib import Path

import numpy as np

from analysis.config import TrainConfig, flatten, leaves, load_config_file, make_config
from analysis.factory import build_world
from sqkf import load_q_tables
from tasks.layout import Layout
from tests.analysis.test_cli import sqkf

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "docs" / "results" / "v0_1_1.toml"

#: The 0.1.1 value of every setting that affects planar training (analysis/config.py and tasks/ at commit
#: 83632c3; the file names each of them, so that a later change of a default leaves its runs unchanged).
OLD_VALUES = {
    "learning_rate": 0.2, "discount": 0.9, "tau0": 0.99, "tau_decay": 0.999, "tau_min": 0.01,
    "noise_window": 250, "kalman_keys": 0, "chang_sigma2": 0.1, "trace_steps": 2000,
    "bootstrap": "all_tuples",  # reachable since 0.2.0
    "eval_every": 0,  # periodic evaluation came in 0.2.0; it leaves training unchanged
    "task.state_encoding": "goal8_obstacle8",  # goal8_obstacle8_near1 since 0.2.0
    "task.arena_size": 8.0, "task.box_length": 1.2, "task.box_width": 0.8, "task.long_face_offset": 0.3,
    "task.goal_radius": 0.3, "task.sensing_radius": 1.5, "task.min_start_goal_distance": 3.0,
    "task.wall_clearance": 0.3,
    "task.robot_clearance": 0.3,  # 0.7 since 0.2.0; 0.1.1 used wall_clearance in its place
    "task.obstacle_count_range": (1, 4), "task.path_obstacle_probability": 0.5,
    "task.robot_kinds": ("p3at", "p3dx", "p3dx"), "task.max_decision_steps": 100,
    "task.stall_window": 10, "task.stall_distance": 0.01, "task.stall_rotation": 0.02,
    "task.reward_weights.progress": 3.0, "task.reward_weights.rotation": 0.5,
    "task.reward_weights.collision": 1.0, "task.reward_weights.goal": 10.0, "task.reward_weights.time": 0.1,
    "task.reward_weights.stall": 2.0,
    # Calibrated to the MuJoCo models in 0.2.0 (78.3 N, 32.2 N, 12 kg, 0.4, corners).
    "planar.push_force_p3at": 70.0, "planar.push_force_p3dx": 50.0, "planar.box_mass": 15.0,
    "planar.box_friction": 0.5, "planar.box_support": "uniform",
    "planar.sliding_speed": 0.4, "planar.step_duration": 1.0, "planar.substeps": 8,
    "planar.reward_noise_drift": 0.0, "planar.reward_noise_std": 0.0, "planar.reward_noise_reset": True,
    "planar.action_noise_probability": 0.0, "planar.push_force_noise_std": 0.0,
    "planar.difference_rewards": True,
    "planar.robot_room": False,  # the option came in 0.6.0; 0.1.1's robots pushed wherever they chose
    "planar.obstacle_contact": "stop",  # the sliding contact came later; 0.1.1's box stopped at contact
}


#: Settings the file leaves alone: the run's identity and budget (set by compare or the flags), bookkeeping,
#: the box height (drawing only), the obstacle kinds (both, as the only choice that draws 0.1.1's mix of
#: sizes most closely) and the MuJoCo world's settings.
NOT_TRAINING = {"world", "learner", "rounds", "seed", "key_mode", "init_qtables", "checkpoint_every",
                "eval_layouts", "task.box_height", "task.obstacle_kinds", "mujoco.preset", "mujoco.state",
                "mujoco.wheel_friction", "mujoco.push_duration"}


def _config() -> TrainConfig:
    return make_config(load_config_file(CONFIG))


def _named(table: dict, prefix: str = "") -> set[str]:
    """The dotted names of the fields a config file names."""
    out = set()
    for key, value in table.items():
        out |= _named(value, f"{prefix}{key}.") if isinstance(value, dict) else {prefix + key}
    return out


def test_the_file_names_every_training_setting_at_its_old_value():
    assert _named(tomllib.loads(CONFIG.read_text())) == set(OLD_VALUES)
    # A setting added later must be pinned at the value that gives 0.1.1's behaviour, or listed above.
    unreviewed = {leaf.name for leaf in leaves()} - set(OLD_VALUES) - NOT_TRAINING
    assert not unreviewed, f"settings neither pinned in {CONFIG.name} nor listed in NOT_TRAINING: {unreviewed}"
    config = flatten(_config())
    assert {name: config[name] for name in OLD_VALUES} == OLD_VALUES


def _still_joint_actions(config: TrainConfig) -> int:
    """Conflict-free joint actions that leave the box at rest in free space for one decision step."""
    world = build_world(config)
    still = 0
    for joint in itertools.permutations(range(6), 3):
        world.reset_to(Layout((0.0, 0.0, 0.0), (3.0, 0.0), ()), np.random.default_rng(0))
        world.step(joint)
        still += world.box_pose == (0.0, 0.0, 0.0)
    return still


def test_the_planar_world_has_the_old_physics():
    # 0.1.1's PlanarConfig docstring: 48 of the 120 conflict-free joint actions leave the box still;
    # the world calibrated to the MuJoCo models in 0.2.0 leaves 8 still (the README's current defaults).
    assert _still_joint_actions(_config()) == 48
    assert _still_joint_actions(TrainConfig()) != 48


def test_sqkf_train_with_the_file_runs_three_rounds_with_the_old_encoding_and_max(tmp_path):
    run = tmp_path / "run"
    proc = sqkf("train", "--config", str(CONFIG), "--rounds", "3", "--learner", "sqkf", "--run-dir", str(run),
                "--no-progress", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    saved = json.loads((run / "config.json").read_text())
    assert saved["task"]["state_encoding"] == "goal8_obstacle8" and saved["bootstrap"] == "all_tuples"
    with open(run / "metrics.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 3 and all(1 <= int(float(r["steps"])) <= 100 for r in rows)
    header = load_q_tables(run / "qtables.npz").header
    assert header["state_encoding"] == "goal8_obstacle8" and header["n_states"] == 2048
    assert header["parameters"]["bootstrap"] == "all_tuples"
