"""The nested whole-run config: recorded in full, checked in full, set from TOML tables and dotted flags."""

import json

import pytest

from analysis.config import TrainConfig, config_from_dict, differences, flatten, leaves, make_config
from models.specs import BOX, PUSH
from sqkf.errors import ConfigError
from tasks.box_task import BoxPushingTask
from tasks.planar import PlanarConfig
from tasks.reward import RewardWeights
from tests.analysis.test_cli import _assert_one_line_error, sqkf, tree


def test_the_config_nests_the_task_and_the_planar_world():
    config = TrainConfig()
    assert config.task == BoxPushingTask() and config.planar == PlanarConfig()
    flat = config.flat()
    for name in ("planar.box_mass", "planar.push_force_p3at", "planar.push_force_p3dx", "planar.box_friction",
                 "task.obstacle_count_range", "task.reward_weights.time", "task.goal_radius", "learner"):
        assert name in flat, name
    assert flat["planar.box_mass"] == BOX.mass and flat["planar.push_force_p3dx"] == PUSH.push_force_3dx
    assert [leaf.name for leaf in leaves()] == list(flat)
    assert all(leaf.doc for leaf in leaves()), [leaf.name for leaf in leaves() if not leaf.doc]


def test_json_round_trip_is_exact():
    config = make_config({"task": {"obstacle_count_range": [0, 2], "reward_weights": {"stall": 1.0}}},
                         **{"planar.box_mass": 15, "seed": 4})
    assert config.task.obstacle_count_range == (0, 2) and config.planar.box_mass == 15.0
    assert config.task.reward_weights == RewardWeights(stall=1.0)
    again = config_from_dict(json.loads(json.dumps(config.to_dict())))
    assert again == config and flatten(again) == flatten(config)


@pytest.mark.parametrize(("values", "message"), [
    ({"task": {"goal_radius": "far"}}, "task.goal_radius must be of type float, got 'far'"),
    ({"planar": {"box_mas": 3.0}}, "unknown config key(s) planar.box_mas in flags; accepted: planar.push_force"),
    ({"task": {"reward_weights": {"time": -1.0}}},
     "task.reward_weights: reward weight time must be a finite number >= 0, got -1.0"),
    ({"planar": 3}, "planar in flags must be a table of fields, got 3"),
    ({"task": {"obstacle_kinds": "bin"}}, "task.obstacle_kinds must be a list, got 'bin'"),
    ({"planar": {"box_mass": 0.0}}, "planar: box_mass must be a finite number > 0, got 0.0"),
])
def test_bad_nested_values_name_the_field(values, message):
    with pytest.raises(ConfigError) as excinfo:
        make_config(values)
    assert message in str(excinfo.value)


def test_differences_name_every_differing_field():
    a = TrainConfig()
    b = make_config({"planar": {"push_force_p3at": 70.0}, "task": {"obstacle_count_range": [0, 0]}})
    assert differences(a, a) == ""
    assert differences(a, b) == (f"task.obstacle_count_range (saved (1, 4), given (0, 0)), "
                                 f"planar.push_force_p3at (saved {PUSH.push_force_3at!r}, given 70.0)")


def test_toml_tables_and_dotted_flags_reach_the_run(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text('rounds = 4\n[task]\nobstacle_count_range = [0, 1]\n[task.reward_weights]\nstall = 1.5\n'
                   '[planar]\nbox_mass = 14.0\n')
    run = tmp_path / "run"
    proc = sqkf("train", "--config", str(cfg), "--planar.box-friction", "0.45", "--task.robot-kinds",
                "p3at,p3dx,p3dx", "--run-dir", str(run), "--no-progress", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    saved = json.loads((run / "config.json").read_text())
    assert saved["planar"]["box_mass"] == 14.0 and saved["planar"]["box_friction"] == 0.45
    assert saved["task"]["obstacle_count_range"] == [0, 1]
    assert saved["task"]["reward_weights"]["stall"] == 1.5
    assert config_from_dict(saved) == config_from_dict(saved)  # the record rebuilds a whole config


def test_resume_checks_nested_fields(tmp_path):
    run = tmp_path / "run"
    assert sqkf("train", "--rounds", "5", "--run-dir", str(run), "--no-progress", cwd=tmp_path).returncode == 0
    before = tree(tmp_path)
    proc = sqkf("train", "--resume", str(run), "--planar.box-mass", "20", cwd=tmp_path)
    _assert_one_line_error(proc, "cannot resume", f"planar.box_mass (saved {BOX.mass!r}, given 20.0)")
    proc = sqkf("train", "--resume", str(run), "--task.reward-weights.goal", "5", cwd=tmp_path)
    _assert_one_line_error(proc, "cannot resume", "task.reward_weights.goal (saved 10.0, given 5.0)")
    assert tree(tmp_path) == before
    # A config.json edited by hand is checked like a config file.
    saved = json.loads((run / "config.json").read_text())
    saved["planar"]["box_mass"] = "heavy"
    (run / "config.json").write_text(json.dumps(saved))
    _assert_one_line_error(sqkf("train", "--resume", str(run), cwd=tmp_path), "cannot resume",
                           "planar.box_mass must be of type float, got 'heavy'")


def test_compare_checks_nested_fields(tmp_path):
    out = tmp_path / "cmp"
    args = ["compare", "--seeds", "1", "--variants", "team_q", "--out", str(out), "--no-progress", "--rounds", "3"]
    assert sqkf(*args, cwd=tmp_path).returncode == 0
    before = tree(tmp_path)
    _assert_one_line_error(sqkf(*args, "--planar.push-force-p3dx", "40", cwd=tmp_path),
                           "was made with another config", "planar.push_force_p3dx")
    assert tree(tmp_path) == before


def test_bad_dotted_flag_values_are_one_line(tmp_path):
    _assert_one_line_error(sqkf("train", "--planar.reward-noise-reset", "maybe", "--out", str(tmp_path / "r"),
                                cwd=tmp_path), "invalid bool value 'maybe'")
    _assert_one_line_error(sqkf("train", "--task.obstacle-kinds", "bin,barrel", "--out", str(tmp_path / "r"),
                                cwd=tmp_path), "obstacle_kinds must be a non-empty sequence")
    assert not (tmp_path / "r").exists()
