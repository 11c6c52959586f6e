"""Periodic evaluation: fixed unseen layouts, greedy and threshold-keep play, and no effect on training."""

import numpy as np
import pytest

from analysis.config import TrainConfig
from analysis.evaluate import evaluate
from analysis.factory import build_learner, build_world
from analysis.periodic_evaluation import (
    EVAL_SEED,
    EvaluationPoint,
    PeriodicEvaluation,
    curve_of,
    curves_over_seeds,
    read_curve,
)
from sqkf import save_q_tables
from sqkf.errors import ConfigError
from tasks.layout import LayoutStream

CONFIG = TrainConfig(rounds=40, seed=3, learner="sequential_q")


def _train(config, rounds, evaluation=None):
    """The training loop of `sqkf train` without its files, calling `evaluation` after every round."""
    world = build_world(config)
    rng = np.random.default_rng(config.seed)
    layouts = LayoutStream(config.task, config.seed)
    learner = build_learner(config, world.spec, rng)
    successes = []
    for done in range(1, rounds + 1):
        state = world.reset(rng, layouts.next())
        while True:
            decision = learner.act(state)
            result = world.step(decision.actions)
            learner.learn(state, result.info["actions"], result.reward, result.state, result.terminated)
            state = result.state
            if result.terminated or result.truncated:
                break
        successes.append(result.info["success"])
        if evaluation is not None:
            evaluation(learner, done)
    return learner, successes


@pytest.mark.parametrize("learner", ["sqkf", "sqkf_credit", "team_q", "independent_q"])
def test_evaluating_leaves_training_bit_identical(learner):
    config = TrainConfig(rounds=30, seed=1, learner=learner)
    plain, plain_success = _train(config, 30)
    evaluation = PeriodicEvaluation(config, every=10, layouts=5)
    evaluated, evaluated_success = _train(config, 30, evaluation)
    assert plain_success == evaluated_success
    for a, b in zip(plain.q_tables(), evaluated.q_tables()):
        assert np.array_equal(a, b)
    assert [p.round for p in evaluation.points] == [10, 20, 30]


def test_point_equals_sqkf_evaluate_on_the_same_tables(tmp_path):
    evaluation = PeriodicEvaluation(CONFIG, every=40, layouts=15)
    learner, _ = _train(CONFIG, 40, evaluation)
    (point,) = evaluation.points
    path = save_q_tables(tmp_path / "q.npz", learner, metadata={"config": CONFIG.to_dict()})
    # No world noise in the default config, so the noise generators do not matter: same layouts, same play.
    reference = evaluate(path, rounds=15, seed=EVAL_SEED)
    assert point.greedy_success == reference["greedy"]["success_rate"]
    assert point.greedy_steps == reference["greedy"]["mean_steps"]
    assert point.keep_success == reference["threshold_keep"]["success_rate"]
    assert point.keep_steps == reference["threshold_keep"]["mean_steps"]


def test_evaluation_layouts_are_fixed_and_never_training_layouts():
    a = PeriodicEvaluation(CONFIG, every=5, layouts=30)
    b = PeriodicEvaluation(TrainConfig(seed=7, learner="team_q"), every=50, layouts=30)
    assert a.layouts == b.layouts  # every run and learner is evaluated on the same layouts
    training = {layout.box_pose for seed in range(3) for layout in LayoutStream(CONFIG.task, seed).take(300)}
    assert not training & {layout.box_pose for layout in a.layouts}


def test_evaluation_is_deterministic_under_world_noise_and_follows_the_tables():
    noisy = TrainConfig(learner="sequential_q", planar=CONFIG.planar.__class__(action_noise_probability=0.3))
    evaluation = PeriodicEvaluation(noisy, every=1, layouts=10)
    learner = build_learner(noisy, build_world(noisy).spec, np.random.default_rng(0))
    first = evaluation.evaluate(learner, 0)
    assert first == evaluation.evaluate(learner, 0)  # the noise generator restarts at every evaluation
    assert 1.0 <= first.greedy_steps <= noisy.task.max_decision_steps
    # Zero tables: greedy takes locations (0, 1, 2) everywhere. Make "all push from the front face" greedy
    # instead (location 3 first at every position): the box moves backward, away from the goal mostly.
    for table in learner.q_tables():
        table[..., 3] = 1.0
    assert evaluation.evaluate(learner, 0) != first


def test_due_and_call_record_only_on_multiples():
    evaluation = PeriodicEvaluation(CONFIG, every=3, layouts=2)
    assert [r for r in range(10) if evaluation.due(r)] == [3, 6, 9]
    learner = build_learner(CONFIG, build_world(CONFIG).spec, np.random.default_rng(0))
    assert evaluation(learner, 2) is None and evaluation.points == []
    assert isinstance(evaluation(learner, 3), EvaluationPoint) and len(evaluation.points) == 1


def test_csv_and_checkpoint_state_round_trip(tmp_path):
    evaluation = PeriodicEvaluation(CONFIG, every=1, layouts=2)
    evaluation.points = [EvaluationPoint(5, 0.5, 40.0, 0.25, 60.0), EvaluationPoint(10, 0.75, 30.5, 0.5, 50.0)]
    evaluation.write_csv(tmp_path / "evaluation.csv")
    curve = read_curve(tmp_path / "evaluation.csv")
    assert curve.round.tolist() == [5, 10] and curve.keep_steps.tolist() == [60.0, 50.0]
    other = PeriodicEvaluation(CONFIG, every=1, layouts=2)
    other.load(evaluation.state())
    assert other.points == evaluation.points


def test_curves_over_seeds_by_hand():
    a = curve_of([EvaluationPoint(10, 0.2, 1, 0, 1), EvaluationPoint(20, 0.6, 1, 0, 1)])
    b = curve_of([EvaluationPoint(10, 0.4, 1, 0, 1), EvaluationPoint(20, 0.8, 1, 0, 1)])
    out = curves_over_seeds([a, b])
    assert out["round"].tolist() == [10, 20]
    assert np.allclose(out["mean"], [0.3, 0.7])
    # t(0.975, 1) = 12.706; std (ddof 1) of two values 0.2 apart is 0.1414; / sqrt(2) = 0.1
    assert np.allclose(out["half"], [1.2706205, 1.2706205])
    c = curve_of([EvaluationPoint(10, 0.2, 1, 0, 1)])
    with pytest.raises(ConfigError, match="^the curves were evaluated at different rounds"):
        curves_over_seeds([a, c])
    with pytest.raises(ConfigError, match=r"^unknown column 'success'; accepted: greedy_success"):
        curves_over_seeds([a], "success")


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"every": 0}, "every must be an integer >= 1, got 0"),
    ({"every": 2, "layouts": 0}, "layouts must be an integer >= 1, got 0"),
    ({"every": 2.5}, "every must be an integer >= 1, got 2.5"),
    ({"every": 2, "eval_seed": -1}, "eval_seed must be an integer >= 0, got -1"),
    ({"every": 2, "threshold": float("nan")}, "threshold must be a finite number, got nan"),
])
def test_bad_arguments_raise_one_config_error(kwargs, message):
    with pytest.raises(ConfigError, match=f"^{message}$"):
        PeriodicEvaluation(CONFIG, **kwargs)


def test_missing_curve_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="^no evaluation curve at"):
        read_curve(tmp_path / "evaluation.csv")


def test_point_equals_play_round_under_world_noise():
    """The evaluation's own loop (choices remembered per state) plays exactly as `play_round` plays."""
    from analysis.evaluate import play_round
    from analysis.periodic_evaluation import _NOISE_KEY, greedy_policy_of
    from sqkf import ThresholdKeepPolicy

    noisy = TrainConfig(rounds=60, seed=2, learner="sequential_q",
                        planar=CONFIG.planar.__class__(action_noise_probability=0.2, push_force_noise_std=0.1))
    learner, _ = _train(noisy, 60)
    evaluation = PeriodicEvaluation(noisy, every=1, layouts=12, threshold=0.1)
    point = evaluation.evaluate(learner, 60)
    greedy = greedy_policy_of(learner)
    expected = []
    for policy in (greedy, ThresholdKeepPolicy(greedy, 0.1)):
        rng = np.random.default_rng([EVAL_SEED, _NOISE_KEY])
        rounds = [play_round(evaluation.world, policy, rng, layout) for layout in evaluation.layouts]
        expected += [np.mean([r.success for r in rounds]), np.mean([len(r.actions) for r in rounds])]
    assert tuple(point)[1:] == tuple(float(v) for v in expected)
