"""Learners: eq. (2) by hand, table shapes and entry counts, conflicts, state_dict, registry, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sqkf.errors import ConfigError
from sqkf.independent import ChangFilterQLearner, IndependentQLearner
from sqkf.registry import LEARNERS, make_learner
from sqkf.sequential import SequentialQLearner, SQKFLearner
from sqkf.spec import TaskSpec
from sqkf.table_size import independent_entries, sequential_entries, team_entries
from sqkf.team import TeamQLearner

SPEC = TaskSpec(n_states=3, action_sets=((0, 1, 2),) * 2)
EPS, MU = 0.5, 0.8


def test_sequential_eq2_by_hand() -> None:
    L = SequentialQLearner(SPEC, np.random.default_rng(0), epsilon=EPS, mu=MU)
    first, second = L.sequence
    T1, T2 = L.q_tables()[first], L.q_tables()[second]
    T1[0, 2] = 1.0
    T1[1] = [0.0, 3.0, -1.0]  # max over Q_1[s'] = 3
    T2[0, 2, 0] = 2.0
    T2[1, 1, 2] = 4.0  # max over the whole (a1, a2) tuple of Q_2[s'] = 4
    actions = [0, 0]
    actions[first], actions[second] = 2, 0
    info = L.learn(0, tuple(actions), 1.5, 1, False)
    assert T1[0, 2] == pytest.approx(0.5 * 1.0 + 0.5 * (1.5 + 0.8 * 3.0))
    assert T2[0, 2, 0] == pytest.approx(0.5 * 2.0 + 0.5 * (1.5 + 0.8 * 4.0))
    np.testing.assert_array_equal(info.local_rewards, [1.5, 1.5])
    assert L.tau == pytest.approx(0.99 * 0.999)
    L.learn(0, tuple(actions), 1.5, 1, True)  # terminal: no bootstrap
    assert T1[0, 2] == pytest.approx(0.5 * 2.45 + 0.5 * 1.5)


@pytest.mark.parametrize("compiled", [True, False])
def test_eq2_max_ignores_unreachable_tuples(compiled: bool) -> None:
    # Position 2's dense table holds tuples that sequential choice never produces (a location taken twice,
    # Ω empty); they stay 0. Every reachable tuple of Q_2[s'] is negative here, so the max as printed (over
    # the whole tuple) is 0, from an unreachable entry, and the reachable max is -0.5.
    def learner(bootstrap: str, omega: frozenset[int] = frozenset()) -> tuple[SequentialQLearner, int]:
        spec = TaskSpec(n_states=3, action_sets=((0, 1, 2),) * 2, omega=omega)
        L = SequentialQLearner(spec, np.random.default_rng(0), epsilon=EPS, mu=MU, bootstrap=bootstrap,
                               compiled=compiled)
        second = L.sequence[1]
        T2 = L.q_tables()[second]
        T2[1] = -3.0
        np.fill_diagonal(T2[1], 0.0)  # (k, k): unreachable with Ω empty
        T2[1, 0, 2] = -0.5  # the best reachable tuple
        return L, second

    actions = (1, 2)
    L, second = learner("reachable")
    L.learn(0, actions, 1.0, 1, False)
    new = L.q_tables()[second][(0, *(actions[r] for r in L.sequence))]
    assert new == pytest.approx(0.5 * 0.0 + 0.5 * (1.0 + 0.8 * -0.5))
    old_L, old_second = learner("all_tuples")
    old_L.learn(0, actions, 1.0, 1, False)
    old = old_L.q_tables()[old_second][(0, *(actions[r] for r in old_L.sequence))]
    assert old == pytest.approx(0.5 * (1.0 + 0.8 * 0.0))  # the unreachable 0 won the max
    assert new != old
    # With Ω = {0, 1, 2} every tuple is reachable again, so the diagonal's 0 enters the max.
    omega_L, omega_second = learner("reachable", frozenset({0, 1, 2}))
    omega_L.learn(0, actions, 1.0, 1, False)
    assert omega_L.q_tables()[omega_second][(0, *(actions[r] for r in omega_L.sequence))] == pytest.approx(old)
    assert omega_L.params["bootstrap"] == "reachable" and old_L.params["bootstrap"] == "all_tuples"


def test_bootstrap_is_checked_and_recorded() -> None:
    with pytest.raises(ConfigError, match=r"bootstrap must be one of \['reachable', 'all_tuples'\], got 'dense'"):
        SequentialQLearner(SPEC, np.random.default_rng(0), bootstrap="dense")
    old = SequentialQLearner(SPEC, np.random.default_rng(0), bootstrap="all_tuples").state_dict()
    del old["bootstrap"]  # a state written before the option existed
    SequentialQLearner(SPEC, np.random.default_rng(0), bootstrap="all_tuples").load_state_dict(old)
    with pytest.raises(ConfigError, match=r"written with bootstrap 'all_tuples'; build the learner with "
                                          r"bootstrap='all_tuples' to continue it \(this one has 'reachable'\)"):
        SequentialQLearner(SPEC, np.random.default_rng(0)).load_state_dict(old)


def test_sqkf_eq2_uses_filter_estimate() -> None:
    L = SQKFLearner(SPEC, np.random.default_rng(0), epsilon=EPS, mu=MU)
    first, _ = L.sequence
    actions = (1, 2)
    info = L.learn(0, actions, 4.2, 1, False)
    r = 4.2 / 2.1  # fresh filter: S = 1 + 1 + 0.1, gain on r(s) = 1/S
    np.testing.assert_allclose(info.local_rewards, [r, r])
    assert L.q_tables()[first][(0, actions[first])] == pytest.approx(0.5 * r)


def test_sqkf_state_action_mode() -> None:
    L = SQKFLearner(SPEC, np.random.default_rng(0), key_mode="state_action", epsilon=EPS)
    L.learn(0, (1, 2), 4.2, 1, False)
    L.learn(0, (0, 2), 1.0, 1, False)
    r = L.learn(0, (1, 2), 4.2, 1, False).local_rewards
    assert r[0] != r[1]  # each robot's filter separates its own action
    assert len(L.reward_model.filters) == 2


def test_independent_eq2_and_conflicts() -> None:
    L = IndependentQLearner(SPEC, np.random.default_rng(0), epsilon=EPS, mu=MU, tau0=0.05, tau_min=0.01)
    L.q_tables()[0][0] = [5.0, 0.0, 0.0]
    L.q_tables()[1][0] = [5.0, 0.0, 1.0]  # both want 0: robot 1 moves to its best free action, 2
    d = L.act(0)
    assert d.actions == (0, 2) and d.conflicts == 1
    L.q_tables()[1][2] = [0.0, 7.0, 0.0]
    L.learn(0, d.actions, 2.0, 2, False)
    assert L.q_tables()[1][0, 2] == pytest.approx(0.5 * 1.0 + 0.5 * (2.0 + 0.8 * 7.0))
    assert L.q_tables()[0][0, 0] == pytest.approx(0.5 * 5.0 + 0.5 * (2.0 + 0.0))


def test_chang_eq2_with_fixed_sigma() -> None:
    L = ChangFilterQLearner(SPEC, np.random.default_rng(0), epsilon=EPS, mu=MU, sigma_w2=0.4)
    info = L.learn(1, (0, 1), 2.4, 2, False)
    r = 2.4 / 2.4  # S = 1 + 1 + 0.4
    np.testing.assert_allclose(info.local_rewards, [r, r])
    assert L.q_tables()[0][1, 0] == pytest.approx(0.5 * r)
    f = L.reward_model.filters[0]
    assert f.noise is None and f.mu_b == 0.0 and f.sigma_w2 == 0.4


def test_team_eq2_and_joint_actions() -> None:
    L = TeamQLearner(SPEC, np.random.default_rng(0), epsilon=EPS, mu=MU)
    assert len(L.joint_actions) == 6 and all(a != b for a, b in L.joint_actions)
    k = L.joint_actions.index((2, 0))
    T = L.q_tables()[0]
    T[1, 3] = 10.0
    L.learn(0, (2, 0), 1.0, 1, False)
    assert T[0, k] == pytest.approx(0.5 * (1.0 + 0.8 * 10.0))
    for _ in range(50):
        a, b = L.act(0).actions
        assert a != b
    with pytest.raises(ConfigError, match=r"joint action \(1, 1\) is not conflict-free"):
        L.learn(0, (1, 1), 1.0, 1, False)


def test_heterogeneous_action_sets_shapes() -> None:
    spec = TaskSpec(n_states=4, action_sets=((0, 1), (1, 2, 3), (4,)))
    L = SequentialQLearner(spec, np.random.default_rng(5))
    seq = L.sequence
    m = [2, 3, 1]
    for pos, robot in enumerate(seq):
        assert L.q_tables()[robot].shape == (4, *[m[r] for r in seq[: pos + 1]])
    for _ in range(20):
        d = L.act(1)
        assert all(a in spec.action_sets[i] for i, a in enumerate(d.actions))
        assert len(set(d.actions)) == 3
        L.learn(1, d.actions, 1.0, 2, False)


@pytest.mark.parametrize("n", [2, 3, 4, 5])
def test_table_entries_match_closed_form(n: int) -> None:
    m, S = 6, 4
    spec = TaskSpec(n_states=S, action_sets=(tuple(range(m)),) * n)
    seq = SequentialQLearner(spec, np.random.default_rng(0))
    by_pos = [seq.q_table_entries()[robot] for robot in seq.sequence]
    team = TeamQLearner(spec, np.random.default_rng(0))
    ind = IndependentQLearner(spec, np.random.default_rng(0))
    cs, ct, ci = sequential_entries(S, n, m), team_entries(S, n, m), independent_entries(S, n, m)
    print(f"n={n}, m={m}, |S|={S}: sequential per position {by_pos} total {sum(by_pos)}; "
          f"team per robot {team.q_table_entries()[0]} total {sum(team.q_table_entries())}; "
          f"independent total {sum(ind.q_table_entries())}")
    assert tuple(by_pos) == cs.per_robot == tuple(S * m**i for i in range(1, n + 1))
    assert sum(by_pos) == cs.total
    joint = math.factorial(m) // math.factorial(m - n)
    assert tuple(team.q_table_entries()) == ct.per_robot == (S * joint,) * n
    assert sum(team.q_table_entries()) == ct.total
    assert tuple(ind.q_table_entries()) == ci.per_robot
    assert team_entries(S, n, m, conflict_free=False).per_robot[0] == S * m**n
    reachable = sequential_entries(S, n, m, conflict_free=True)
    assert reachable.per_robot == tuple(S * math.perm(m, i) for i in range(1, n + 1))
    print(f"  sequential reachable per position {reachable.per_robot} total {reachable.total}")


@pytest.mark.parametrize("name", sorted(LEARNERS))
def test_state_dict_resumes_identically(name: str) -> None:
    spec = TaskSpec(n_states=5, action_sets=((0, 1, 2, 3),) * 3)
    rng_a = np.random.default_rng(9)
    a = make_learner(name, spec, rng_a, **({"window": 201} if name == "sqkf" else {}))
    s = 0
    for t in range(300):
        d = a.act(s)
        s2 = (s + sum(d.actions)) % 5
        a.learn(s, d.actions, float(np.sin(t) + d.actions[0]), s2, False)
        s = s2
    state = a.state_dict()
    for k, v in state.items():
        assert isinstance(v, np.ndarray | int | float | str | bool), k
    b = make_learner(name, spec, np.random.default_rng(123), **({"window": 201} if name == "sqkf" else {}))
    b.load_state_dict(state)
    b.rng = np.random.default_rng()
    b.rng.bit_generator.state = rng_a.bit_generator.state
    for t in range(200):
        da, db = a.act(s), b.act(s)
        assert da == db
        s2 = (s + sum(da.actions)) % 5
        ra = a.learn(s, da.actions, float(np.cos(t)), s2, t % 50 == 49)
        rb = b.learn(s, db.actions, float(np.cos(t)), s2, t % 50 == 49)
        np.testing.assert_array_equal(ra.local_rewards, rb.local_rewards)
        s = s2
    for ta, tb in zip(a.q_tables(), b.q_tables()):
        np.testing.assert_array_equal(ta, tb)


def test_same_seed_same_run() -> None:
    spec = TaskSpec(n_states=4, action_sets=((0, 1, 2),) * 3)

    def run() -> tuple[list[tuple[int, ...]], list[np.ndarray]]:
        L = make_learner("sqkf", spec, np.random.default_rng(42))
        chosen = []
        for t in range(50):
            d = L.act(t % 4)
            L.learn(t % 4, d.actions, float(d.actions[0]), (t + 1) % 4, False)
            chosen.append(d.actions)
        return chosen, L.q_tables()

    (a, ta), (b, tb) = run(), run()
    assert a == b
    for x, y in zip(ta, tb):
        np.testing.assert_array_equal(x, y)


def test_registry() -> None:
    assert set(LEARNERS) == {"sqkf", "sequential_q", "independent_q", "independent_q_chang", "team_q", "sqkf_credit"}
    for name, factory in LEARNERS.items():
        assert factory(SPEC, np.random.default_rng(0)).name == name
    with pytest.raises(ConfigError, match=r"unknown learner 'q'; accepted: \['independent_q', "
                                          r"'independent_q_chang', 'sequential_q', 'sqkf', 'sqkf_credit', 'team_q'\]"):
        make_learner("q", SPEC, np.random.default_rng(0))
    with pytest.raises(ConfigError, match="bad parameters for learner 'team_q'"):
        make_learner("team_q", SPEC, np.random.default_rng(0), key_mode="state")


@pytest.mark.parametrize("name", sorted(LEARNERS))
@pytest.mark.parametrize(("param", "value"), [("epsilon", 0.0), ("epsilon", 1.0), ("mu", -0.1), ("mu", 1.5)])
def test_epsilon_mu_open_unit(name: str, param: str, value: float) -> None:
    with pytest.raises(ConfigError, match=rf"{param} must lie in the open interval \(0, 1\), got {value}"):
        make_learner(name, SPEC, np.random.default_rng(0), **{param: value})


def test_bad_tau_and_window() -> None:
    with pytest.raises(ConfigError, match="tau0 must be > 0, got 0"):
        make_learner("sqkf", SPEC, np.random.default_rng(0), tau0=0)
    with pytest.raises(ConfigError, match="tau_min must be > 0, got -1"):
        make_learner("sequential_q", SPEC, np.random.default_rng(0), tau_min=-1)
    with pytest.raises(ConfigError, match=r"window must be an integer > 200"):
        make_learner("sqkf", SPEC, np.random.default_rng(0), window=200)


def test_empty_action_set_rejected() -> None:
    msg = "action set of robot 1 is empty; each robot needs at least one action"
    with pytest.raises(ConfigError, match=msg):
        TaskSpec(n_states=2, action_sets=((0,), ()))


def test_learn_rejects_foreign_actions() -> None:
    L = SequentialQLearner(SPEC, np.random.default_rng(0))
    msg = r"actions outside the robots' action sets \(robot, action\): \[\(1, 7\)\]"
    with pytest.raises(ConfigError, match=msg):
        L.learn(0, (0, 7), 1.0, 0, False)


@pytest.mark.parametrize("compiled", [True, False])
@pytest.mark.parametrize("bootstrap", ["reachable", "all_tuples"])
@pytest.mark.parametrize(("name", "order"), [("sequential_q", "fixed"), ("sqkf", "fixed"), ("sqkf", "adaptive")])
def test_sequential_running_max_matches_tables(name: str, order: str, bootstrap: str, compiled: bool) -> None:
    # Each step keeps a running max over each Q_i[s] (and the reference path Python mirrors of the tables);
    # both must stay exact.
    spec = TaskSpec(n_states=6, action_sets=((0, 1, 2, 3),) * 3)
    L = make_learner(name, spec, np.random.default_rng(5), order=order, reorder_every=100, bootstrap=bootstrap,
                     compiled=compiled)
    rng = np.random.default_rng(6)
    s = 0
    for t in range(3000):
        d = L.act(s)
        s2 = int(rng.integers(6))
        L.learn(s, d.actions, float(rng.normal() - (t % 3)), s2, t % 40 == 39)
        s = s2
    for pos, table in enumerate(L._tables):
        mask = L._reach_np[pos]
        assert mask.sum() == (24 if bootstrap == "reachable" else 64) or pos < 2
        np.testing.assert_array_equal(L._mx[pos], table.reshape(6, -1)[:, mask].max(axis=1))
        if not compiled:
            np.testing.assert_array_equal(np.asarray(L._flat[pos]), table.ravel())
            np.testing.assert_array_equal(np.asarray(L._max[pos]), L._mx[pos])
    # Edits through q_tables() are seen by the next step.
    first = L.sequence[0]
    L.q_tables()[first][1] = [-50.0, -50.0, 100.0, -50.0]
    assert L.act(1).actions[first] == 2
