"""Boltzmann selection (eq. 1 with τ), the temperature schedule, Δ_i and the robot order."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chisquare

from sqkf.availability import available_actions
from sqkf.boltzmann import TemperatureSchedule, boltzmann_probabilities
from sqkf.errors import ConfigError, NoAvailableActionError
from sqkf.order import RobotOrder
from sqkf.sequential import SequentialQLearner
from sqkf.spec import TaskSpec


def test_probabilities_match_eq1() -> None:
    q = np.array([0.3, -1.0, 2.0, 0.0])
    p = boltzmann_probabilities(q, 0.7)
    e = np.exp(q / 0.7)
    np.testing.assert_allclose(p, e / e.sum(), rtol=1e-14)


def test_probabilities_stable_for_large_q() -> None:
    p = boltzmann_probabilities([1000.0, 999.0], 0.01)
    assert np.isfinite(p).all() and p.sum() == pytest.approx(1.0)
    assert p[0] == pytest.approx(1.0)


@pytest.mark.parametrize("tau", [0.0, -0.5])
def test_tau_must_be_positive(tau: float) -> None:
    with pytest.raises(ConfigError, match=f"tau must be > 0, got {tau}"):
        boltzmann_probabilities([1.0], tau)
    with pytest.raises(ConfigError, match=f"tau0 must be > 0, got {tau}"):
        TemperatureSchedule(tau0=tau)


def test_temperature_schedule() -> None:
    t = TemperatureSchedule()
    assert t.tau == 0.99
    t.step()
    assert t.tau == pytest.approx(0.99 * 0.999)
    for _ in range(10_000):
        t.step()
    assert t.tau == 0.01  # floor reached after ~4,600 steps
    assert TemperatureSchedule(decay=1.0).step() == 0.99
    with pytest.raises(ConfigError, match=r"tau_decay must lie in \(0, 1\] \(1 keeps τ constant\), got 1.5"):
        TemperatureSchedule(decay=1.5)
    with pytest.raises(ConfigError, match="tau_min must be <= tau0 = 0.99, got 2"):
        TemperatureSchedule(tau_min=2)


def test_sequential_choice_frequencies_chi_square() -> None:
    """Robot 1 samples over all of Λ; robot 2 over Δ_2 = Λ − {a1}. Counts vs eq. (1), fixed seed."""
    spec = TaskSpec(n_states=1, action_sets=((0, 1, 2, 3),) * 2)
    learner = SequentialQLearner(spec, np.random.default_rng(3))
    first, second = learner.sequence
    q1 = np.array([0.5, 0.0, -0.4, 0.2])
    learner.q_tables()[first][0] = q1
    q2 = np.array([0.0, 0.9, 0.3, -0.2])  # over robot 2's actions given a1 = 0
    learner.q_tables()[second][0, 0] = q2
    learner.q_tables()[second][0, 1:] = -5.0
    n = 20_000
    c1 = np.zeros(4)
    c2 = np.zeros(4)
    for _ in range(n):
        a = learner.act(0).actions
        c1[a[first]] += 1
        if a[first] == 0:
            c2[a[second]] += 1
    assert chisquare(c1, n * boltzmann_probabilities(q1, 0.99)).pvalue > 1e-3
    assert c2[0] == 0  # taken by robot 1, Ω empty
    p2 = boltzmann_probabilities(q2[1:], 0.99)
    assert chisquare(c2[1:], c2.sum() * p2).pvalue > 1e-3


def test_available_actions_omega_empty_and_not() -> None:
    assert available_actions((0, 1, 2, 3), [1, 3], ()) == (0, 2)
    assert available_actions((0, 1, 2, 3), [1, 3], {1}) == (0, 1, 2)
    assert available_actions((4, 5), [1, 3], ()) == (4, 5)  # heterogeneous sets
    assert available_actions((0, 1), [], ()) == (0, 1)


def test_available_actions_errors() -> None:
    with pytest.raises(ConfigError, match="action set is empty; each robot needs at least one action"):
        available_actions((), [1])
    with pytest.raises(NoAvailableActionError, match=r"no action available for robot 2: every action in "
                                                     r"\[0, 1\] was already taken"):
        available_actions((0, 1), [0, 1], (), robot=2)


def test_learner_raises_when_delta_empty() -> None:
    spec = TaskSpec(n_states=2, action_sets=((0,), (0,)))
    msg = r"no action available for robot \d at sequence position 1"
    with pytest.raises(NoAvailableActionError, match=msg):
        SequentialQLearner(spec, np.random.default_rng(0)).act(0)
    ok = SequentialQLearner(TaskSpec(n_states=2, action_sets=((0,), (0,)), omega=frozenset({0})),
                            np.random.default_rng(0))
    assert ok.act(0).actions == (0, 0)  # Ω lets both take 0


def test_fixed_order_from_rng() -> None:
    o = RobotOrder(5, np.random.default_rng(11))
    assert o.sequence == np.random.default_rng(11).permutation(5).tolist()
    assert not o.observe([1.0] * 5)


def test_adaptive_order_resorts_best_first() -> None:
    o = RobotOrder(3, np.random.default_rng(0), "adaptive", reorder_every=4)
    for _ in range(3):
        assert not o.observe([0.0, 2.0, 1.0])
    o.observe([0.0, 2.0, 1.0])
    assert o.sequence == [1, 2, 0]
    with pytest.raises(ConfigError, match=r"order must be one of \['fixed', 'adaptive'\], got 'x'"):
        RobotOrder(3, np.random.default_rng(0), "x")


def test_adaptive_needs_equal_action_sets() -> None:
    spec = TaskSpec(n_states=2, action_sets=((0, 1), (1, 2)))
    with pytest.raises(ConfigError, match="order 'adaptive' needs all robots to have the same action set"):
        SequentialQLearner(spec, np.random.default_rng(0), order="adaptive")
