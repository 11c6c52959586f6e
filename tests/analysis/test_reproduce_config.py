"""docs/results/v0_1_1.toml: the 0.1.1 planar training defaults, set back on the current code."""

import csv
import itertools
import json
from pathlib import Path

import numpy as np

from analysis.config import TrainConfig, flatten, load_config_file, make_config
from analysis.factory import build_world
from sqkf import load_q_tables
from tasks.layout import Layout
from tests.analysis.test_cli import sqkf

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "docs" / "results" / "v0_1_1.toml"

#: What the file sets back: each field's 0.1.1 value (analysis/config.py, tasks/ at commit 83632c3).
OLD_VALUES = {
    "bootstrap": "all_tuples",
    "eval_every": 0,  # no periodic evaluation existed; it leaves training unchanged
    "task.state_encoding": "goal8_obstacle8",
    "task.robot_clearance": 0.3,
    "planar.push_force_p3at": 70.0,
    "planar.push_force_p3dx": 50.0,
    "planar.box_mass": 15.0,
    "planar.box_friction": 0.5,
    "planar.box_support": "uniform",
}


def _config() -> TrainConfig:
    return make_config(load_config_file(CONFIG))


def test_the_file_sets_back_exactly_the_changed_defaults():
    config, default = flatten(_config()), flatten(TrainConfig())
    changed = {name: value for name, value in config.items() if value != default[name]}
    assert changed == OLD_VALUES
    # The paper's schedule and learning rate were never changed: the file keeps them.
    assert (config["learning_rate"], config["discount"]) == (0.2, 0.9)
    assert (config["tau0"], config["tau_decay"], config["tau_min"]) == (0.99, 0.999, 0.01)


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
    # the world calibrated to the MuJoCo models in 0.2.0 leaves 8 still.
    assert _still_joint_actions(_config()) == 48
    assert _still_joint_actions(TrainConfig()) == 8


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
