"""dm_env conformance for every noise preset, multi-agent specs, friction reaching the contacts, bad input."""

import unittest

import numpy as np
import pytest
from dm_env import test_utils

from sqkf.errors import ConfigError
from tasks.mujoco import BoxPushing, CommsConfig, make_env, preset_names
from tasks.mujoco.config import MujocoTaskConfig, Randomization

from .helpers import scripted_env, settle


class _Conformance(test_utils.EnvironmentTestMixin):
    PRESET = "realistic"

    def make_object_under_test(self):
        # A short time limit, so that the mixin's action sequences reach LAST and the reset after it.
        return make_env(self.PRESET, seed=0, time_limit=1.0)

    def make_action_sequence(self):
        rs = np.random.RandomState(0)
        spec = self.environment.action_spec()
        for _ in range(25):
            yield [rs.uniform(s.minimum, s.maximum, size=s.shape) for s in spec]


for _preset in preset_names():
    _name = f"TestConformance_{_preset}"
    globals()[_name] = type(_name, (_Conformance, unittest.TestCase), {"PRESET": _preset})


def test_specs_are_per_robot_lists():
    env = make_env("perfect", seed=0)
    actions = env.action_spec()
    observations = env.observation_spec()
    assert isinstance(actions, list) and len(actions) == 3
    assert isinstance(observations, list) and len(observations) == 3
    assert [a.shape for a in actions] == [(2,), (2,), (2,)]
    assert observations[0]["wheel_encoders"].shape == (4,)  # the 3-AT
    assert observations[1]["wheel_encoders"].shape == (2,)
    assert observations[0]["laser"].shape == (181,)
    assert "onboard_camera" not in observations[0]
    assert isinstance(env.reward_spec(), list) and len(env.reward_spec()) == 3
    ts = env.reset()
    assert ts.observation[2]["pose_estimate"].shape == (3,)


def _wheel_contact_friction(physics, robot):
    d = physics.data
    geoms = set(robot.wheel_geom_ids.tolist())
    return [d.contact.friction[i, 0] for i in range(d.ncon)
            if d.contact.geom1[i] in geoms or d.contact.geom2[i] in geoms]


@pytest.mark.parametrize("mu", [0.3, 0.9])
def test_wheel_friction_reaches_the_contacts(mu):
    env = scripted_env("perfect", wheel_friction=mu)
    settle(env)
    frictions = _wheel_contact_friction(env.physics, env.task.robots[1])
    assert frictions and np.allclose(frictions, mu), frictions


def test_randomized_friction_changes_between_episodes():
    env = make_env("realistic", seed=1, randomization=Randomization(wheel_friction=(0.3, 1.0)))
    seen = []
    for _ in range(3):
        env.reset()
        env.step([np.zeros(2)] * 3)
        seen.append(_wheel_contact_friction(env.physics, env.task.robots[2])[0])
        assert seen[-1] == pytest.approx(env.task.episode_parameters["wheel_friction"])
    assert len(set(np.round(seen, 6))) == 3


def test_episode_randomization_without_recompiling():
    env = make_env("realistic", seed=2)
    env.reset()
    physics_id = id(env.physics.model.ptr)
    params = []
    for _ in range(4):
        env.reset()
        params.append(env.task.episode_parameters)
    assert id(env.physics.model.ptr) == physics_id
    assert len({p["box_mass"] for p in params}) == 4
    assert len({len(p["obstacles"]) for p in params} | {-1}) >= 2
    lo, hi = env.task.config.definition.obstacle_count_range
    assert all(0 <= len(p["obstacles"]) <= hi for p in params)


def test_ground_truth_localization_option():
    env = scripted_env("realistic", localization="ground_truth")
    ts = env.step([np.full(2, 3.0)] * 3)
    np.testing.assert_allclose(ts.observation[1]["pose_estimate"], env.task.true_poses(env.physics)[1])
    assert MujocoTaskConfig().localization == "dead_reckoning"


def test_peers_share_pose_estimates_and_scans():
    env = scripted_env("realistic")
    steps = [env.step([np.full(2, 2.0)] * 3) for _ in range(3)]
    obs = steps[-1].observation
    np.testing.assert_array_equal(obs[0]["peer_pose_estimates"][0], obs[1]["pose_estimate"])
    np.testing.assert_array_equal(obs[2]["peer_pose_estimates"], [obs[0]["pose_estimate"], obs[1]["pose_estimate"]])
    np.testing.assert_array_equal(obs[0]["peer_message_age"], [0, 0])
    # A scan is shared in the message after it was taken (scans every second control step).
    np.testing.assert_array_equal(obs[2]["peer_laser"][1], steps[1].observation[1]["laser"])
    np.testing.assert_array_equal(obs[1]["peer_sonar"][0], np.asarray(steps[1].observation[0]["sonar"]))


def test_comms_delay_and_drop_in_the_task():
    env = scripted_env("perfect", comms=CommsConfig(delay=2, drop_prob=0.3))
    ages = [env.step([np.full(2, 2.0)] * 3).observation[0]["peer_message_age"] for _ in range(30)]
    assert ages[0][0] == -1  # nothing delivered yet
    assert min(a.min() for a in ages[5:]) >= 2
    assert env.task.sensors.channel.dropped_count > 0


def test_batched_and_substep_stepping_are_identical():
    """The one-call physics step of a control step gives the same trajectory as composer's substep loop."""
    rs = np.random.RandomState(5)
    actions = [[rs.uniform(-5, 5, size=2) for _ in range(3)] for _ in range(20)]
    finals = []
    for batched in (True, False):
        env = make_env("realistic", seed=3)
        env.reset()
        if not batched:
            env._substeps_are_trivial = lambda: False
        for a in actions:
            env.step(a)
        finals.append(env.physics.data.qpos.copy())
    np.testing.assert_array_equal(finals[0], finals[1])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"preset": "shiny"}, r"unknown sensor noise preset 'shiny'; accepted: perfect, realistic, noisy"),
        ({"localization": "gps"}, r"unknown localization 'gps'; accepted: dead_reckoning, ground_truth"),
        ({"model_paths": {"box": "/nonexistent/box.xml"}},
         r"model file for 'box' not found: '/nonexistent/box.xml'; expected an existing MJCF file"),
        ({"seed": -1}, r"seed must be an integer >= 0"),
        ({"colour": "red"}, r"unknown MuJoCo world option\(s\) \['colour'\]; accepted: "),
    ],
)
def test_bad_input_raises_config_error(kwargs, message):
    with pytest.raises(ConfigError, match=message) as info:
        make_env(**kwargs)
    assert "\n" not in str(info.value)


def test_negative_friction_and_noise_rejected():
    with pytest.raises(ConfigError, match=r"wheel_friction must be a \(min, max\) pair of finite numbers with "
                                          r"0.0 <= min <= max \(friction coefficient\), got \(-0.1, 1.0\)"):
        Randomization(wheel_friction=(-0.1, 1.0))
    with pytest.raises(ConfigError, match=r"box_mass must be a \(min, max\) pair"):
        Randomization(box_mass=(5.0, 2.0))
    from tasks.mujoco import SensorNoise
    with pytest.raises(ConfigError, match=r"laser_noise_std must be a finite number >= 0, got -1"):
        make_env(SensorNoise(laser_noise_std=-1))


def test_broken_model_file(tmp_path):
    bad = tmp_path / "broken.xml"
    bad.write_text("<mujoco><worldbody><body></mujoco>")
    with pytest.raises(ConfigError, match=r"cannot load model 'pioneer3dx' from") as info:
        BoxPushing(model_paths={"pioneer3dx": str(bad)})
    assert "\n" not in str(info.value)


def test_exports_resolve():
    import tasks.mujoco as pkg

    for name in pkg.__all__:
        assert getattr(pkg, name) is not None


def test_fast_environment_matches_plain_composer_environment():
    """The fast updater and the one-call physics step change nothing: observations, rewards and states are
    bit-identical to dm_control's own ``composer.Environment`` running the same task and seed."""
    from dm_control import composer

    from tasks.mujoco import make_task

    rs = np.random.RandomState(6)
    actions = [[rs.uniform(-6, 6, size=2) for _ in range(3)] for _ in range(12)]
    runs = []
    for fast in (True, False):
        if fast:
            env = make_env("realistic", seed=11)
        else:
            task = make_task(preset="realistic", layout_seed=11)
            env = composer.Environment(task, time_limit=task.config.time_limit, random_state=11,
                                       strip_singleton_obs_buffer_dim=True, recompile_mjcf_every_episode=False)
        steps = [env.reset()] + [env.step(a) for a in actions]
        runs.append((steps, env.physics.data.qpos.copy()))
    (fast_steps, fast_qpos), (plain_steps, plain_qpos) = runs
    np.testing.assert_array_equal(fast_qpos, plain_qpos)
    for a, b in zip(fast_steps, plain_steps):
        assert a.step_type == b.step_type and a.reward == b.reward
        for oa, ob in zip(a.observation, b.observation):
            assert oa.keys() == ob.keys()
            for key in oa:
                np.testing.assert_array_equal(oa[key], ob[key], err_msg=key)


def test_seed_may_be_a_generator():
    qpos = []
    for _ in range(2):
        env = make_env("realistic", seed=np.random.default_rng(42))
        env.reset()
        qpos.append(env.physics.data.qpos.copy())
    np.testing.assert_array_equal(qpos[0], qpos[1])


def test_observations_are_independent_arrays():
    """Observations handed out without a copy still belong to the caller alone: writing into them changes
    neither later observations nor the task's own state."""
    env = scripted_env("realistic")
    zero = [np.zeros(2)] * 3
    env.step(zero)
    first = env.step(zero).observation  # a scan step (laser every second control step)
    errors = env.task.pose_errors(env.physics).copy()
    kept = {key: np.array(first[1][key]) for key in first[1]}
    for obs in first:
        for value in obs.values():
            value[...] = -7.0
    np.testing.assert_array_equal(env.task.pose_errors(env.physics), errors)
    second = env.step(zero).observation  # no scan: the laser and sonar keep the last scan
    np.testing.assert_array_equal(second[1]["laser"], kept["laser"])
    np.testing.assert_array_equal(second[1]["sonar"], kept["sonar"])
    np.testing.assert_array_equal(second[1]["goal_position"], kept["goal_position"])
    for key, value in second[1].items():
        assert not np.any(value == -7.0), key


def test_a_physics_warning_in_a_control_step_raises_physics_error():
    """The environment steps the physics itself (``_step_physics``); a MuJoCo warning still ends in dm_control's
    PhysicsError, naming the warning."""
    from dm_control.rl import control

    env = scripted_env("perfect")
    env.physics.data.qvel[0] = np.nan
    with pytest.raises(control.PhysicsError, match="mjWARN_BADQPOS"):
        env.step([np.zeros(2)] * 3)
