"""Malformed actions raise one typed error before the physics advances; finite out-of-range ones are clipped."""

import numpy as np
import pytest

from sqkf.errors import ConfigError
from tasks.mujoco import ActionError

from .helpers import scripted_env

_GOOD = [np.full(2, 1.0)] * 3


@pytest.fixture(scope="module")
def env():
    return scripted_env("perfect")


@pytest.mark.parametrize(
    ("action", "message"),
    [
        ([np.zeros(2)] * 2, r"got 2 command\(s\) of shape\(s\) \[\(2,\), \(2,\)\]; expected a list of 3 "),
        ([np.zeros(2)] * 4, r"got 4 command\(s\)"),
        ([np.zeros(3)] * 3, r"shape\(s\) \[\(3,\), \(3,\), \(3,\)\]"),
        ([np.zeros(1)] * 3, r"shape\(s\) \[\(1,\), \(1,\), \(1,\)\]"),
        (np.zeros(6), r"got 6 command\(s\)"),
        ([np.zeros((2, 1))] * 3, r"shape\(s\) \[\(2, 1\), \(2, 1\), \(2, 1\)\]"),
        ([0.0, 0.0, 0.0], r"shape\(s\) \[\(\), \(\), \(\)\]"),
        ("abc", r"got a string 'abc'"),
        (["ab", "cd", "ef"], r"shape\(s\) \['a string', 'a string', 'a string'\]"),
        ([np.zeros(2), np.zeros(2), np.array([np.inf, 0.0])], r"got non-finite commands \[.*inf"),
        ([np.zeros(2), np.array([np.nan, 0.0]), np.zeros(2)], r"got non-finite commands \[.*nan"),
        (None, r"got NoneType None"),
    ],
)
def test_malformed_actions_raise_before_the_physics_advances(env, action, message):
    env.step(_GOOD)
    time, qpos, ctrl = env.physics.data.time, env.physics.data.qpos.copy(), env.physics.data.ctrl.copy()
    with pytest.raises(ActionError, match=message) as info:
        env.step(action)
    text = str(info.value)
    assert "\n" not in text
    assert ("expected a list of 3 wheel-velocity commands, one per robot, each a finite float array of "
            "shape (2,)") in text
    assert "p3at |v| <= " in text  # the range
    assert isinstance(info.value, ConfigError) and isinstance(info.value, ValueError)
    assert env.physics.data.time == time
    np.testing.assert_array_equal(env.physics.data.qpos, qpos)
    np.testing.assert_array_equal(env.physics.data.ctrl, ctrl)  # nothing written


def test_finite_out_of_range_commands_are_clipped_to_the_spec():
    """Commands beyond the spec move the robots exactly as the spec's bounds do."""
    runs = []
    for scale in (1e6, 1.0):
        env = scripted_env("perfect")
        spec = env.action_spec()
        for _ in range(3):
            env.step([np.array([float(s.maximum), float(s.minimum)]) * scale for s in spec])
        runs.append(env.physics.data.qpos.copy())
    np.testing.assert_array_equal(runs[0], runs[1])


def test_list_of_lists_and_a_2d_array_are_accepted(env):
    env.step([[1.0, 2.0], [1.0, 2.0], [1.0, 2.0]])
    np.testing.assert_array_equal(env.physics.data.ctrl[env.task.robots[1].actuator_ids], [1.0, 2.0])
    env.step(np.full((3, 2), 0.5))
    np.testing.assert_array_equal(env.physics.data.ctrl[env.task.robots[2].actuator_ids], [0.5, 0.5])
