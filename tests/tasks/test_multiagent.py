"""PettingZoo interfaces over decision-level worlds: the API tests, masks, the conflict rule and seeding."""

from __future__ import annotations

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, seed_test

from sqkf.availability import available_actions
from sqkf.errors import ConfigError
from sqkf.spec import TaskSpec
from tasks.interface import DecisionWorld, StepResult
from tasks.multiagent import DecisionAECEnv, DecisionParallelEnv
from tasks.planar.world import PlanarWorld


class TinyWorld(DecisionWorld):
    """Two robots with different action sets and a shared location (Ω = {2}); rounds last 5 steps.

    The state is the step count; the reward is the sum of the actions, so the tests can check what was executed.
    """

    name = "tiny"

    def __init__(self) -> None:
        self._spec = TaskSpec(n_states=6, action_sets=((0, 1, 2), (1, 2, 3)), omega=frozenset({2}),
                              robot_names=("lead_0", "follow_1"))
        self._t = 0

    @property
    def spec(self) -> TaskSpec:
        return self._spec

    def reset(self, rng: np.random.Generator) -> int:
        self._t = 0
        return 0

    def step(self, actions: tuple[int, ...]) -> StepResult:
        self._t += 1
        info = {"reward_terms": {"sum": float(sum(actions))}, "difference_rewards": np.full(2, np.nan),
                "success": False, "stalled": False, "box_pose": np.zeros(3), "actions": tuple(actions)}
        return StepResult(self._t, float(sum(actions)), False, self._t >= 5, info)


@pytest.mark.parametrize("make_world", [PlanarWorld, TinyWorld])
def test_parallel_api_test_passes(make_world):
    parallel_api_test(DecisionParallelEnv(make_world()), num_cycles=1000)


@pytest.mark.parametrize("make_world", [PlanarWorld, TinyWorld])
def test_aec_api_test_passes(make_world):
    api_test(DecisionAECEnv(make_world()), num_cycles=1000)


def test_same_seed_same_episode():
    seed_test(lambda: DecisionAECEnv(PlanarWorld()), num_cycles=300)
    parallel_seed_test(lambda: DecisionParallelEnv(PlanarWorld()), num_cycles=300)


def test_aec_random_masked_policy_never_picks_an_unavailable_location():
    env = DecisionAECEnv(PlanarWorld())
    spec = env.unwrapped._r.spec
    policy_rng = np.random.default_rng(1)
    steps = 0
    for episode in range(5):
        env.reset(seed=episode)
        chosen: dict[int, int] = {}  # world robot index -> location, this step
        for agent in env.agent_iter():
            obs, _reward, terminated, truncated, info = env.last()
            if terminated or truncated:
                env.step(None)
                continue
            i = spec.robot_names.index(agent)
            # Δ_i from the sqkf library, from the choices the observation shows: the paper's rule, checked
            # independently of the environment's own mask.
            seen = {j: int(c) for j, c in enumerate(obs["observation"][1:]) if c < spec.n_actions}
            assert seen == chosen
            earlier = list(chosen.values())
            delta = available_actions(spec.action_sets[i], earlier, spec.omega)
            assert np.flatnonzero(obs["action_mask"]).tolist() == list(delta)
            a = int(policy_rng.choice(np.flatnonzero(obs["action_mask"])))
            assert a in delta
            env.step(a)
            chosen[i] = a
            if len(chosen) == spec.n_robots:
                executed = [env.infos[name]["executed_action"] for name in spec.robot_names]
                assert len(set(executed)) == spec.n_robots  # Ω is empty: no location shared
                assert all(env.infos[name]["conflicts"] == 0 for name in spec.robot_names)
                chosen = {}
                steps += 1
    assert steps >= 50


def test_aec_order_comes_from_the_seed_and_robots_see_earlier_choices():
    orders = set()
    for seed in range(8):
        a, b = DecisionAECEnv(PlanarWorld()), DecisionAECEnv(PlanarWorld())
        a.reset(seed=seed)
        b.reset(seed=seed)
        assert a.order == b.order
        assert a.order == np.random.default_rng(seed).permutation(3).tolist()
        orders.add(tuple(a.order))
        a.reset()  # no new seed: the run's order stays
        assert a.order == b.order
    assert len(orders) > 1

    env = DecisionAECEnv(PlanarWorld(), order=(2, 0, 1))
    env.reset(seed=0)
    names = PlanarWorld().spec.robot_names
    assert env.agent_selection == names[2]
    env.step(4)
    assert env.agent_selection == names[0]
    obs = env.observe(names[0])
    assert obs["observation"][1:].tolist() == [6, 6, 4]  # robot 2 chose 4; 6 = not yet
    assert obs["action_mask"].tolist() == [1, 1, 1, 1, 0, 1]
    with pytest.raises(ConfigError, match="already taken"):
        env.step(4)
    with pytest.raises(ConfigError, match="permutation"):
        DecisionAECEnv(PlanarWorld(), order=(0, 0, 1))


def test_aec_shared_location_in_omega_stays_available():
    env = DecisionAECEnv(TinyWorld(), order=(0, 1))
    env.reset(seed=0)
    env.step(2)  # 2 is in Ω: the follower may take it too
    assert env.observe("follow_1")["action_mask"].tolist() == [0, 1, 1, 1]
    env.step(2)
    assert env.rewards == {"lead_0": 4.0, "follow_1": 4.0}
    env.reset(seed=0)
    env.step(1)  # 1 is not in Ω: taken
    assert env.observe("follow_1")["action_mask"].tolist() == [0, 0, 1, 1]
    with pytest.raises(ConfigError, match="not in the action set"):
        env.step(0)


def test_parallel_conflict_rule_and_team_reward():
    env = DecisionParallelEnv(PlanarWorld())
    names = env.possible_agents
    obs, _ = env.reset(seed=3)
    assert all(o["action_mask"].tolist() == [1] * 6 for o in obs.values())
    _, rewards, _, _, infos = env.step({names[0]: 2, names[1]: 2, names[2]: 0})
    # Robot 0 keeps 2; robot 1 wanted 2 too and moves to the first free location of its Λ: 0; robot 2 then
    # finds 0 taken and moves to 1.
    assert [infos[a]["executed_action"] for a in names] == [2, 0, 1]
    assert [infos[a]["requested_action"] for a in names] == [2, 2, 0]
    assert all(infos[a]["conflicts"] == 2 for a in names)
    assert len(set(rewards.values())) == 1

    # The reward is the world's own g for the executed joint action.
    world = PlanarWorld()
    world.reset(np.random.default_rng(3))
    result = world.step((2, 0, 1))
    assert rewards[names[0]] == result.reward
    assert infos[names[1]]["difference_reward"] == result.info["difference_rewards"][1]

    with pytest.raises(ConfigError, match="missing"):
        env.step({names[0]: 1})
    with pytest.raises(ConfigError, match="not in the action set"):
        env.step({names[0]: 7, names[1]: 1, names[2]: 3})
    with pytest.raises(ConfigError, match="integer"):
        env.step({names[0]: 1.5, names[1]: 1, names[2]: 3})


def test_parallel_random_masked_policy_executes_distinct_locations():
    env = DecisionParallelEnv(PlanarWorld())
    rng = np.random.default_rng(0)
    conflicts = steps = 0
    for episode in range(3):
        obs, _ = env.reset(seed=100 + episode)
        while env.agents:
            actions = {a: int(rng.choice(np.flatnonzero(obs[a]["action_mask"]))) for a in env.agents}
            obs, _, _, _, infos = env.step(actions)
            executed = [infos[a]["executed_action"] for a in env.possible_agents]
            assert len(set(executed)) == len(executed)
            moved = sum(infos[a]["executed_action"] != infos[a]["requested_action"] for a in env.possible_agents)
            assert moved == infos[env.possible_agents[0]]["conflicts"]
            conflicts += moved
            steps += 1
    assert steps > 20 and conflicts > 0


def test_bad_world_and_seed_are_config_errors():
    with pytest.raises(ConfigError, match="DecisionWorld"):
        DecisionParallelEnv(object())
    with pytest.raises(ConfigError, match="seed"):
        DecisionAECEnv(PlanarWorld()).reset(seed=-1)


def test_api_tests_pass_on_the_mujoco_decision_world():
    # The physics world behind the same wrappers: a few cycles (each decision drives the robots in MuJoCo), short
    # pushes to keep it quick.
    from tasks.mujoco.control.executor import ExecutorConfig
    from tasks.mujoco.decision_world import MujocoDecisionWorld

    world = MujocoDecisionWorld(preset="perfect", state="privileged", executor=ExecutorConfig(push_duration=0.5))
    parallel_api_test(DecisionParallelEnv(world), num_cycles=2)
    api_test(DecisionAECEnv(world), num_cycles=2)
