"""The training loop's fast paths give the bits of the plain calls they replace.

`Learner.learn_act` (the learning step and the next choice in one call, compiled for SQKF's ``state`` key) against
`learn` followed by `act`, and `analysis.train.play_learning_round` with it against the loop without it: same
choices, local rewards, Q-tables, filter state and generator state.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from analysis.config import TrainConfig
from analysis.factory import build_learner, build_world
from analysis.train import play_learning_round
from tasks.layout import LayoutStream
from tasks.planar.config import PlanarConfig

LEARNERS = [("sqkf", "state"), ("sqkf", "state_action"), ("sqkf", "index"), ("sequential_q", "state"),
            ("team_q", "state"), ("independent_q", "state")]


def _config(learner: str, key_mode: str, tau_decay: float = 0.999, **planar) -> TrainConfig:
    kwargs = {"learner": learner, "rounds": 40, "seed": 11, "checkpoint_every": 0, "eval_every": 0,
              "tau_decay": tau_decay}
    if learner == "sqkf":
        kwargs["key_mode"] = key_mode
    if planar:
        kwargs["planar"] = PlanarConfig(**planar)
    return TrainConfig(**kwargs)


def _setup(config: TrainConfig):
    world = build_world(config)
    rng = np.random.default_rng(config.seed)
    return world, build_learner(config, world.spec, rng), rng, LayoutStream(config.task, config.seed)


def _same_state(a, b) -> None:
    sa, sb = a.state_dict(), b.state_dict()
    assert sa.keys() == sb.keys()
    for k in sa:
        va, vb = sa[k], sb[k]
        if isinstance(va, np.ndarray):
            assert np.array_equal(va, vb, equal_nan=True), k
        else:
            assert va == vb, k


@pytest.mark.parametrize(("learner", "key_mode"), LEARNERS)
def test_learn_act_is_learn_then_act(learner: str, key_mode: str) -> None:
    """Random transitions through `learn_act` and through `learn` + `act`: same decisions and r_i, same state."""
    config = _config(learner, key_mode, tau_decay=0.995)  # τ moves 0.5 % a step: a choice made at a stale τ shows
    _, fused, rng_f, _ = _setup(config)
    _, plain, rng_p, _ = _setup(config)
    spec = fused.spec
    data = np.random.default_rng(5)
    state = int(data.integers(spec.n_states))
    df, dp = fused.act(state), plain.act(state)
    assert df == dp
    for _ in range(1500):  # past the filter's first folds and its noise window's warm-up (250 steps)
        next_state = int(data.integers(40))  # few states: keys repeat, tables fill
        g = float(data.normal(0.0, 3.0))
        local_f, df = fused.learn_act(state, df.actions, g, next_state)
        local_p = plain.learn(state, dp.actions, g, next_state, False).local_rewards
        dp = plain.act(next_state)
        assert df == dp
        assert np.array_equal(local_f, local_p)
        state = next_state
    assert rng_f.bit_generator.state == rng_p.bit_generator.state
    _same_state(fused, plain)


@pytest.mark.parametrize(("learner", "key_mode"), LEARNERS)
@pytest.mark.parametrize("learn_from", ["executed", "chosen"])
def test_round_with_learn_act_matches_plain_loop(learner: str, key_mode: str, learn_from: str) -> None:
    """Planar rounds with action noise: the loop with `learn_act` and the loop without it agree bit for bit."""
    config = _config(learner, key_mode, action_noise_probability=0.2, reward_noise_std=0.05)
    wf, fused, rng_f, lay_f = _setup(config)
    wp, plain, rng_p, lay_p = _setup(config)
    bare = SimpleNamespace(act=plain.act, learn=plain.learn)  # no learn_act: the plain loop
    for _ in range(config.rounds):
        a = play_learning_round(wf, fused, rng_f, lay_f.next(), learn_from=learn_from)
        b = play_learning_round(wp, bare, rng_p, lay_p.next(), learn_from=learn_from)
        assert a[0] == b[0] and a[3] == b[3]
        assert np.array_equal(np.array(a[1]), np.array(b[1]))
        assert np.array_equal(np.array(a[2]), np.array(b[2]), equal_nan=True)
        assert a[4].state == b[4].state and a[4].info["success"] == b[4].info["success"]
    assert rng_f.bit_generator.state == rng_p.bit_generator.state
    _same_state(fused, plain)


@pytest.mark.parametrize("size", [1, 7, 50])
def test_trace_ring_buffer_keeps_the_last_steps(size: int) -> None:
    """`_Trace.extend` (slices) holds what the index-array ring buffer held: the last `size` steps, in order."""
    from analysis.train import _Trace

    trace = _Trace(size, 3)
    data = np.random.default_rng(2)
    g_all, e_all = [], []
    for _ in range(30):
        steps = int(data.integers(1, 2 * size + 3))  # shorter and longer than the buffer, wrapping its end
        g, e, d = data.normal(size=steps), data.normal(size=(steps, 3)), data.normal(size=(steps, 3))
        trace.extend(g, e, d)
        g_all.append(g)
        e_all.append(e)
        out = trace.ordered()
        assert np.array_equal(out["global_reward"], np.concatenate(g_all)[-size:])
        assert np.array_equal(out["estimated"], np.concatenate(e_all)[-size:])
        assert int(out["first_step"]) == max(0, trace.count - size)
