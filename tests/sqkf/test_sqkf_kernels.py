"""The fused per-step kernels: in-kernel uniform draws, SQKF's one-call state-key step, the in-kernel fold."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest
from numba import njit

from sqkf.draw_kernels import draw_uniform, generator_draw
from sqkf.kalman import FOLD_EVERY, KalmanRewardEstimator
from sqkf.registry import make_learner
from sqkf.spec import TaskSpec

BOX = TaskSpec(n_states=40, action_sets=((0, 1, 2, 3, 4, 5),) * 3)


@njit
def _draws(fn: int, st: int, out: np.ndarray) -> None:
    for i in range(out.shape[0]):
        out[i] = draw_uniform(fn, st)


@pytest.mark.parametrize("bit_generator", [np.random.PCG64, np.random.MT19937, np.random.Philox, np.random.SFC64])
def test_kernel_draws_are_the_generators_own_stream(bit_generator) -> None:
    ours, theirs = np.random.Generator(bit_generator(11)), np.random.Generator(bit_generator(11))
    out = np.zeros(7)
    _draws(*generator_draw(ours), out)
    np.testing.assert_array_equal(out, theirs.random(7))
    # The kernel advanced the generator itself: what follows matches too, whatever numpy draws next.
    assert ours.random() == theirs.random()
    assert ours.integers(1000, size=5).tolist() == theirs.integers(1000, size=5).tolist()


def _drive(learner, steps: int, seed: int) -> list:
    world = np.random.default_rng(seed)
    weight = world.normal(size=(BOX.n_states, BOX.n_actions))
    log, s = [], 0
    for t in range(steps):
        d = learner.act(s)
        g = float(sum(weight[s, a] for a in d.actions) + world.normal(scale=0.3))
        s2 = int(world.integers(BOX.n_states))
        log.append((d.actions, learner.learn(s, d.actions, g, s2, t % 29 == 28).local_rewards.tolist()))
        s = s2
    return log


def _same_state(a, b) -> None:
    sa, sb = a.state_dict(), b.state_dict()
    assert sa.keys() == sb.keys()
    for k in sa:
        np.testing.assert_array_equal(np.asarray(sa[k]), np.asarray(sb[k]), err_msg=k)


@pytest.mark.parametrize("params", [{}, {"max_active_keys": 12}, {"order": "adaptive", "reorder_every": 120},
                                    {"bootstrap": "all_tuples", "window": 201}])
def test_one_call_state_key_step_equals_the_generic_path(params) -> None:
    fused = make_learner("sqkf", BOX, np.random.default_rng(5), **params)
    generic = make_learner("sqkf", BOX, np.random.default_rng(5), **params)
    assert fused._state_filter is not None
    generic._state_filter = None  # SequentialQLearner.learn with KalmanLocalReward.local_rewards
    steps = 2000  # past many folds and the noise window's re-summations
    assert _drive(fused, steps, 3) == _drive(generic, steps, 3)
    _same_state(fused, generic)
    f = fused.reward_model.filters[0]
    assert f.n_steps == steps and f.noise.warmed_up and f.n_steps // FOLD_EVERY > 50


def test_only_the_compiled_state_key_takes_the_one_call_step() -> None:
    assert make_learner("sqkf", BOX, np.random.default_rng(0), compiled=False)._state_filter is None
    assert make_learner("sqkf", BOX, np.random.default_rng(0), key_mode="state_action")._state_filter is None


@pytest.mark.parametrize("name", ["sequential_q", "independent_q"])
@pytest.mark.parametrize("duplicate", [copy.deepcopy, lambda obj: pickle.loads(pickle.dumps(obj))])
def test_a_copied_learner_draws_from_its_own_generator(duplicate, name: str) -> None:
    original, twin, third = (make_learner(name, BOX, np.random.default_rng(9)) for _ in range(3))
    assert _drive(original, 300, 1) == _drive(twin, 300, 1) == _drive(third, 300, 1)
    clone = duplicate(original)
    # The copy continues as the original would have, from its own generator ...
    assert _drive(clone, 200, 2) == _drive(twin, 200, 2)
    # ... and has not advanced the original's: the original still continues as an untouched learner does.
    assert _drive(original, 200, 2) == _drive(third, 200, 2)


def test_in_kernel_fold_equals_the_numpy_fold_at_every_size() -> None:
    rng = np.random.default_rng(4)
    fast = KalmanRewardEstimator(300, estimate_noise=True, window=201, compiled=True)
    ref = KalmanRewardEstimator(300, estimate_noise=True, window=201, compiled=False)
    for k, g in zip(rng.integers(300, size=3 * FOLD_EVERY * 20).tolist(), rng.normal(size=3 * FOLD_EVERY * 20)):
        assert fast.update(k, float(g)) == ref.update(k, float(g))
        if fast._t == 0:  # just folded (or nothing pending yet): the stored bases agree bit for bit
            np.testing.assert_array_equal(fast._base_covariance(), ref._base_covariance())
    assert fast.n_active > 250
    np.testing.assert_array_equal(fast.compact_covariance(), ref.compact_covariance())
