"""The fast Kalman reward estimator against independent computations of the same filter.

Two references, because filterpy's O(n³) step takes ~0.7 s at |S|+1 = 2049 (2,000 steps would take ~25 min):

- filterpy itself (`ReferenceKalmanRewardEstimator`) at K = 64 keys (|S| = 64 keyed by state, |S| = 32 with
  m = 2 keyed by state and action), for all 2,000 steps: checks the algebra
  (predict with B·u and Σ₁, update with R = 0 in Joseph form) and the noise-estimation timing;
- a dense numpy filter over the full (K+1)² covariance at K ≈ 2048, for all 2,000 steps: checks that keeping
  only the seen keys (the fast path's compaction and doubling) is exact at full size. It updates P with the
  same rank-1 form P̂ − v vᵀ/S (BLAS dger, both triangles) with v = P̂Cᵀ read from the full matrix, as
  (I − KC)P̂ itself would cost O(n³).

Both key modes: ``state`` (K = |S|) and ``state_action`` (K = |S|·m_i, keys s·m_i + a_i). At |S| = 2048 the
state_action filter has K = 12,288 keys, whose dense (K+1)² covariance (1.2 GB) no reference can hold, so
the dense check of that mode uses |S| = 128, m = 6 (K = 768); the state mode is checked at |S| = 2048. Each
dense step at K = 2048 streams the 34 MB covariance (~1–3 ms, depending on the load on the machine).
Online noise estimation is on with window 201, so it starts after step 201.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg.blas import dger

from sqkf.errors import ConfigError
from sqkf.kalman import DEGENERATE_S_RTOL, KalmanRewardEstimator
from sqkf.kalman_reference import ReferenceKalmanRewardEstimator
from sqkf.local_reward import KalmanLocalReward

RTOL = 1e-9


def rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


class DenseKalman:
    """The paper's filter over the full state, written independently of the fast path."""

    def __init__(self, n_keys: int, sigma_w2: float = 0.1, window: int = 201) -> None:
        d = n_keys + 1
        self.x = np.zeros(d)
        self.P = np.asfortranarray(np.eye(d))
        self.mu, self.s2, self.window = 0.0, sigma_w2, window
        self.hist: list[float] = []

    def update(self, key: int, g: float) -> float:
        x, P = self.x, self.P
        x[-1] += self.mu  # x̂ = x + B u
        P[-1, -1] += self.s2  # P̂ = P + Σ₁
        v = P[:, key] + P[:, -1]  # P̂ Cᵀ with C = e_key + e_b
        S = v[key] + v[-1]
        if S > DEGENERATE_S_RTOL * (P[key, key] + P[-1, -1]):
            x += v * ((g - x[key] - x[-1]) / S)
            dger(-1.0 / S, v, v, a=P, overwrite_a=1)  # P = P̂ − v vᵀ/S = (I − KC)P̂
        self.hist.append(float(x[-1]))
        if len(self.hist) >= self.window:
            d = np.diff(self.hist[-self.window:])
            self.mu = d.mean()
            self.s2 = max(((d - self.mu) ** 2).sum() / (self.window - 1), 1e-8)
        return float(x[key])


def _observations(n_states: int, m: int, n: int, seed: int) -> tuple[list[int], list[int], list[float]]:
    rng = np.random.default_rng(seed)
    states = rng.integers(n_states, size=n).tolist()
    acts = rng.integers(m, size=n).tolist()
    true_r = rng.normal(size=n_states * m)
    drift = np.cumsum(rng.normal(0.02, 0.3, size=n))  # b_t: a random walk with drift
    g = [float(true_r[s * m + a] + drift[t]) for t, (s, a) in enumerate(zip(states, acts))]
    return states, acts, g


@pytest.mark.parametrize(("key_mode", "n_states", "m"), [("state", 64, 3), ("state_action", 32, 2)])
def test_fast_matches_filterpy_small(key_mode: str, n_states: int, m: int) -> None:
    states, acts, g = _observations(n_states, m, 2000, seed=1)
    n_keys = n_states if key_mode == "state" else n_states * m
    fast = KalmanRewardEstimator(n_keys, estimate_noise=True, window=201)
    ref = ReferenceKalmanRewardEstimator(n_keys, estimate_noise=True, window=201)
    for t, (s, a, gt) in enumerate(zip(states, acts, g)):
        key = s if key_mode == "state" else s * m + a
        rf, rr = fast.update(key, gt), ref.update(key, gt)
        assert rf == pytest.approx(rr, rel=1e-9, abs=1e-9)
        if t % 250 == 0 or t == 1999:
            assert rel(fast.x, ref.x) < RTOL
            assert rel(fast.P, ref.P) < RTOL
    assert fast.noise is not None and fast.noise.warmed_up
    assert fast.mu_b == pytest.approx(ref.mu_b, rel=1e-9)
    assert fast.sigma_w2 == pytest.approx(ref.sigma_w2, rel=1e-9)
    assert fast.sigma_w2 != 0.1  # the estimate replaced σ0²


@pytest.mark.parametrize(("key_mode", "n_states", "m"), [("state", 2048, 1), ("state_action", 128, 6)])
def test_fast_matches_dense_full_size(key_mode: str, n_states: int, m: int) -> None:
    states, acts, g = _observations(n_states, m, 2000, seed=2)
    n_keys = n_states * m
    fast = KalmanRewardEstimator(n_keys, estimate_noise=True, window=201)
    dense = DenseKalman(n_keys)
    for t, (s, a, gt) in enumerate(zip(states, acts, g)):
        key = s * m + a
        assert fast.update(key, gt) == pytest.approx(dense.update(key, gt), rel=1e-9, abs=1e-9)
        if t in (500, 1999):
            assert rel(fast.x, dense.x) < RTOL
            assert rel(fast.P, dense.P) < RTOL
    assert fast.n_active > min(n_keys, 1000) * 0.6  # many keys seen: the block grew by doubling several times
    assert fast.mu_b == pytest.approx(dense.mu, rel=1e-9)


def test_first_update_by_hand() -> None:
    # P̂ = I + 0.1 e_b e_bᵀ, S = 1 + 1.1 = 2.1, v = e_k + 1.1 e_b, x = v·g/S.
    f = KalmanRewardEstimator(4)
    assert f.update(2, 4.2) == pytest.approx(2.0)
    assert f.b == pytest.approx(2.2)
    P = np.eye(5)
    P[4, 4] = 1.1
    v = np.array([0, 0, 1.0, 0, 1.1])
    np.testing.assert_allclose(f.P, P - np.outer(v, v) / 2.1, atol=1e-15)
    np.testing.assert_allclose(f.x, [0, 0, 2.0, 0, 2.2], atol=1e-15)


def test_zero_innovation_variance_is_skipped_in_both() -> None:
    fast = KalmanRewardEstimator(8, sigma_w2=0.0)
    ref = ReferenceKalmanRewardEstimator(8, sigma_w2=0.0)
    for f in (fast, ref):
        f.update(3, 1.0)  # S = 2: r3 + b becomes known exactly
        assert f.update(3, 5.0) == pytest.approx(0.5)  # S = 0: skipped, residual 4 ignored
        assert f.n_degenerate == 1
    np.testing.assert_allclose(fast.x, ref.x, atol=1e-15)
    np.testing.assert_allclose(fast.P, ref.P, atol=1e-15)
    # filterpy on its own cannot do this step: inv(S) raises on the singular 1x1 S.
    from filterpy.kalman import KalmanFilter

    kf = KalmanFilter(dim_x=9, dim_z=1)
    kf.P, kf.R, kf.Q = ref.P, np.zeros((1, 1)), np.zeros((9, 9))
    H = np.zeros((1, 9))
    H[0, 3] = H[0, 8] = 1
    with pytest.raises(np.linalg.LinAlgError):
        kf.update(np.array([[5.0]]), H=H)


def test_state_dict_round_trip_continues_identically() -> None:
    states, acts, g = _observations(32, 1, 600, seed=3)
    a = KalmanRewardEstimator(32, estimate_noise=True, window=201)
    for s, gt in zip(states[:300], g[:300]):
        a.update(s, gt)
    b = KalmanRewardEstimator(32, estimate_noise=True, window=201)
    b.load_state_dict(a.state_dict())
    for s, gt in zip(states[300:], g[300:]):
        assert a.update(s, gt) == b.update(s, gt)
    np.testing.assert_array_equal(a.P, b.P)


def test_shared_state_filter_equals_per_robot_filters() -> None:
    states, _, g = _observations(16, 1, 300, seed=4)
    shared = KalmanLocalReward(16, [6, 6, 6], "state", estimate_noise=True, window=201)
    own = [KalmanRewardEstimator(16, estimate_noise=True, window=201) for _ in range(3)]
    for s, gt in zip(states, g):
        assert shared.local_rewards(s, [0, 1, 2], gt) == [f.update(s, gt) for f in own]


def test_state_action_keys_per_robot() -> None:
    lr = KalmanLocalReward(4, [2, 3], "state_action")
    lr.local_rewards(1, [1, 2], 3.0)
    assert lr.filters[0].seen_keys.tolist() == [1 * 2 + 1]
    assert lr.filters[1].seen_keys.tolist() == [1 * 3 + 2]


def test_bad_filter_input() -> None:
    with pytest.raises(ConfigError, match=r"key must lie in \[0, 4\), got 4"):
        KalmanRewardEstimator(4).update(4, 1.0)
    with pytest.raises(ConfigError, match=r"sigma_w2 must be >= 0, got -1"):
        KalmanRewardEstimator(4, sigma_w2=-1)
    with pytest.raises(ConfigError, match=r"key_mode must be one of \['state', 'state_action'\], got 'x'"):
        KalmanLocalReward(4, [2], "x")


def test_state_dict_does_not_disturb_the_fold_schedule() -> None:
    # Pending rank-1 updates are folded every FOLD_EVERY updates; taking a state_dict in between must not fold.
    states, _, g = _observations(40, 1, 500, seed=5)
    a = KalmanRewardEstimator(40, estimate_noise=True, window=201)
    b = KalmanRewardEstimator(40, estimate_noise=True, window=201)
    for t, (s, gt) in enumerate(zip(states, g)):
        if t % 7 == 3:
            state = a.state_dict()
            assert state["pending"].shape == (a.n_active, a._t)
            a.compact_covariance()
        assert a.update(s, gt) == b.update(s, gt)
    np.testing.assert_array_equal(a.P, b.P)
    c = KalmanRewardEstimator(40, estimate_noise=True, window=201)
    c.load_state_dict(b.state_dict())
    np.testing.assert_array_equal(c.P, b.P)
    np.testing.assert_array_equal(c.x, b.x)


@pytest.mark.experiment
def test_fast_matches_filterpy_at_full_size() -> None:
    """The acceptance check literally: 2,000 random observations at |S| = 2048 (state key, online noise
    estimation on) against the filterpy-backed reference, x and P to 1e-9. About 10-25 minutes (filterpy's
    O(n³) Joseph-form update at n = 2049); run with ``make test-experiments``. The state_action key at
    |S| = 2048 has K = 12,288 keys, beyond what filterpy can run (a 1.2 GB covariance, ~3.7 TFLOP per step);
    it is checked against filterpy at K = 64 and against the dense filter at K = 768 above."""
    states, acts, g = _observations(2048, 1, 2000, seed=4)
    fast = KalmanRewardEstimator(2048, estimate_noise=True, window=201)
    ref = ReferenceKalmanRewardEstimator(2048, estimate_noise=True, window=201)
    worst = 0.0
    for s, gt in zip(states, g):
        rf, rr = fast.update(s, gt), ref.update(s, gt)
        worst = max(worst, abs(rf - rr) / max(abs(rr), 1e-12))
    dx, dp = rel(fast.x, ref.x), rel(fast.P, ref.P)
    print(f"\n|S| = 2048, 2000 steps: max rel diff of x(key) {worst:.2e}; x {dx:.2e}; P {dp:.2e}")
    assert dx < RTOL and dp < RTOL
    assert fast.sigma_w2 == pytest.approx(ref.sigma_w2, rel=1e-9)


@pytest.mark.experiment
def test_fast_matches_dense_state_action_at_full_size() -> None:
    """The state_action key at |S| = 2048 (m = 6, K = 12,288 keys) over 2,000 observations with online noise
    estimation, against the independent dense filter over the full 12,289² covariance (1.2 GB), which itself
    matches filterpy at small sizes (above). A few minutes; run with ``make test-experiments``."""
    states, acts, g = _observations(2048, 6, 2000, seed=5)
    fast = KalmanRewardEstimator(2048 * 6, estimate_noise=True, window=201)
    dense = DenseKalman(2048 * 6)
    worst = 0.0
    for s, a, gt in zip(states, acts, g):
        rf, rd = fast.update(s * 6 + a, gt), dense.update(s * 6 + a, gt)
        worst = max(worst, abs(rf - rd) / max(abs(rd), 1e-12))
    dx, dp = rel(fast.x, dense.x), rel(fast.P, dense.P)
    print(f"\nstate_action, |S| = 2048, m = 6, 2000 steps: max rel diff of x(key) {worst:.2e}; x {dx:.2e}; P {dp:.2e}")
    assert dx < RTOL and dp < RTOL and worst < 1e-9
