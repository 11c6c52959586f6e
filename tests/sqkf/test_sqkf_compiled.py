"""The compiled per-step path against the un-compiled reference: same choices, tables and filter states."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from sqkf.errors import NoAvailableActionError
from sqkf.kalman import KalmanRewardEstimator
from sqkf.learner import Learner
from sqkf.registry import make_learner
from sqkf.spec import TaskSpec

BOX = TaskSpec(n_states=40, action_sets=((0, 1, 2, 3, 4, 5),) * 3)
MIXED = TaskSpec(n_states=12, action_sets=((0, 1, 2), (1, 2, 3, 4), (0, 2, 4)), omega=frozenset({2}))


def _run(learner: Learner, spec: TaskSpec, seed: int, steps: int) -> list[Any]:
    """Drive `learner` in a small random world whose reward depends on the joint action; log what it did."""
    world = np.random.default_rng(seed + 1000)
    weight = world.normal(size=(spec.n_states, spec.n_actions))
    log: list[Any] = []
    s = 0
    for t in range(steps):
        d = learner.act(s)
        g = float(sum(weight[s, a] for a in d.actions) + world.normal(scale=0.3))
        s2 = int(world.integers(spec.n_states))
        info = learner.learn(s, d.actions, g, s2, t % 37 == 36)
        log.append((d.actions, info.local_rewards.tolist()))
        s = s2
    return log


def _assert_same(a: Learner, b: Learner) -> None:
    sa, sb = a.state_dict(), b.state_dict()
    assert sa.keys() == sb.keys()
    for k in sa:
        np.testing.assert_array_equal(np.asarray(sa[k]), np.asarray(sb[k]), err_msg=k)


CASES = [
    ("sqkf", BOX, {}),
    ("sqkf", BOX, {"key_mode": "state_action"}),
    ("sqkf", BOX, {"bootstrap": "all_tuples", "window": 201}),
    ("sqkf", BOX, {"order": "adaptive", "reorder_every": 150}),
    ("sqkf", MIXED, {"key_mode": "state_action"}),
    ("sequential_q", BOX, {}),
    ("sequential_q", MIXED, {"bootstrap": "all_tuples"}),
    ("sqkf_credit", BOX, {}),
    ("independent_q", BOX, {}),
    ("independent_q", MIXED, {}),
    ("independent_q_chang", BOX, {"key_mode": "state_action"}),
]


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize(("name", "spec", "params"), CASES)
def test_compiled_equals_reference(name: str, spec: TaskSpec, params: dict[str, Any], seed: int) -> None:
    fast = make_learner(name, spec, np.random.default_rng(seed), compiled=True, **params)
    ref = make_learner(name, spec, np.random.default_rng(seed), compiled=False, **params)
    assert _run(fast, spec, seed, 1500) == _run(ref, spec, seed, 1500)
    _assert_same(fast, ref)  # Q-tables, filter x, P_base, pending updates, noise window, τ, counters
    if name == "sqkf":
        assert fast.reward_model.filters[0].noise is not None
        assert fast.reward_model.filters[0].noise.warmed_up


@pytest.mark.parametrize("n_keys", [30, 2048])
def test_compiled_filter_equals_reference_past_the_one_thread_size(n_keys: int) -> None:
    # 600 keys seen: the product W c crosses from the scratch-then-subtract form to the in-place one.
    rng = np.random.default_rng(n_keys)
    keys = rng.integers(min(n_keys, 600), size=4000).tolist()
    keys[7] = keys[6]  # the same key twice in a row
    fast = KalmanRewardEstimator(n_keys, estimate_noise=True, window=201, compiled=True)
    ref = KalmanRewardEstimator(n_keys, estimate_noise=True, window=201, compiled=False)
    for k, g in zip(keys, rng.normal(size=len(keys)).tolist()):
        assert fast.update(k, g) == ref.update(k, g)
    assert fast.n_active > (30 if n_keys == 30 else 9216 // 32)  # past the one-thread size at t = 32
    sa, sb = fast.state_dict(), ref.state_dict()
    for k in sa:
        np.testing.assert_array_equal(np.asarray(sa[k]), np.asarray(sb[k]), err_msg=k)


def test_compiled_filter_skips_a_zero_innovation_like_the_reference() -> None:
    fast = KalmanRewardEstimator(4, sigma_w2=0.0, compiled=True)
    ref = KalmanRewardEstimator(4, sigma_w2=0.0, compiled=False)
    for f in (fast, ref):
        f.update(1, 2.0)
        f.update(1, 5.0)  # S = 0: skipped
    assert fast.n_degenerate == ref.n_degenerate == 1
    np.testing.assert_array_equal(fast.x, ref.x)


def test_compiled_paths_count_conflicts_and_fail_like_the_reference() -> None:
    tight = TaskSpec(n_states=2, action_sets=((0, 1),) * 3)
    for name in ("independent_q", "sequential_q"):
        errors = []
        for compiled in (True, False):
            L = make_learner(name, tight, np.random.default_rng(3), compiled=compiled)
            with pytest.raises(NoAvailableActionError) as info:
                L.act(0)
            errors.append(str(info.value))
        assert errors[0] == errors[1], name
    conflicts = []
    for compiled in (True, False):
        L = make_learner("independent_q", MIXED, np.random.default_rng(4), compiled=compiled)
        conflicts.append([L.act(s % 12).conflicts for s in range(200)])
    assert conflicts[0] == conflicts[1] and sum(conflicts[0]) > 0
