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
    # past the filter's first folds and its noise window's warm-up (250 steps); few states: keys repeat
    state, df, dp = _lockstep(fused, plain, data, state, df, dp, 1500)
    assert rng_f.bit_generator.state == rng_p.bit_generator.state
    _same_state(fused, plain)


@pytest.mark.parametrize(("learner", "key_mode"), LEARNERS)
@pytest.mark.parametrize("learn_from", ["executed", "chosen"])
def test_round_with_learn_act_matches_plain_loop(learner: str, key_mode: str, learn_from: str) -> None:
    """Planar rounds with action noise: the loop with `learn_act` and with `learn` and `act` called one by one
    (a learner without `learn_act`) agree bit for bit."""
    config = _config(learner, key_mode, action_noise_probability=0.2, reward_noise_std=0.05)
    wf, fused, rng_f, lay_f = _setup(config)
    wp, plain, rng_p, lay_p = _setup(config)
    bare = SimpleNamespace(act=plain.act, learn=plain.learn)  # no learn_act: the two calls one by one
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


def _lockstep(fused, plain, data, state, df, dp, steps: int):
    """`steps` random transitions (next states among 40) through ``fused.learn_act`` and ``plain.learn`` +
    ``plain.act``, asserting the same decisions and r_i at each; returns the last state and decisions."""
    for _ in range(steps):
        next_state = int(data.integers(40))
        g = float(data.normal(0.0, 3.0))
        local_f, df = fused.learn_act(state, df.actions, g, next_state)
        local_p = plain.learn(state, dp.actions, g, next_state, False).local_rewards
        dp = plain.act(next_state)
        assert df == dp
        assert np.array_equal(local_f, local_p)
        state = next_state
    return state, df, dp

def _transitions(fused, plain, steps: int = 400) -> None:
    """`steps` random transitions through ``fused.learn_act`` and ``plain.learn`` + ``plain.act``: same bits."""
    data = np.random.default_rng(7)
    state = int(data.integers(fused.spec.n_states))
    df, dp = fused.act(state), plain.act(state)
    assert df == dp
    state, df, dp = _lockstep(fused, plain, data, state, df, dp, steps)
    assert fused.rng.bit_generator.state == plain.rng.bit_generator.state
    _same_state(fused, plain)


@pytest.mark.parametrize("learner", ["independent_q_chang", "sqkf_credit"])
def test_learn_act_of_the_other_registered_learners(learner: str) -> None:
    """The learners the list above leaves out take the default `Learner.learn_act`: learn then act."""
    config = TrainConfig(learner=learner, rounds=1, seed=11, checkpoint_every=0, eval_every=0, tau_decay=0.995)
    _, fused, _, _ = _setup(config)
    _, plain, _, _ = _setup(config)
    _transitions(fused, plain)


@pytest.mark.parametrize("params", [{"order": "adaptive", "reorder_every": 25}, {"compiled": False}])
def test_learn_act_with_an_adaptive_order_or_the_reference_path(params) -> None:
    """SQKF's state key with an adaptive robot order (re-sorted while it learns) and with ``compiled=False``."""
    from sqkf.registry import make_learner

    config = _config("sqkf", "state")
    world = build_world(config)
    fused = make_learner("sqkf", world.spec, np.random.default_rng(3), tau_decay=0.995, **params)
    plain = make_learner("sqkf", world.spec, np.random.default_rng(3), tau_decay=0.995, **params)
    _transitions(fused, plain)


def test_a_subclass_that_overrides_learn_or_act_is_called_by_learn_act() -> None:
    """A subclass of SQKF that changes `learn` or `act` but not `learn_act` gets its own methods called: the
    training loop's `learn_act` does what learn then act of that subclass does."""
    from sqkf.sequential import SQKFLearner

    class Clipped(SQKFLearner):  # learns from a clipped reward
        def learn(self, state, actions, reward, next_state, terminal):
            return super().learn(state, actions, max(-1.0, min(1.0, reward)), next_state, terminal)

    class Counted(SQKFLearner):  # counts its choices
        chosen = 0

        def act(self, state):
            self.chosen += 1
            return super().act(state)

    world = build_world(_config("sqkf", "state"))
    for cls in (Clipped, Counted):
        fused = cls(world.spec, np.random.default_rng(3), tau_decay=0.995)
        plain = cls(world.spec, np.random.default_rng(3), tau_decay=0.995)
        _transitions(fused, plain)
        if cls is Counted:
            assert fused.chosen == plain.chosen == 401


@pytest.mark.parametrize(("learner", "key_mode"), [("sqkf", "state"), ("sqkf", "index")])
def test_learn_act_after_a_checkpoint_continues_the_uninterrupted_run(learner: str, key_mode: str) -> None:
    """A learner rebuilt from `state_dict` and the generator's state mid-run (as `sqkf train --resume` does) goes
    on through `learn_act` with the bits of the uninterrupted learn-then-act run."""
    config = _config(learner, key_mode, tau_decay=0.995)
    _, whole, rng_w, _ = _setup(config)
    _, first, rng_1, _ = _setup(config)
    data = np.random.default_rng(9)
    transitions = [(int(data.integers(40)), float(data.normal(0.0, 3.0))) for _ in range(600)]
    state = 0
    dw, d1 = whole.act(state), first.act(state)
    for k, (next_state, g) in enumerate(transitions):
        if k == 300:  # the checkpoint: a fresh learner and generator take over the saved states
            saved, rng_state = first.state_dict(), rng_1.bit_generator.state
            _, first, rng_1, _ = _setup(config)
            first.load_state_dict(saved)
            rng_1.bit_generator.state = rng_state
        local_w = whole.learn(state, dw.actions, g, next_state, False).local_rewards
        dw = whole.act(next_state)
        local_1, d1 = first.learn_act(state, d1.actions, g, next_state)
        assert d1 == dw and np.array_equal(local_1, local_w)
        state = next_state
    assert rng_1.bit_generator.state == rng_w.bit_generator.state
    _same_state(first, whole)
