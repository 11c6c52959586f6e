"""The index key's filter (beyond the paper): keys (s, a^1..a^i), Σ₂ > 0, keys independent given b."""

import re

import numpy as np
import pytest

from analysis.compare import VARIANTS
from analysis.config import TrainConfig
from sqkf import SQKFLearner, load_q_tables, save_q_tables
from sqkf.errors import ConfigError
from sqkf.index_filter import INDEX_DEFAULTS, IndexKalmanRewardEstimator, IndexLocalReward
from sqkf.spec import TaskSpec

SPEC = TaskSpec(n_states=5, action_sets=((0, 1, 2), (0, 1, 2), (0, 1, 2)))


def _fixed(n_keys, sigma_w2=0.0, sigma_v2=1.0, **kw):
    """A filter with every noise parameter held (no online estimation)."""
    return IndexKalmanRewardEstimator(n_keys, sigma_w2=sigma_w2, sigma_v2=sigma_v2, estimate_noise=False,
                                      estimate_sigma_v2=False, **kw)


def _dense_step(x, P, key, g, sigma_w2, sigma_v2, mu_b=0.0, star=False, sigma_r2=0.0):
    """One step of a dense filter over (r(0..K−1), b), b last; `star` projects after the predict; the observed
    key's variance grows by `sigma_r2` before the update."""
    x, P = x.copy(), P.copy()
    x[-1] += mu_b
    P[-1, -1] += sigma_w2
    if star:  # keep P_j, c_j and p_b; key-key covariances c_i c_j / p_b
        c = P[:-1, -1]
        d = np.diag(P)[:-1].copy()
        P[:-1, :-1] = np.outer(c, c) / P[-1, -1]
        P[np.arange(d.size), np.arange(d.size)] = d
    P[key, key] += sigma_r2
    C = np.zeros(len(x))
    C[key] = 1.0
    C[-1] = 1.0
    v = P @ C
    S = C @ v + sigma_v2
    return x + v * (g - C @ x) / S, P - np.outer(v, v) / S


def test_two_steps_by_hand():
    # Σ₂ = 1, σ_w² = 0, P = I. Step 1, key 0, g = 2: S = 3, ν = 2, v = (1, 0, 1): x0 = m_b = 2/3,
    # P0 = p_b = 2/3, c0 = −1/3. Step 2, key 1, g = −1: S = 1 + 2/3 + 1 = 8/3, ν = −5/3, v_b = 2/3:
    # x1 = −5/8, m_b = 2/3 − 5/12 = 1/4, P1 = 5/8, c1 = −1/4, p_b = 1/2; key 0 through b:
    # γ = v_b ν/(p_b S) = −5/8, x0 = 2/3 + (−1/3)(−5/8) = 7/8, η = v_b²/(p_b² S) = 3/8,
    # P0 = 2/3 − (1/9)(3/8) = 5/8, φ = 1 − v_b²/(p_b S) = 3/4, c0 = −1/4.
    f = _fixed(3)
    assert f.update(0, 2.0) == pytest.approx(2 / 3, abs=1e-15)
    assert f.b == pytest.approx(2 / 3, abs=1e-15)
    assert f.update(1, -1.0) == pytest.approx(-5 / 8, abs=1e-15)
    assert f.b == pytest.approx(1 / 4, abs=1e-15)
    assert np.allclose(f.x, [7 / 8, -5 / 8, 0.0, 1 / 4], rtol=0, atol=1e-15)
    cov = f.covariance([0, 1])
    assert np.allclose(cov, [[5 / 8, 1 / 8, -1 / 4], [1 / 8, 5 / 8, -1 / 4], [-1 / 4, -1 / 4, 1 / 2]],
                       rtol=0, atol=1e-15)
    assert f.reward(2) == 0.0 and f.covariance([2])[0, 0] == 1.0  # an unseen key is untouched


def test_equals_filterpy_full_filter_when_b_is_constant():
    """With σ_w² = 0 the star structure is exact: the (K+1)-dimensional filterpy filter gives the same."""
    from filterpy.kalman import KalmanFilter

    rng = np.random.default_rng(3)
    K, sigma_v2 = 8, 0.3
    kf = KalmanFilter(dim_x=K + 1, dim_z=1)
    kf.x, kf.P, kf.F = np.zeros((K + 1, 1)), np.eye(K + 1), np.eye(K + 1)
    kf.Q, kf.R = np.zeros((K + 1, K + 1)), np.array([[sigma_v2]])
    f = _fixed(K, sigma_v2=sigma_v2)
    r = rng.normal(0.0, 1.0, K)
    for _ in range(400):
        key = int(rng.integers(0, K))
        g = r[key] + 0.5 + rng.normal(0.0, 0.5)
        H = np.zeros((1, K + 1))
        H[0, key] = H[0, -1] = 1.0
        kf.predict()
        kf.update(np.array([[g]]), H=H)
        assert f.update(key, g) == pytest.approx(kf.x[key, 0], rel=0, abs=1e-10)
    assert np.allclose(f.x, kf.x[:, 0], rtol=0, atol=1e-10)
    assert np.allclose(f.covariance(range(K)), kf.P, rtol=0, atol=1e-10)


@pytest.mark.parametrize("sigma_r2", [0.0, 0.03])
def test_lazy_updates_and_rebases_equal_the_dense_star_filter(sigma_r2):
    """σ_w² > 0: the O(1) lazy bookkeeping (with its rebases) is the documented projection, computed densely."""
    rng = np.random.default_rng(5)
    K, T = 30, 3000
    f = _fixed(K, sigma_w2=0.1, sigma_v2=0.05, mu_b=0.02, sigma_r2=sigma_r2)
    x, P = np.zeros(K + 1), np.eye(K + 1)
    b, r = 0.0, rng.normal(0.0, 1.0, K)
    for _ in range(T):
        key = int(rng.integers(0, K))
        b += rng.normal(0.02, 0.3)
        g = r[key] + b + rng.normal(0.0, 0.2)
        x, P = _dense_step(x, P, key, g, 0.1, 0.05, mu_b=0.02, star=True, sigma_r2=sigma_r2)
        assert f.update(key, g) == pytest.approx(x[key], rel=0, abs=1e-8)
    assert np.allclose(f.x, x, rtol=0, atol=1e-8)
    assert np.allclose(f.covariance(range(K)), P, rtol=0, atol=1e-8)
    assert f.n_rebases > 10  # the run crossed many restarts of the lazy accumulators


def test_close_to_the_exact_filter_with_a_random_walk():
    """σ_w² > 0: the first two steps are exact, and the estimates stay near the full filter's afterwards."""
    rng = np.random.default_rng(7)
    K, T = 20, 2000
    f = _fixed(K, sigma_w2=0.1, sigma_v2=0.25)
    x, P = np.zeros(K + 1), np.eye(K + 1)
    b, r = 0.0, rng.normal(0.0, 1.0, K)
    errors = []
    for t in range(T):
        key = int(rng.integers(0, K))
        b += rng.normal(0.0, np.sqrt(0.1))
        g = r[key] + b + rng.normal(0.0, 0.5)
        x, P = _dense_step(x, P, key, g, 0.1, 0.25)
        out = f.update(key, g)
        if t < 2:
            assert out == pytest.approx(x[key], rel=0, abs=1e-14)
        errors.append(abs(out - x[key]))
    # Measured here: mean |Δ| 0.024 (largest 0.13) against rewards of spread 1; centred (each key is identified
    # only up to the drift), the exact and our estimates lie 0.12 from the truth and 0.021 from each other.
    assert np.mean(errors) < 0.05
    exact, ours = x[:K] - x[:K].mean(), f.x[:K] - f.x[:K].mean()
    truth = r - r.mean()
    assert np.abs(exact - truth).max() < 0.3 and np.abs(ours - truth).max() < 0.3
    assert np.abs(ours - exact).max() < 0.05


def test_tracks_and_removes_the_drift_where_a_running_mean_cannot():
    """The paper's premise (g = r + random-walk b): x(key) + m_b follows r + b, and x(key) is b-free."""
    rng = np.random.default_rng(11)
    K, T = 10, 6000
    f = IndexKalmanRewardEstimator(K, window=250)  # the defaults: σ_w², μ_b, Σ₂ estimated online
    r = rng.normal(0.0, 1.0, K)
    b = 0.0
    sums, counts = np.zeros(K), np.zeros(K)
    track = []
    for t in range(T):
        key = int(rng.integers(0, K))
        b += rng.normal(0.0, np.sqrt(0.1))
        g = r[key] + b + rng.normal(0.0, 0.3)
        out = f.update(key, g)
        sums[key] += g
        counts[key] += 1
        if t >= T // 2:
            track.append(abs(out + f.b - (r[key] + b)))
    ours = f.x[:K] - f.x[:K].mean()
    running = sums / counts - (sums / counts).mean()
    truth = r - r.mean()
    assert np.abs(ours - truth).max() < 0.2
    assert np.abs(running - truth).max() > 3 * np.abs(ours - truth).max()
    assert np.mean(track) < 0.3
    # The world's σ_w² = 0.1 and Σ₂ = 0.09; measured here 0.077 and 0.116.
    assert 0.05 < f.sigma_w2 < 0.15  # covariance of two keys' revisit differences
    assert 0.05 < f.sigma_v2 < 0.15  # revisit differences: E[d²] = 2Σ₂ + σ_w² h


@pytest.mark.parametrize("mu_b", [0.0, 0.05])
def test_the_revisit_estimates_take_a_drift_out(mu_b):
    """b with a drift μ_b: E[d] = μ_b h adds μ_b² h² to E[d²] and μ_b² h_j h_k to E[d_j d_k]; both are taken out."""
    rng = np.random.default_rng(101)
    K, T = 30, 20000
    f = IndexKalmanRewardEstimator(K)
    r, b = rng.normal(0.0, 1.0, K), 0.0
    for _ in range(T):
        key = int(rng.integers(0, K))
        b += rng.normal(mu_b, np.sqrt(0.1))
        f.update(key, r[key] + b + rng.normal(0.0, 0.3))
    # The world's σ_w² = 0.1 and Σ₂ = 0.09. Without the correction, μ_b = 0.05 gave σ_w² 0.195 ± 0.025 and Σ₂
    # 0.009 ± 0.018 (mean ± sd of seeds 100-103), with it 0.109 ± 0.018 and 0.087 ± 0.045; here (seed 101)
    # 0.122 and 0.064 with μ_b = 0, 0.124 and 0.023 with μ_b = 0.05. Σ₂ varies much from seed to seed: an error
    # of σ_w² enters it times mean h / 2.
    assert 0.07 < f.sigma_w2 < 0.14
    assert 0.01 < f.sigma_v2 < 0.2


@pytest.mark.parametrize("drift_estimate", ["revisits", "paper"])
def test_a_drift_of_each_key_is_not_taken_for_a_common_b(drift_estimate):
    """Each key's own autocorrelated deviation, no common drift: the revisit estimate keeps σ_w² at its floor
    and b near 0; the paper's estimate on the increments of m_b reads the keys' deviations as b's walk."""
    rng = np.random.default_rng(13)
    K, T = 10, 6000
    f = IndexKalmanRewardEstimator(K, drift_estimate=drift_estimate)
    r, e = rng.normal(0.0, 1.0, K), np.zeros(K)
    for _ in range(T):
        key = int(rng.integers(0, K))
        e[key] = 0.9 * e[key] + rng.normal(0.0, 0.3)
        f.update(key, r[key] + e[key] + rng.normal(0.0, 0.3))
    if drift_estimate == "revisits":  # measured: σ_w² 1e-8 (the floor), Σ₂ 0.14, b −0.06
        assert f.sigma_w2 < 1e-3 and f.sigma_v2 > 0.05 and abs(f.b) < 0.3
    else:  # measured: σ_w² 0.84, Σ₂ at its floor 1e-4, b +0.99
        assert f.sigma_w2 > 0.3 and f.sigma_v2 < 0.01


def _as_the_learner_builds_it(n_keys, **kw):
    """A filter with `INDEX_DEFAULTS` as `index_reward_model` passes them (warmup_sigma_w2 as its sigma_w2)."""
    params = {k: v for k, v in INDEX_DEFAULTS.items() if k != "warmup_sigma_w2"}
    return IndexKalmanRewardEstimator(n_keys, sigma_w2=INDEX_DEFAULTS["warmup_sigma_w2"], **{**params, **kw})


def test_index_defaults_start_b_known_and_hold_mu_b():
    """The defaults, pinned: b starts known at 0 (p_b and the warm-up σ_w² at the floor) and μ_b stays 0."""
    assert INDEX_DEFAULTS == {"drift_estimate": "revisits", "sigma_v2": 1.0, "sigma_v2_min": 1e-4,
                              "revisit_window": 2000, "max_gap": 50, "sigma_r2": 0.0, "prior_variance": 1.0,
                              "b_prior_variance": 1e-8, "warmup_sigma_w2": 1e-8, "estimate_mu_b": False}
    learner = _learner()
    for f in learner.reward_model.position_filters:
        assert f.covariance([0])[-1, -1] == 1e-8 and f.sigma_w2 == 1e-8 and f.noise is None
    _play(learner, 2000, np.random.default_rng(4))
    for f in learner.reward_model.position_filters:
        assert f.mu_b == 0.0 and f.n_steps == 2000
    assert {k: learner.params[k] for k in ("b_prior_variance", "warmup_sigma_w2", "estimate_mu_b")} == {
        "b_prior_variance": 1e-8, "warmup_sigma_w2": 1e-8, "estimate_mu_b": False}
    paper = _learner(index_params={"b_prior_variance": 1.0, "warmup_sigma_w2": 0.1, "estimate_mu_b": True})
    for f in paper.reward_model.position_filters:
        assert f.covariance([0])[-1, -1] == 1.0 and f.sigma_w2 == 0.1 and f.noise is not None


def test_a_common_reward_level_is_not_taken_for_b():
    """No b at all, keys' rewards around −0.5: with the paper's start (p_b = 1, σ0² = 0.1 until the revisits
    estimate σ_w², μ_b by III.C) m_b takes the common level and every x(key) carries −m_b as an offset; with
    b known at the start and μ_b held, x(key) stays on r(key)."""
    rng = np.random.default_rng(21)
    K, T = 200, 20000
    r = rng.normal(-0.5, 1.0, K)
    keys, noise = rng.integers(0, K, T), rng.normal(0.0, 0.5, T)
    offsets, bs = [], []
    for f in (IndexKalmanRewardEstimator(K), _as_the_learner_builds_it(K)):
        out = np.array([f.update(int(k), r[k] + v) for k, v in zip(keys, noise)])
        offsets.append(np.mean(out[T // 2:] - r[keys[T // 2:]]))
        bs.append(f.b)
    # Measured: offsets +0.601 and +0.020, m_b −0.723 and −0.112 (seeds 22, 23: +0.48 / +0.01, +0.60 / +0.01).
    assert offsets[0] > 0.3 and bs[0] < -0.3
    assert abs(offsets[1]) < 0.1 and abs(bs[1]) < 0.3


def test_the_index_defaults_still_track_and_remove_a_random_walk():
    """b known at the start does not stop the filter from following b once the revisits measure its walk."""
    rng = np.random.default_rng(11)
    K, T = 10, 6000
    f = _as_the_learner_builds_it(K)
    r, b, track = rng.normal(0.0, 1.0, K), 0.0, []
    for t in range(T):
        key = int(rng.integers(0, K))
        b += rng.normal(0.0, np.sqrt(0.1))
        out = f.update(key, r[key] + b + rng.normal(0.0, 0.3))
        if t >= T // 2:
            track.append(abs(out + f.b - (r[key] + b)))
    ours, truth = f.x[:K] - f.x[:K].mean(), r - r.mean()
    # Measured: centred x within 0.075 of r, |x + m_b − (r + b)| 0.191, σ_w² 0.076 (the world's 0.1).
    assert np.abs(ours - truth).max() < 0.2 and np.mean(track) < 0.3
    assert 0.05 < f.sigma_w2 < 0.15 and f.mu_b == 0.0


def _random_walk_rewards(K, T, seed):
    """(key, g) pairs with g = r(key) + b + v, b a random walk (σ_w² 0.09, Σ₂ 0.09)."""
    rng = np.random.default_rng(seed)
    r, b, out = rng.normal(0.0, 1.0, K), 0.0, []
    for _ in range(T):
        key = int(rng.integers(0, K))
        b += rng.normal(0.0, 0.3)
        out.append((key, r[key] + b + rng.normal(0.0, 0.3)))
    return out


@pytest.mark.parametrize("drift_estimate", ["revisits", "paper"])
def test_filter_state_resumes_bit_for_bit_after_the_windows_filled(drift_estimate):
    """Resumed past the full revisit and pair windows, their re-sums and many rebases: the same numbers."""
    seq = _random_walk_rewards(10, 4000, seed=17)
    make = lambda: IndexKalmanRewardEstimator(10, drift_estimate=drift_estimate, revisit_window=300)  # noqa: E731
    whole = make()
    ra = [whole.update(k, g) for k, g in seq]
    first = make()
    for k, g in seq[:2501]:
        first.update(k, g)
    assert first.n_revisits > 2 * 300 and first.n_pairs > 2 * 300 and first.n_rebases > 5
    resumed = make()
    resumed.load_state_dict({k: np.copy(v) if isinstance(v, np.ndarray) else v
                             for k, v in first.state_dict().items()})
    assert ra[2501:] == [resumed.update(k, g) for k, g in seq[2501:]]
    assert (resumed.sigma_w2, resumed.sigma_v2, resumed.b) == (whole.sigma_w2, whole.sigma_v2, whole.b)


def _refused(saved, loading, message, drop_settings=False):
    """A state of a filter built with `saved` loads into one built with `loading`: one ConfigError, nothing loaded."""
    a = IndexKalmanRewardEstimator(10, **saved)
    for k, g in _random_walk_rewards(10, 600, seed=3):
        a.update(k, g)
    state = a.state_dict()
    if drop_settings:  # a state written before the settings were recorded
        state = {k: v for k, v in state.items() if not k.startswith("setting/")}
    b = IndexKalmanRewardEstimator(10, **loading)
    before = b.state_dict()
    with pytest.raises(ConfigError, match=re.escape(message)):
        b.load_state_dict(state)
    after = b.state_dict()
    assert all(np.array_equal(before[k], after[k]) for k in before)  # refused before anything was loaded


@pytest.mark.parametrize("saved, loading, message", [
    ({"revisit_window": 300}, {"revisit_window": 400}, "revisit_window=300, this filter has revisit_window=400"),
    ({"max_gap": 50}, {"max_gap": 20}, "max_gap=50, this filter has max_gap=20"),
    ({"sigma_r2": 0.0}, {"sigma_r2": 0.01}, "sigma_r2=0.0, this filter has sigma_r2=0.01"),
    ({}, {"estimate_noise": False}, "drift_estimate='revisits', this filter has drift_estimate='held'"),
    ({}, {"drift_estimate": "paper"}, "drift_estimate='revisits', this filter has drift_estimate='paper'"),
    ({"window": 250}, {"window": 300}, "window=250, this filter has window=300"),
    ({"estimate_sigma_v2": False}, {}, "estimate_sigma_v2=False, this filter has estimate_sigma_v2=True"),
    ({"prior_variance": 1.0}, {"prior_variance": 2.0}, "prior_variance=1.0, this filter has prior_variance=2.0"),
    ({}, {"b_prior_variance": 1e-8}, "b_prior_variance=1.0, this filter has b_prior_variance=1e-08"),
    ({}, {"estimate_mu_b": False}, "estimate_mu_b=True, this filter has estimate_mu_b=False"),
    ({"estimate_mu_b": False}, {}, "estimate_mu_b=False, this filter has estimate_mu_b=True"),
])
def test_a_state_made_with_other_settings_is_refused(saved, loading, message):
    _refused(saved, loading, message)


def test_the_noise_window_of_a_filter_that_holds_mu_b_and_sigma_w2_does_not_matter():
    a = IndexKalmanRewardEstimator(10, estimate_noise=False, window=250, revisit_window=300)
    seq = _random_walk_rewards(10, 1500, seed=8)
    ra = [a.update(k, g) for k, g in seq]
    first = IndexKalmanRewardEstimator(10, estimate_noise=False, window=250, revisit_window=300)
    for k, g in seq[:700]:
        first.update(k, g)
    b = IndexKalmanRewardEstimator(10, estimate_noise=False, window=400, revisit_window=300)
    b.load_state_dict(first.state_dict())
    assert ra[700:] == [b.update(k, g) for k, g in seq[700:]]


@pytest.mark.parametrize("saved, loading, message", [
    ({"revisit_window": 300}, {"revisit_window": 400}, "revisit_window=300, this filter has revisit_window=400"),
    ({"max_gap": 50}, {"max_gap": 20}, "max_gap=50, this filter has max_gap=20"),
    ({"sigma_r2": 0.0}, {"sigma_r2": 0.01}, "sigma_r2=0.0, this filter has sigma_r2=0.01"),
    ({}, {"estimate_noise": False}, "estimate_noise=True, this filter has estimate_noise=False"),
    ({"estimate_noise": False}, {}, "estimate_noise=False, this filter has estimate_noise=True"),
    ({}, {"estimate_mu_b": False}, "estimate_mu_b=True, this filter has estimate_mu_b=False"),
    ({}, {"b_prior_variance": 1e-8}, "b_prior_variance=1.0, this filter has b_prior_variance=1e-08"),
])
def test_a_state_without_recorded_settings_refuses_what_its_arrays_show(saved, loading, message):
    _refused(saved, loading, message, drop_settings=True)


def test_a_state_written_before_b_start_and_mu_b_were_settings():
    """Such a state (p_b = 1 at the start, μ_b by III.C) continues in a filter of those settings and is refused
    by one with the index defaults."""
    a = IndexKalmanRewardEstimator(10)
    seq = _random_walk_rewards(10, 900, seed=5)
    ra = [a.update(k, g) for k, g in seq]
    first = IndexKalmanRewardEstimator(10)
    for k, g in seq[:500]:
        first.update(k, g)
    state = {k: v for k, v in first.state_dict().items()
             if k not in ("setting/b_prior_variance", "setting/estimate_mu_b")}
    b = IndexKalmanRewardEstimator(10)
    b.load_state_dict(state)
    assert ra[500:] == [b.update(k, g) for k, g in seq[500:]]
    with pytest.raises(ConfigError, match=re.escape("b_prior_variance=1.0, this filter has b_prior_variance=1e-08")):
        _as_the_learner_builds_it(10).load_state_dict(state)


def test_a_filter_that_holds_the_drift_ignores_estimate_mu_b():
    seq = _random_walk_rewards(10, 800, seed=6)
    first = IndexKalmanRewardEstimator(10, estimate_noise=False)
    for k, g in seq[:400]:
        first.update(k, g)
    b = IndexKalmanRewardEstimator(10, estimate_noise=False, estimate_mu_b=False)
    b.load_state_dict(first.state_dict())
    assert [first.update(k, g) for k, g in seq[400:]] == [b.update(k, g) for k, g in seq[400:]]


def _learner(key_mode="index", seed=0, **kw):
    return SQKFLearner(SPEC, np.random.default_rng(seed), key_mode=key_mode, **kw)


def _play(learner, steps, world):
    """`steps` decision steps of a toy world drawn from the generator `world`; the local rewards per step."""
    out = []
    for _ in range(steps):
        s = int(world.integers(0, SPEC.n_states))
        d = learner.act(s)
        g = float(d.actions[0] == 1) - 0.5 * float(d.actions[2] == 0) + world.normal(0.0, 0.1)
        out.append(learner.learn(s, d.actions, g, int(world.integers(0, SPEC.n_states)), False).local_rewards)
    return np.array(out)


def test_learner_keys_are_the_q_table_indices():
    learner = _learner()
    model = learner.reward_model
    assert isinstance(model, IndexLocalReward) and model.key_mode == "index"
    seq = learner.sequence
    sizes = [f.n_keys for f in model.position_filters]
    assert sizes == [learner.q_tables()[robot].size for robot in seq] == [15, 45, 135]
    s, actions = 3, (2, 0, 1)
    r = learner.learn(s, actions, 1.5, 0, False).local_rewards
    for pos, robot in enumerate(seq):
        index = (s, *(actions[q] for q in seq[:pos + 1]))  # the entry of Q at this position
        flat = np.ravel_multi_index(index, learner.q_tables()[robot].shape)
        assert r[robot] == model.position_filters[pos].reward(int(flat))
        assert learner.q_tables()[robot][index] == pytest.approx(0.2 * r[robot])


def test_learner_state_resumes_bit_for_bit_and_refuses_another_key():
    a = _learner(seed=4)
    ra = _play(a, 600, np.random.default_rng(9))
    b, world = _learner(seed=4), np.random.default_rng(9)
    _play(b, 300, world)
    state = b.state_dict()
    c = _learner(seed=4)
    c.load_state_dict(state)
    c.rng = b.rng  # the exploration stream where b left it
    assert np.array_equal(ra[300:], _play(c, 300, world))
    assert all(np.array_equal(x, y) for x, y in zip(a.q_tables(), c.q_tables()))
    with pytest.raises(ConfigError, match="key_mode 'index'"):
        _learner("state", seed=4).load_state_dict(state)
    with pytest.raises(ConfigError, match="key_mode 'state'"):
        _learner("index", seed=4).load_state_dict(_learner("state", seed=4).state_dict())


def test_learner_state_survives_a_checkpoint_file(tmp_path):
    from analysis.checkpoint import flat, load_checkpoint, save_checkpoint

    a = _learner(seed=6)
    world = np.random.default_rng(2)
    _play(a, 400, world)
    save_checkpoint(tmp_path / "c.npz", {"learner": a.state_dict()})
    b = _learner(seed=6)
    b.load_state_dict(flat(load_checkpoint(tmp_path / "c.npz")["learner"]))
    b.rng.bit_generator.state = a.rng.bit_generator.state  # the exploration stream where a is
    rest = np.random.default_rng(5)
    ra = _play(a, 200, rest)
    rest = np.random.default_rng(5)
    assert np.array_equal(ra, _play(b, 200, rest))


def test_q_table_file_records_the_key(tmp_path):
    learner = _learner(index_params={"sigma_r2": 0.01})
    _play(learner, 50, np.random.default_rng(1))
    header = load_q_tables(save_q_tables(tmp_path / "q.npz", learner), expected=SPEC).header
    assert header["parameters"]["key_mode"] == "index"
    assert header["parameters"]["sigma_r2"] == 0.01 and header["parameters"]["observation_noise"] == "estimated"


def test_same_seed_same_results():
    assert np.array_equal(_play(_learner(seed=2), 400, np.random.default_rng(3)),
                          _play(_learner(seed=2), 400, np.random.default_rng(3)))


@pytest.mark.parametrize("call, message", [
    (lambda: IndexKalmanRewardEstimator(4).update(4, 1.0), r"key must be an integer in \[0, 4\), got 4"),
    (lambda: IndexKalmanRewardEstimator(4).update(0, float("nan")), "must be finite"),
    (lambda: IndexKalmanRewardEstimator(4).update(1.5, 1.0), r"key must be an integer in \[0, 4\), got 1.5"),
    (lambda: IndexKalmanRewardEstimator(4).update("1", 1.0), r"key must be an integer in \[0, 4\), got '1'"),
    (lambda: IndexKalmanRewardEstimator(4).update(0, "x"), "g must be a finite number, got 'x'"),
    (lambda: IndexKalmanRewardEstimator(4).reward(-1), r"key must be an integer in \[0, 4\), got -1"),
    (lambda: IndexKalmanRewardEstimator(4).reward(4), r"key must be an integer in \[0, 4\), got 4"),
    (lambda: IndexKalmanRewardEstimator(4).covariance([0, -1]), r"keys must be integers in \[0, 4\)"),
    (lambda: IndexKalmanRewardEstimator(4, sigma_v2=0.0), "sigma_v2 must be > 0"),
    (lambda: IndexKalmanRewardEstimator(4, window=100), "window must be an integer > 200"),
    (lambda: IndexKalmanRewardEstimator(4, sigma_r2=-1.0), "sigma_r2 must be >= 0"),
    (lambda: IndexKalmanRewardEstimator(4, sigma_r2=float("inf")), "sigma_r2 must be finite, got inf"),
    (lambda: IndexKalmanRewardEstimator(4, sigma_v2=float("inf")), "sigma_v2 must be finite, got inf"),
    (lambda: IndexKalmanRewardEstimator(4, prior_variance=float("inf")), "prior_variance must be finite"),
    (lambda: IndexKalmanRewardEstimator(4, b_prior_variance=0.0), "b_prior_variance must be > 0"),
    (lambda: IndexKalmanRewardEstimator(4, estimate_mu_b="no"), "estimate_mu_b must be True or False, got 'no'"),
    (lambda: _learner(index_params={"warmup_sigma_w2": -1.0}), "warmup_sigma_w2 must be >= 0"),
    (lambda: _learner(index_params={"warmup_sigma_w2": "x"}), "warmup_sigma_w2 must be a finite number"),
    (lambda: IndexKalmanRewardEstimator(4, mu_b="a"), "mu_b must be a finite number, got 'a'"),
    (lambda: IndexKalmanRewardEstimator(4, window="x"), r"window must be an integer > 200 \(paper"),
    (lambda: IndexKalmanRewardEstimator(4, max_gap=2.5), r"max_gap must be an integer >= 1 \[steps\], got 2.5"),
    (lambda: IndexKalmanRewardEstimator(1.5), "n_keys must be an integer >= 1, got 1.5"),
    (lambda: _learner(index_params={"sigma_q": 1.0}), "unknown index_params"),
    (lambda: _learner("state", index_params={"sigma_r2": 0.1}), "index_params apply to key_mode 'index'"),
    (lambda: _learner(max_active_keys=8), "max_active_keys"),
    (lambda: TrainConfig(key_mode="index", kalman_keys=8), "kalman_keys applies"),
    (lambda: TrainConfig(key_mode="indexx"), "accepted: state, state_action, index"),
])
def test_bad_input_raises_one_config_error(call, message):
    with pytest.raises(ConfigError, match=message):
        call()


def test_trains_in_the_planar_world_and_refuses_tables_of_another_key(tmp_path):
    from analysis.train import train

    index = train(TrainConfig(key_mode="index", rounds=5, seed=0, checkpoint_every=0, eval_every=0),
                  tmp_path / "index", progress=False, write_figures=False)
    assert index.decision_steps > 5 and np.isfinite(index.metrics["filter_error"]).all()
    header = load_q_tables(tmp_path / "index" / "qtables.npz").header
    assert header["learner"] == "sqkf" and header["parameters"]["key_mode"] == "index"
    train(TrainConfig(rounds=2, seed=0, checkpoint_every=0, eval_every=0), tmp_path / "state", progress=False,
          write_figures=False)
    with pytest.raises(ConfigError, match="written with key_mode 'state'"):
        train(TrainConfig(key_mode="index", rounds=2, init_qtables=str(tmp_path / "state"), eval_every=0),
              tmp_path / "tuned", progress=False, write_figures=False)


def test_config_and_compare_name_the_variant():
    assert TrainConfig(key_mode="index").variant == "sqkf[index]"
    assert VARIANTS["sqkf[index]"] == {"learner": "sqkf", "key_mode": "index"}


def test_an_unknown_key_mode_names_every_accepted_one():
    spec = TaskSpec(n_states=4, action_sets=((0, 1, 2),) * 3)
    accepted = r"key_mode must be one of \['state', 'state_action', 'index'\], got 'indexx'"
    with pytest.raises(ConfigError, match=accepted):
        SQKFLearner(spec, np.random.default_rng(0), key_mode="indexx")
