"""`sqkf compare` under noise conditions: paired seeds, evaluation on unseen layouts, paired differences."""

import dataclasses
import json
import math
import re

import numpy as np
import pytest
from scipy import stats

from analysis.compare import (
    CONDITIONS,
    FINAL_EVALUATION,
    compare,
    condition_config,
    paired_difference,
)
from analysis.config import TrainConfig
from analysis.evaluate import evaluate
from sqkf.errors import ConfigError

BASE = dataclasses.replace(TrainConfig(), rounds=8, checkpoint_every=0, trace_steps=0)


def test_paired_difference_by_hand():
    a, b = [0.5, 0.7, 0.9, 0.4], [0.4, 0.7, 0.6, 0.5]
    d = np.array([0.1, 0.0, 0.3, -0.1])
    out = paired_difference(a, b)
    sd = math.sqrt(((d - d.mean()) ** 2).sum() / 3)
    t = d.mean() / (sd / 2)
    assert out.mean == pytest.approx(0.075)
    assert out.half == pytest.approx(stats.t.ppf(0.975, 3) * sd / 2)
    assert out.p_value == pytest.approx(2 * stats.t.sf(abs(t), 3))
    assert (out.wins, out.ties, out.losses) == (2, 1, 1)


def test_paired_difference_edge_cases():
    same = paired_difference([0.5, 0.6], [0.5, 0.6])
    assert (same.mean, same.half, same.p_value, same.ties) == (0.0, 0.0, 1.0, 2)
    shifted = paired_difference([0.5, 0.6], [0.4, 0.5])  # every seed 0.1 better: no spread, certain
    assert shifted.mean == pytest.approx(0.1) and shifted.p_value == 0.0 and shifted.wins == 2
    one = paired_difference([0.8], [0.5])
    assert one.mean == pytest.approx(0.3) and one.half == 0.0 and math.isnan(one.p_value)
    with pytest.raises(ConfigError, match="^paired samples must be two non-empty 1-D arrays of one length"):
        paired_difference([0.1, 0.2], [0.1])


def test_conditions_set_the_noise_of_the_paper_premise():
    assert condition_config(BASE, "none") == BASE
    walk, heavy = condition_config(BASE, "random_walk"), condition_config(BASE, "heavy_walk")
    assert walk.planar.reward_noise_std ** 2 == pytest.approx(0.1) and heavy.planar.reward_noise_std == 1.0
    assert condition_config(BASE, "action_noise").planar.action_noise_probability == 0.1
    assert set(CONDITIONS) == {"none", "random_walk", "heavy_walk", "action_noise"}


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    out = tmp_path_factory.mktemp("cmp")
    result = compare(BASE, 3, out, jobs=1, variants=["sqkf[state]", "team_q"], progress=False,
                     conditions=["none", "random_walk"], eval_layouts=6)
    return out, result


def test_outputs_per_condition(compared):
    out, result = compared
    for folder in (out, out / "random_walk"):
        assert (folder / "curves.png").stat().st_size > 0 and (folder / "table.md").is_file()
        assert sorted(p.name for p in (folder / "runs").iterdir()) == [
            f"planar__{v}__{s}" for v in ("sqkf[state]", "team_q") for s in range(3)]
    noisy = json.loads((out / "random_walk" / "runs" / "planar__team_q__0" / "config.json").read_text())
    assert noisy["planar"]["reward_noise_std"] == pytest.approx(math.sqrt(0.1))
    table = (out / "conditions.md").read_text()
    assert "### condition: none (no noise)" in table and "### condition: random_walk" in table
    assert "| sqkf[state] minus | Δ greedy success |" in table and "| team_q | " in table
    assert result["table"] == table


def test_paired_differences_come_from_the_runs_final_evaluations(compared):
    out, result = compared
    for condition, folder in (("none", out), ("random_walk", out / "random_walk")):
        def greedy(variant, folder=folder):
            return [json.loads((folder / "runs" / f"planar__{variant}__{s}" / FINAL_EVALUATION).read_text())
                    ["greedy_success"] for s in range(3)]

        expected = paired_difference(greedy("sqkf[state]"), greedy("team_q"))
        assert result["paired"][condition]["team_q"]["greedy_success"] == expected
        rows = {r["variant"]: r for r in result["rows"][condition]}
        assert rows["team_q"]["greedy_success"][0] == pytest.approx(np.mean(greedy("team_q")))


def test_final_evaluation_equals_sqkf_evaluate(compared):
    out, _ = compared
    run = out / "runs" / "planar__team_q__1"
    saved = json.loads((run / FINAL_EVALUATION).read_text())
    reference = evaluate(run, rounds=6, seed=10_000, config=dataclasses.replace(BASE, seed=1, learner="team_q"))
    assert saved["greedy_success"] == reference["greedy"]["success_rate"]
    assert saved["keep_steps"] == reference["threshold_keep"]["mean_steps"]


def test_a_second_compare_resumes_from_the_finished_runs(compared, monkeypatch):
    out, result = compared
    import analysis.compare as module

    def no_training(*args, **kwargs):
        raise AssertionError("a finished run was trained again")

    monkeypatch.setattr(module, "train", no_training)
    again = compare(BASE, 3, out, jobs=1, variants=["sqkf[state]", "team_q"], progress=False,
                    conditions=["none", "random_walk"], eval_layouts=6)
    assert again["table"] == result["table"]


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"conditions": ["storm"]}, "unknown condition 'storm'; accepted: none, random_walk, heavy_walk, action_noise"),
    ({"variants": ["magic"]}, "unknown variant(s) magic; accepted: sqkf[state], "),
    ({"seeds": 0}, "seeds must be an integer >= 1, got 0"),
    ({"eval_layouts": 0}, "eval_layouts must be an integer >= 1, got 0"),
])
def test_bad_arguments_fail_before_anything_is_written(tmp_path, kwargs, message):
    args = {"seeds": 1, **kwargs}
    seeds = args.pop("seeds")
    with pytest.raises(ConfigError, match="^" + re.escape(message)):
        compare(BASE, seeds, tmp_path / "out", jobs=1, progress=False, **args)
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------------------------------------------
# Sensitivity: each factor alone from a base config (analysis.sensitivity).

def test_sensitivity_cells_change_one_field_each_and_skip_the_base_value():
    from analysis.sensitivity import cells

    grid = cells(BASE, ["sequential_q"], {"learning_rate": (0.05, 0.2), "task.state_encoding": ("goal8_obstacle8",)})
    labels = [c.label for c, _ in grid]
    assert labels == ["base", "learning_rate=0.05", "task.state_encoding=goal8_obstacle8"]  # 0.2 is the base
    base_flat = grid[0][1].flat()
    for cell, config in grid[1:]:
        changed = {k for k, v in config.flat().items() if base_flat[k] != v}
        assert changed == {cell.factor}
    assert all(config.learner == "sequential_q" for _, config in grid)


@pytest.mark.parametrize(("factors", "message"), [
    ({"learnin_rate": (0.1,)}, "unknown factor 'learnin_rate'; it must be a dotted config field"),
    ({"learning_rate": (1.5,)}, "factor learning_rate=1.5: learning_rate must lie in the open interval (0, 1)"),
    ({"task.state_encoding": ("rings",)}, "factor task.state_encoding='rings': unknown state_encoding 'rings'"),
    ({"tau_min": ()}, "factor 'tau_min' has no values"),
])
def test_sensitivity_bad_factors_fail_before_anything_is_written(tmp_path, factors, message):
    from analysis.sensitivity import sensitivity

    with pytest.raises(ConfigError, match="^" + re.escape(message)):
        sensitivity(BASE, 1, tmp_path / "out", factors=factors, jobs=1, progress=False)
    assert not (tmp_path / "out").exists()


def test_success_windows_by_hand():
    from analysis.sensitivity import success_windows

    success = np.array([0, 0, 1, 1, 0, 1, 1, 1])  # mid-run window (rounds 2–3): 1.0; last two: 1.0
    assert success_windows(success, 2) == (1.0, 0.0)
    assert success_windows(success, 3) == (1.0, 1.0 - 2 / 3)  # last 3 vs rounds 1–3
    assert success_windows(np.array([1, 1, 0, 0]), 10) == (0.0, -1.0)  # window cut to half the rounds


def test_sensitivity_table_is_paired_against_the_base(tmp_path):
    from analysis.sensitivity import sensitivity

    out = sensitivity(BASE, 2, tmp_path, variants=["team_q"], factors={"learning_rate": (0.05,)}, jobs=1,
                      eval_layouts=4, window=3, progress=False)
    rows = {r["label"]: r for r in out["rows"]}
    assert set(rows) == {"base", "learning_rate=0.05"}

    def greedy(label):
        return [json.loads((tmp_path / "runs" / f"team_q__{label}__{s}" / FINAL_EVALUATION).read_text())
                ["greedy_success"] for s in range(2)]

    assert rows["learning_rate=0.05"]["vs_base"] == paired_difference(greedy("learning_rate=0.05"), greedy("base"))
    assert rows["base"]["vs_base"] is None
    assert "| team_q | learning_rate=0.05 |" in (tmp_path / "sensitivity.md").read_text()
    saved = json.loads((tmp_path / "runs" / "team_q__learning_rate=0.05__1" / "config.json").read_text())
    assert saved["learning_rate"] == 0.05 and saved["seed"] == 1


def test_default_variants_are_every_learner_once_at_its_defaults():
    from analysis.compare import DEFAULT_VARIANTS, VARIANTS
    from sqkf.registry import LEARNERS

    learners = [VARIANTS[v]["learner"] for v in DEFAULT_VARIANTS]
    assert sorted(learners) == sorted(LEARNERS)  # each learner exactly once
    assert VARIANTS["sqkf[state]"]["key_mode"] == TrainConfig().key_mode  # SQKF at its default key
    assert "sqkf[state_action]" not in DEFAULT_VARIANTS and "sqkf[state_action]" in VARIANTS


def test_compare_without_variants_runs_the_defaults(tmp_path, monkeypatch):
    import analysis.compare as compare_module
    from analysis.compare import DEFAULT_VARIANTS

    class Stop(Exception):
        pass

    ran = []

    def fake(config, run_dir, layouts, threshold):
        ran.append(run_dir.name.split("__")[1])
        if len(ran) == len(DEFAULT_VARIANTS):
            raise Stop  # every task has been handed over; nothing needs to train
        return None

    monkeypatch.setattr(compare_module, "run_and_evaluate", fake)
    with pytest.raises(Stop):
        compare(BASE, 1, tmp_path / "c", jobs=1, progress=False)
    assert ran == list(DEFAULT_VARIANTS)
