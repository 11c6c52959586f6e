"""`python -m analysis.tools.filter_diagnostics` and the `learn_from` option of `play_learning_round`."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from analysis.compare import condition_config
from analysis.config import TrainConfig
from analysis.factory import build_learner, build_world
from analysis.tools.filter_diagnostics import diagnose, main
from analysis.train import play_learning_round, train
from sqkf.errors import ConfigError
from tasks.layout import LayoutStream
from tasks.planar import PlanarConfig
from tests.analysis.learner_spy import LearnerSpy as _Spy


def _spied_rounds(learn_from: str | None) -> tuple[_Spy, list[tuple[int, ...]]]:
    """Five rounds of sqkf at action noise 0.5: the spy and the executed joint actions."""
    config = TrainConfig(learner="sqkf", planar=PlanarConfig(action_noise_probability=0.5))
    world = build_world(config)
    rng = np.random.default_rng(0)
    learner = _Spy(build_learner(config, world.spec, rng))
    layouts = LayoutStream(config.task, 0)
    executed: list[tuple[int, ...]] = []
    step = world.step

    def record(actions):
        result = step(actions)
        executed.append(tuple(result.info["actions"]))
        return result

    world.step = record
    kwargs = {} if learn_from is None else {"learn_from": learn_from}
    for _ in range(5):
        play_learning_round(world, learner, rng, layouts.next(), **kwargs)
    return learner, executed


def test_learn_from_chosen_hands_the_learner_its_chosen_actions() -> None:
    learner, executed = _spied_rounds("chosen")
    assert learner.learned == learner.chosen
    assert sum(c != e for c, e in zip(learner.chosen, executed)) > 0.3 * len(executed)  # the two differ often


def test_learn_from_defaults_to_the_executed_actions() -> None:
    default, executed = _spied_rounds(None)
    explicit, _ = _spied_rounds("executed")
    assert default.learned == executed == explicit.learned
    assert default.learned != default.chosen


def test_learn_from_refuses_anything_else() -> None:
    config = TrainConfig(learner="sequential_q")
    world = build_world(config)
    rng = np.random.default_rng(0)
    with pytest.raises(ConfigError, match="learn_from must be one of executed, chosen, got 'planned'"):
        play_learning_round(world, build_learner(config, world.spec, rng), rng,
                            LayoutStream(config.task, 0).next(), learn_from="planned")


def test_a_tiny_run_prints_its_row_and_the_state_key_has_no_gain_on_a_repeated_state(capsys) -> None:
    assert main(["--learner", "sqkf", "--condition", "action_noise", "--rounds", "20", "--seeds", "0"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("sqkf[state], condition action_noise, learns from the executed actions")
    assert out[2].startswith("| seed | success first/last 6 |")
    assert len(out) == 5 and out[4].startswith("| 0 | ")
    row = diagnose(condition_config(TrainConfig(rounds=20, seed=0, eval_every=0), "action_noise"),
                   "action_noise").row
    assert 0.15 < row.noise_moved < 0.27  # 1 − (1 − 0.075)³ = 0.208; binomial s.e. about 0.01 here
    assert row.state_repeats > 0.2  # many steps repeat the state, so the next figure has samples
    assert row.repeat_gain_max <= 1e-12  # zero but for rounding: b takes the whole innovation
    assert row.change_gain_median > 1e-3  # where the state changed the same filter does move r(s)
    assert row.innovation_share > 1e-3
    assert row.key_error <= 1e-12


@pytest.mark.parametrize(("learner", "key_mode"), [("sqkf", "state_action"), ("sqkf", "index"),
                                                   ("sqkf_credit", None), ("independent_q_chang", None)])
def test_the_probe_reads_the_keys_each_filter_updates(learner: str, key_mode: str | None) -> None:
    config = TrainConfig(learner=learner, key_mode=key_mode or "state", rounds=8, seed=3, eval_every=0)
    if key_mode == "index":  # not the world order: the index key's layout follows the sequence
        assert build_learner(config, build_world(config).spec, np.random.default_rng(3)).sequence == [2, 1, 0]
    row = diagnose(condition_config(config, "action_noise"), "action_noise").row
    assert row.key_error <= 1e-9  # x(key) right after the update is the r_i the learner got
    assert 0.0 < row.innovation_share < 1.0
    if learner != "independent_q_chang":  # keys that hold the action: a repeated state is no repeated key
        assert row.repeat_gain_max > 1e-6


def test_the_diagnostic_trains_exactly_as_sqkf_train(tmp_path) -> None:
    config = condition_config(TrainConfig(learner="sqkf", rounds=20, seed=3, eval_every=0), "action_noise")
    result = train(config, tmp_path / "run", progress=False, write_figures=False)
    diagnosis = diagnose(config, "action_noise")
    np.testing.assert_array_equal(diagnosis.success, result.metrics["success"])
    np.testing.assert_array_equal(diagnosis.steps, result.metrics["steps"])
    chosen = diagnose(config, "action_noise", learn_from="chosen")
    assert not np.array_equal(chosen.steps, diagnosis.steps)  # the option changes what is learned


def test_an_unfiltered_learner_has_no_filter_figures_and_r_is_g() -> None:
    row = diagnose(TrainConfig(learner="sequential_q", rounds=10, seed=0, eval_every=0)).row
    assert math.isnan(row.repeat_gain_max) and math.isnan(row.innovation_share) and math.isnan(row.key_error)
    assert row.corr_r_g == pytest.approx(1.0)
    assert row.noise_moved == 0.0  # no action noise: every step executes the chosen locations
    assert row.ends_goal + row.ends_stall + row.ends_cap == pytest.approx(1.0)


def test_same_seed_same_rows() -> None:
    config = condition_config(TrainConfig(learner="sqkf", rounds=10, seed=2, eval_every=0), "action_noise")
    assert diagnose(config, "action_noise").row == diagnose(config, "action_noise").row


@pytest.mark.parametrize("suffix", [".csv", ".json"])
def test_out_holds_one_row_per_seed(tmp_path, capsys, suffix: str) -> None:
    out = tmp_path / f"rows{suffix}"
    assert main(["--learner", "sequential_q", "--rounds", "9", "--seeds", "0", "4", "--out", str(out)]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert [line.split(" | ")[0] for line in printed[4:]] == ["| 0", "| 4"]
    if suffix == ".csv":
        rows = list(csv.DictReader(out.open()))
        assert rows[1]["repeat_gain_max"] == ""  # NaN: no filter
    else:
        rows = json.loads(out.read_text())
        assert rows[1]["repeat_gain_max"] is None and rows[1]["config"]["seed"] == 4
    assert [int(r["seed"]) for r in rows] == [0, 4]
    assert float(rows[0]["steps_per_round"]) > 0


@pytest.mark.parametrize("argv", [
    ["--learner", "sqkf_magic"],
    ["--condition", "storm"],
    ["--learner", "sequential_q", "--key-mode", "index"],
    ["--key-mode", "per_pixel"],
    ["--rounds", "0"],
    ["--rounds", "many"],
    ["--seeds", "-1"],
    ["--seeds", "1", "1"],
    ["--learn-from", "planned"],
    ["--tau-min", "0"],
    ["--out", "{tmp}/rows.txt"],
    ["--out", "{tmp}/missing/rows.csv"],
    ["--frobnicate"],
])
def test_bad_input_is_one_line_and_exit_2_with_nothing_written(tmp_path, capsys, argv: list[str]) -> None:
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    assert main(["--rounds", "3", "--seeds", "0", *argv]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert len(captured.err.strip().splitlines()) == 1 and captured.err.startswith("filter_diagnostics: error: ")
    assert list(tmp_path.rglob("*")) == []
