"""The Kalman filter's key window (``max_active_keys``, an approximation, off by default)."""

from __future__ import annotations

import numpy as np
import pytest

from sqkf.errors import ConfigError
from sqkf.kalman import KalmanRewardEstimator
from sqkf.registry import make_learner
from sqkf.spec import TaskSpec


def _stream(n_keys: int, n: int, seed: int) -> tuple[list[int], list[float]]:
    """Keys with a few frequent ones (as a learner visits states) and g = r(key) + a drifting b."""
    rng = np.random.default_rng(seed)
    keys = (rng.zipf(1.4, size=n) % n_keys).tolist()
    r = rng.normal(size=n_keys)
    b = np.cumsum(rng.normal(0.01, 0.2, size=n))
    return keys, [float(r[k] + b[t]) for t, k in enumerate(keys)]


@pytest.mark.parametrize("compiled", [True, False])
def test_a_window_that_holds_every_key_is_the_exact_filter(compiled: bool) -> None:
    keys, g = _stream(60, 800, seed=1)
    exact = KalmanRewardEstimator(60, estimate_noise=True, window=201, compiled=compiled)
    wide = KalmanRewardEstimator(60, estimate_noise=True, window=201, compiled=compiled, max_active_keys=60)
    assert [exact.update(k, v) for k, v in zip(keys, g)] == [wide.update(k, v) for k, v in zip(keys, g)]
    np.testing.assert_array_equal(exact.P, wide.P)


def test_a_small_window_evicts_the_least_recently_seen_key_and_keeps_its_marginal() -> None:
    f = KalmanRewardEstimator(10, max_active_keys=3)
    for key, g in ((0, 1.0), (1, 2.0), (2, 0.5), (0, 1.5)):
        f.update(key, g)
    before_x, before_P = f.x, f.P
    f.update(3, 0.7)  # the block is full: key 1, seen least recently, leaves it
    assert sorted(f.seen_keys.tolist()) == [0, 2, 3] and f.n_active == 4
    assert f.reward(1) == before_x[1]  # its estimate is kept ...
    P = f.P
    assert P[1, 1] == pytest.approx(before_P[1, 1], rel=1e-12)  # ... and its variance ...
    assert np.count_nonzero(P[1]) == 1 and np.count_nonzero(P[:, 1]) == 1  # ... without any correlation
    assert before_P[1, 0] != 0.0 and before_P[1, 10] != 0.0  # it had some with key 0 and b
    f.update(1, 2.1)  # it returns into the block (evicting key 2) from its kept estimate and variance
    assert sorted(f.seen_keys.tolist()) == [0, 1, 3]
    assert f.reward(2) != 0.0 and np.isfinite(f.P).all()
    assert np.linalg.eigvalsh(f.P).min() > -1e-12  # still a covariance


def test_window_results_are_close_to_the_exact_filter_and_reload_bit_for_bit() -> None:
    keys, g = _stream(400, 3000, seed=2)
    exact = KalmanRewardEstimator(400, estimate_noise=True, window=201)
    small = KalmanRewardEstimator(400, estimate_noise=True, window=201, max_active_keys=64)
    ours, theirs = [], []
    for t, (k, v) in enumerate(zip(keys, g)):
        if t == 1500:
            clone = KalmanRewardEstimator(400, estimate_noise=True, window=201, max_active_keys=64)
            clone.load_state_dict(small.state_dict())
        theirs.append(exact.update(k, v))
        ours.append(small.update(k, v))
        if t >= 1500:
            assert clone.update(k, v) == ours[-1]
    assert small.n_active == 65 and exact.n_active > 200
    err = np.abs(np.array(ours) - np.array(theirs))
    assert 0.0 < err.mean() < 0.01 * np.std(g)  # an approximation, but a close one on this stream
    np.testing.assert_array_equal(clone.x, small.x)


def test_bad_window_and_learner_parameter() -> None:
    for bad in (-1, 2.5, True):
        with pytest.raises(ConfigError, match="max_active_keys must be an integer >= 0"):
            KalmanRewardEstimator(8, max_active_keys=bad)
    spec = TaskSpec(n_states=6, action_sets=((0, 1, 2),) * 2)
    exact = make_learner("sqkf", spec, np.random.default_rng(0), key_mode="state_action")
    windowed = make_learner("sqkf", spec, np.random.default_rng(0), key_mode="state_action", max_active_keys=4)
    assert "max_active_keys" not in exact.params  # Q-table files of the exact filter are unchanged
    assert windowed.params["max_active_keys"] == 4
    assert all(f.max_active_keys == 4 for f in windowed.reward_model.filters)


def test_train_config_selects_the_window() -> None:
    from analysis.config import TrainConfig
    from analysis.factory import build_learner, build_world

    config = TrainConfig(rounds=1, key_mode="state_action", kalman_keys=128)
    learner = build_learner(config, build_world(config).spec, np.random.default_rng(0))
    assert [f.max_active_keys for f in learner.reward_model.filters] == [128] * 3
    assert config.variant == "sqkf[state_action,keys128]" and TrainConfig(rounds=1).variant == "sqkf[state]"
    default = build_learner(TrainConfig(rounds=1), build_world(config).spec, np.random.default_rng(0))
    assert default.reward_model.filters[0].max_active_keys == 0
    with pytest.raises(ConfigError, match="kalman_keys must be >= 0"):
        TrainConfig(kalman_keys=-1)
