"""The credit-assigning filter (beyond the paper): decoupled Kalman filter with Σ₂ > 0 and keys (i, s, a_i)."""

import numpy as np
import pytest

from analysis.config import TrainConfig
from analysis.train import train
from sqkf import LEARNERS, KalmanRewardEstimator, make_learner
from sqkf.credit_filter import CreditKalmanRewardEstimator, CreditLocalReward, CreditSQKFLearner
from sqkf.errors import ConfigError
from sqkf.spec import TaskSpec


def _full_filter_step(x, P, keys, g, sigma_w2, sigma_v2, sigma_r2=0.0):
    """One step of the full (K+1)-dimensional filter, b last: the textbook equations in numpy."""
    P = P.copy()
    P[-1, -1] += sigma_w2
    for k in keys:
        P[k, k] += sigma_r2
    C = np.zeros(len(x))
    C[list(keys)] = 1.0
    C[-1] = 1.0
    v = P @ C
    S = C @ v + sigma_v2
    return x + v * (g - C @ x) / S, P - np.outer(v, v) / S


@pytest.mark.parametrize("keys", [(2,), (0, 3, 5)])
def test_first_step_equals_the_full_filter(keys):
    f = CreditKalmanRewardEstimator(6, sigma_w2=0.1, sigma_v2=0.5, sigma_r2=0.02, estimate_sigma_v2=False)
    out = f.update_many(keys, 1.7)
    x, P = _full_filter_step(np.zeros(7), np.eye(7), keys, 1.7, 0.1, 0.5, 0.02)
    assert np.allclose(f.x, x, rtol=0, atol=1e-15)
    assert np.allclose(out, x[list(keys)], rtol=0, atol=1e-15)
    p, pbb = f.variances()
    assert np.allclose(p, np.diag(P)[:-1], rtol=0, atol=1e-15) and abs(pbb - P[-1, -1]) < 1e-15


def test_estimates_stay_close_to_the_full_filter_on_additive_rewards():
    rng = np.random.default_rng(0)
    K, T = 12, 3000
    r = rng.normal(0.0, 1.0, K)
    decoupled = CreditKalmanRewardEstimator(K, sigma_w2=1e-4, sigma_v2=0.25, estimate_sigma_v2=False)
    x, P = np.zeros(K + 1), np.eye(K + 1)
    b = 0.0
    for _ in range(T):
        keys = (int(rng.integers(0, 4)), int(rng.integers(4, 8)), int(rng.integers(8, 12)))  # 3 robots
        b += rng.normal(0.0, 0.01)
        g = r[list(keys)].sum() + b + rng.normal(0.0, 0.5)
        decoupled.update_many(keys, g)
        x, P = _full_filter_step(x, P, keys, g, 1e-4, 0.25)
    # Each robot's credits are identified up to a constant (b and the robots' means trade off): compare
    # the credits centred per robot.
    def centred(z):
        return np.concatenate([z[i:i + 4] - z[i:i + 4].mean() for i in (0, 4, 8)])

    truth, full, ours = centred(r), centred(x[:K]), centred(decoupled.x[:K])
    assert np.abs(full - truth).max() < 0.1
    assert np.abs(ours - truth).max() < 0.1
    assert np.abs(ours - full).max() < 0.05


def test_joint_credit_separates_the_robots_where_the_paper_filter_cannot():
    # One state, g = r1(a1) + noise: robot 1's action is worth ±1, robot 2's nothing. The credits are
    # identified up to a constant per robot, so compare the contrast between a robot's two actions:
    # 2 for robot 1, 0 for robot 2. The paper's state key has one entry per state, so its contrast is 0.
    rng = np.random.default_rng(1)
    credit = CreditLocalReward(1, (2, 2), "joint", sigma_w2=1e-4, sigma_v2=0.1)
    paper = KalmanRewardEstimator(1, estimate_noise=True)
    for _ in range(3000):
        a = (int(rng.integers(2)), int(rng.integers(2)))
        g = (1.0 if a[0] else -1.0) + rng.normal(0.0, 0.1)
        credit.local_rewards(0, a, g)
        paper.update(0, g)
    x = credit.filters[0].x  # keys: robot 1's actions 0, 1, then robot 2's actions 0, 1, then b
    assert x[1] - x[0] == pytest.approx(2.0, abs=0.1)
    assert x[3] - x[2] == pytest.approx(0.0, abs=0.1)
    assert paper.x.shape == (2,)  # one reward per state (and b): no contrast between actions at all


def test_sigma_v2_is_estimated_from_the_innovations():
    rng = np.random.default_rng(2)
    f = CreditKalmanRewardEstimator(4, sigma_w2=0.0, sigma_v2=5.0, window=300)
    for _ in range(4000):
        k = int(rng.integers(4))
        f.update(k, float(k) + rng.normal(0.0, 0.6))
    assert f.sigma_v2 == pytest.approx(0.36, rel=0.25)
    held = CreditKalmanRewardEstimator(4, sigma_v2=5.0, estimate_sigma_v2=False)
    for _ in range(400):
        held.update(1, 0.3)
    assert held.sigma_v2 == 5.0


def test_drift_estimate_is_the_paper_section_3c_estimator_when_asked():
    f = CreditKalmanRewardEstimator(3, sigma_w2=0.1, estimate_drift=True, window=201)
    assert f.noise is not None and f.noise.window == 201
    for t in range(500):
        f.update(t % 3, 0.01 * t)
    assert f.mu_b == f.noise.mu and f.sigma_w2 == f.noise.sigma_w2
    assert CreditKalmanRewardEstimator(3).noise is None


def test_state_dict_resumes_bit_for_bit():
    rng = np.random.default_rng(3)
    data = [((int(rng.integers(10)), int(rng.integers(10, 20))), float(rng.normal())) for _ in range(900)]
    a = CreditKalmanRewardEstimator(20, estimate_drift=True, window=250)
    for keys, g in data[:500]:
        a.update_many(keys, g)
    b = CreditKalmanRewardEstimator(20, estimate_drift=True, window=250)
    b.load_state_dict(a.state_dict())
    assert [a.update_many(k, g) for k, g in data[500:]] == [b.update_many(k, g) for k, g in data[500:]]


@pytest.mark.parametrize(("call", "message"), [
    (lambda: CreditKalmanRewardEstimator(0), "n_keys must be an integer >= 1, got 0"),
    (lambda: CreditKalmanRewardEstimator(4, window=200),
     r"window must be an integer > 200 \(paper Section III.C\), got 200"),
    (lambda: CreditKalmanRewardEstimator(4, sigma_v2=0.0), "sigma_v2 must be > 0, got 0.0"),
    (lambda: CreditKalmanRewardEstimator(4, sigma_r2=-1.0), "sigma_r2 must be >= 0, got -1.0"),
    (lambda: CreditKalmanRewardEstimator(4).update(4, 0.0), r"key must lie in \[0, 4\), got 4"),
    (lambda: CreditKalmanRewardEstimator(4).update(1, float("nan")), "the global reward g must be finite, got nan"),
    (lambda: CreditKalmanRewardEstimator(4).update_many((1, 1), 0.0),
     r"the keys of one observation must be distinct, got \[1, 1\]"),
    (lambda: CreditLocalReward(2, (2, 2), "shared"),
     r"credit_mode must be one of \['joint', 'per_robot'\], got 'shared'"),
])
def test_bad_input_raises_one_config_error(call, message):
    with pytest.raises(ConfigError, match=f"^{message}$"):
        call()


def test_registered_learner_trains_in_the_planar_world(tmp_path):
    assert LEARNERS["sqkf_credit"] is CreditSQKFLearner
    result = train(TrainConfig(learner="sqkf_credit", rounds=20, seed=0, checkpoint_every=0), tmp_path / "run",
                   progress=False, write_figures=False)
    assert result.decision_steps > 20
    assert np.isfinite(result.metrics["filter_error"]).all()
    learner = make_learner("sqkf_credit", TaskSpec(n_states=3, action_sets=((0, 1, 2),) * 2),
                           np.random.default_rng(0), credit_mode="per_robot")
    assert learner.params["credit_mode"] == "per_robot" and len(learner.reward_model.filters) == 2
    info = learner.learn(0, (0, 1), 1.0, 1, False)
    assert info.local_rewards.shape == (2,) and info.local_rewards[0] > 0.0
