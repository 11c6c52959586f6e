import math

import numpy as np
import pytest

from tasks.reward import RewardWeights, global_reward, global_reward_total


def test_worked_example():
    w = RewardWeights(progress=3.0, rotation=0.5, collision=1.0, goal=10.0, time=0.1)
    terms = global_reward(w, distance_before=2.0, distance_after=1.8, yaw_change=-0.2, collided=True,
                          reached=False, noise=0.05)
    assert terms.progress == pytest.approx(0.6)
    assert terms.rotation == pytest.approx(-0.1)
    assert terms.collision == -1.0
    assert terms.goal == 0.0
    assert terms.noise == 0.05
    assert terms.total == pytest.approx(0.6 - 0.1 - 1.0 + 0.05 - 0.1)
    assert terms.time == -0.1 and terms.stall == 0.0  # stall only on a stalling step
    assert set(terms.as_dict()) == {"progress", "rotation", "collision", "goal", "time", "stall", "noise"}


def test_time_and_stall_penalties():
    w = RewardWeights(time=0.1, stall=2.0)
    terms = global_reward(w, 2.0, 2.0, 0.0, False, False, stalled=True)
    assert terms.time == -0.1
    assert terms.stall == -2.0
    assert terms.total == pytest.approx(-2.1)
    assert global_reward_total(w, 2.0, 2.0, 0.0, False, False, stalled=True) == pytest.approx(-2.1)


def test_terms_sum_to_total_and_match_fast_path():
    rng = np.random.default_rng(3)
    w = RewardWeights(time=0.05, stall=1.5)
    for _ in range(500):
        d0, d1 = rng.uniform(0, 8, size=2)
        dyaw = rng.normal()
        collided, reached, stalled = (bool(v) for v in rng.random(3) < (0.3, 0.1, 0.1))
        terms = global_reward(w, d0, d1, dyaw, collided, reached, float(rng.normal()), stalled)
        assert math.isclose(sum(terms.as_dict().values()), terms.total, abs_tol=1e-12)
        fast = global_reward_total(w, d0, d1, dyaw, collided, reached, stalled)
        assert math.isclose(fast, terms.total - terms.noise, abs_tol=1e-12)
