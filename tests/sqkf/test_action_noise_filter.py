"""Why the paper's state-keyed filter gives r_i no information about actions (the action-noise failure).

With the ``state`` key and Σ₂ = 0, every update makes r(s) + b exactly known (the observation g = r(s) + b has
no noise). If the next step observes the same key, the predict step adds σ_w² to b only, so the innovation
variance is S = σ_w² and P̂Cᵀ has zero entries everywhere but at b: the gain on every r is exactly 0 and
b ← g − r(s). In the second half of a 1,500-round planar SQKF run (seed 0) 41 % of the steps keep the state
(69 % under action noise), and in those steps r_i = x(s) does not depend on the action at all, whatever g
was. These tests pin that on small synthetic cases, for the filter and for the learners that use it (SQKF's
``state`` key and the Chang filter), against sequential Q-learning from g, which tells the actions apart.
"""

from __future__ import annotations

import numpy as np
import pytest

from sqkf.independent import ChangFilterQLearner, IndependentQLearner
from sqkf.kalman import KalmanRewardEstimator
from sqkf.sequential import SequentialQLearner, SQKFLearner
from sqkf.spec import TaskSpec


def _warmed_filter(compiled: bool, estimate_noise: bool, last_key: int) -> KalmanRewardEstimator:
    """A filter of 6 keys after 300 random observations of keys 0..4 (past the noise window's warm-up), the last
    of `last_key`; key 5 is never seen."""
    f = KalmanRewardEstimator(6, sigma_w2=0.1, estimate_noise=estimate_noise, window=201, compiled=compiled)
    rng = np.random.default_rng(7)
    for key, g in zip(rng.integers(0, 5, 299).tolist(), rng.normal(0.0, 1.0, 299).tolist()):
        f.update(key, g)
    f.update(last_key, 0.3)
    return f


@pytest.mark.parametrize("compiled", [True, False])
@pytest.mark.parametrize("estimate_noise", [True, False])
def test_same_key_again_moves_only_b(compiled: bool, estimate_noise: bool) -> None:
    f = _warmed_filter(compiled, estimate_noise, last_key=2)
    before = f.x.copy()
    assert f.sigma_w2 > 0.0
    results = []
    for g in (5.0, -5.0):  # two very different rewards for the same state (two different actions)
        g_copy = _warmed_filter(compiled, estimate_noise, last_key=2)  # the same filter again (same draws)
        mu_b = g_copy.mu_b
        r = g_copy.update(2, g)
        results.append(r)
        after = g_copy.x
        np.testing.assert_allclose(after[:-1], before[:-1], rtol=0, atol=1e-9)  # no r(key) moved
        assert after[-1] == pytest.approx(g - before[2], abs=1e-9)  # b took the whole innovation
        assert after[-1] != pytest.approx(before[-1] + mu_b, abs=1.0)  # ... and it was large
    assert results[0] == pytest.approx(results[1], abs=1e-9) == pytest.approx(before[2], abs=1e-9)


@pytest.mark.parametrize("compiled", [True, False])
def test_a_new_state_does_take_a_share_of_g(compiled: bool) -> None:
    """The contrast: a state seen for the first time takes a share of g (the gain is not 0 there)."""
    f = _warmed_filter(compiled, False, last_key=2)
    np.testing.assert_array_equal(f.x, _warmed_filter(compiled, False, last_key=2).x)  # rebuilt exactly
    r = [_warmed_filter(compiled, False, last_key=2).update(5, g) for g in (5.0, -5.0)]
    assert r[0] - r[1] > 0.5 * 10.0


SPEC = TaskSpec(n_states=2, action_sets=((0, 1, 2),) * 2)
GOOD, BAD = 0, 2  # the first robot's locations; g = +1 after GOOD, −1 after BAD


def _first_robot_gap(learner, first: int) -> float:
    """Q(s=0, GOOD) − Q(s=0, BAD) of the robot that chooses first, after 300 steps alternating GOOD and BAD in
    a state that stays the same (s = s' = 0), the other robot always at location 1."""
    for t in range(300):
        a = GOOD if t % 2 == 0 else BAD
        actions = [1, 1]
        actions[first] = a
        learner.learn(0, tuple(actions), 1.0 if a == GOOD else -1.0, 0, False)
    table = learner.q_tables()[first]
    return float(table[0, GOOD] - table[0, BAD])


@pytest.mark.parametrize("compiled", [True, False])
def test_state_key_learners_cannot_tell_actions_apart_in_a_repeated_state(compiled: bool) -> None:
    rng = np.random.default_rng
    seq = SequentialQLearner(SPEC, rng(0), compiled=compiled)
    sqkf = SQKFLearner(SPEC, rng(0), compiled=compiled)
    sqkf_fixed = SQKFLearner(SPEC, rng(0), estimate_noise=False, compiled=compiled)
    first = seq.sequence[0]
    assert sqkf.sequence[0] == sqkf_fixed.sequence[0] == first  # same seed, same order
    gap_g = _first_robot_gap(seq, first)
    assert gap_g > 1.0  # from g: GOOD is worth 2 more per step than BAD, discounted over the step
    for learner in (sqkf, sqkf_fixed):
        assert abs(_first_robot_gap(learner, first)) < 0.01 * gap_g
    ind = IndependentQLearner(SPEC, rng(0), compiled=compiled)
    chang = ChangFilterQLearner(SPEC, rng(0), compiled=compiled)
    gap_ind = _first_robot_gap(ind, 0)
    assert gap_ind > 1.0
    assert abs(_first_robot_gap(chang, 0)) < 0.01 * gap_ind
