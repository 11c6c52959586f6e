"""Paired seeds: every learner with seed k meets the same layouts in the same order, and evaluation never
meets a training layout."""

import numpy as np

import analysis.train as train_module
from analysis.config import TrainConfig
from analysis.evaluate import evaluate
from analysis.factory import build_world
from tasks.layout import LayoutStream


def _layouts_seen(monkeypatch, tmp_path, config=None, **fields):
    """The layouts of a 30-round run of `config` (or of TrainConfig(**fields)), and its run directory."""
    config = config if config is not None else TrainConfig(rounds=30, checkpoint_every=0, **fields)
    seen = []

    def recording_world(cfg):
        world = build_world(cfg)
        reset = world.reset

        def reset_and_record(rng, layout=None):
            state = reset(rng, layout)
            seen.append(world.layout)
            return state

        world.reset = reset_and_record
        return world

    monkeypatch.setattr(train_module, "build_world", recording_world)
    run = tmp_path / f"run{len(list(tmp_path.iterdir()))}"
    train_module.train(config, run, progress=False, write_figures=False)
    return seen, run


def test_two_learners_with_the_same_seed_see_identical_layouts(monkeypatch, tmp_path):
    sqkf, _ = _layouts_seen(monkeypatch, tmp_path, learner="sqkf", seed=5)
    team, _ = _layouts_seen(monkeypatch, tmp_path, learner="team_q", seed=5)
    noisy, _ = _layouts_seen(monkeypatch, tmp_path, learner="independent_q", seed=5, tau0=0.5)
    assert len(sqkf) == len(team) == len(noisy) == 30
    assert sqkf == team == noisy
    assert sqkf == LayoutStream(TrainConfig().task, 5).take(30)
    other, _ = _layouts_seen(monkeypatch, tmp_path, learner="sqkf", seed=6)
    assert other != sqkf


def test_layouts_do_not_depend_on_the_noise(monkeypatch, tmp_path):
    from analysis.config import make_config

    plain, _ = _layouts_seen(monkeypatch, tmp_path, seed=2)
    noisy = make_config(seed=2, rounds=30, checkpoint_every=0,
                        **{"planar.action_noise_probability": 0.3, "planar.reward_noise_std": 0.2})
    seen, _ = _layouts_seen(monkeypatch, tmp_path, noisy)
    assert seen == plain


def test_evaluation_layouts_come_from_their_own_stream(monkeypatch, tmp_path):
    train_layouts, run = _layouts_seen(monkeypatch, tmp_path, seed=0)
    played = []
    import analysis.evaluate as evaluate_module

    original = evaluate_module.play_round

    def recording_play(world, policy, rng, layout=None):
        played.append(layout)
        return original(world, policy, rng, layout)

    monkeypatch.setattr(evaluate_module, "play_round", recording_play)
    evaluate(run, rounds=10, seed=0)
    task = TrainConfig().task
    assert played[:10] == played[10:] == LayoutStream(task, 0, "evaluation").take(10)  # both policies
    assert not set(played) & set(LayoutStream(task, 0).take(1000))
    assert all(isinstance(layout.box_pose[0], float) for layout in played)
    assert np.isfinite([layout.goal for layout in played]).all()
