"""Observables: ground truth only in the privileged group, and dm_control's options honoured or rejected."""

import numpy as np
import pytest

from sqkf.errors import ConfigError
from tasks.mujoco import make_env
from tasks.mujoco.entities import PRIVILEGED

_N = 25  # physics steps per control step (4 ms, 100 ms)


def _drive(env, steps: int, seed: int = 0) -> list:
    rs = np.random.RandomState(seed)
    return [env.step([rs.uniform(-4.0, 4.0, size=2) for _ in range(3)]).observation for _ in range(steps)]


def test_ground_truth_is_not_in_the_robots_observations_by_default():
    env = make_env("realistic", seed=0)
    for obs in env.reset().observation:
        assert "wheel_slip" not in obs
        assert not [key for key in obs if key.startswith("privileged_")]
    assert len(env.task.slip_ratios(env.physics)) == 3  # still available for analysis


def test_privileged_observables_give_the_true_slip_and_pose():
    env = make_env("realistic", seed=0, privileged_observations=True)
    env.reset()
    obs = _drive(env, 5)[-1]
    for i, o in enumerate(obs):
        assert set(PRIVILEGED) <= set(o)
        np.testing.assert_allclose(o["privileged_wheel_slip"], env.task.slip_ratios(env.physics)[i], atol=1e-12)
        np.testing.assert_allclose(o["privileged_pose"], env.task.true_poses(env.physics)[i], atol=1e-12)


@pytest.mark.parametrize(
    ("name", "option", "value", "message"),
    [
        ("gyro", "buffer_size", 3, r"update_interval must be an integer multiple of 25 \(or, with buffer_size 1, a "
                                   r"divisor of 25\), got 1"),
        ("compass", "delay", 5, r"delay must be an integer multiple of 25 \(>= 0\), got 5"),
        ("laser", "update_interval", 30, r"update_interval must be an integer multiple of 25 .*got 30"),
        ("wheel_encoders", "update_interval", lambda: 25, r"update_interval must be an integer"),
        ("pose_estimate", "delay", lambda: 25, r"delay must be an integer multiple"),
    ],
)
def test_options_a_control_step_reading_cannot_honour_are_rejected(name, option, value, message):
    env = make_env("perfect", seed=0)
    setattr(getattr(env.task.robots[1].observables, name), option, value)
    with pytest.raises(ConfigError, match=rf"observable p3dx_1/{name} reads a value written once per control "
                                          rf"step \(25 physics steps\): {message}") as info:
        env.reset()
    assert "\n" not in str(info.value)


def test_buffer_delay_and_aggregator_over_whole_control_steps_are_honoured():
    """A buffer of the last 3 compass readings (one per control step), the accelerometer delayed by one
    control step, and the mean of the last 2 gyro readings equal the plain readings of a twin environment."""
    plain = make_env("realistic", seed=2)
    plain.reset()
    want = _drive(plain, 6)
    env = make_env("realistic", seed=2)
    rb = env.task.robots[1].observables
    rb.compass.configure(update_interval=_N, buffer_size=3)
    rb.accelerometer.configure(delay=_N)
    rb.gyro.configure(update_interval=_N, buffer_size=2, aggregator="mean")
    env.reset()
    got = _drive(env, 6)
    for t in range(3, 6):
        np.testing.assert_array_equal(np.ravel(got[t][1]["compass"]),
                                      [want[k][1]["compass"][0] for k in (t - 2, t - 1, t)])
        np.testing.assert_array_equal(got[t][1]["accelerometer"], want[t - 1][1]["accelerometer"])
        np.testing.assert_allclose(got[t][1]["gyro"], (want[t - 1][1]["gyro"] + want[t][1]["gyro"]) / 2, atol=1e-15)
        np.testing.assert_array_equal(got[t][1]["pose_estimate"], want[t][1]["pose_estimate"])  # unchanged


@pytest.mark.parametrize("interval_steps", [1, 3])
def test_the_laser_update_interval_is_its_scan_period(interval_steps):
    """A laser update interval of k control steps casts a new (noisy) scan every k control steps."""
    env = make_env("realistic", seed=1)
    for robot in env.task.robots:
        robot.observables.laser.update_interval = interval_steps * _N
    env.reset()
    scans = [obs[0]["laser"] for obs in _drive(env, 6)]
    for t in range(1, 6):
        new = not np.array_equal(scans[t], scans[t - 1])
        assert new == ((t + 1) % interval_steps == 0), t


def test_robots_with_different_laser_intervals_are_rejected():
    env = make_env("perfect", seed=0)
    env.task.robots[2].observables.laser.update_interval = 4 * _N
    with pytest.raises(ConfigError, match=r"the laser observables of all robots must share one update_interval "
                                          r"\(the team scans together\), got \[50, 100\]"):
        env.reset()


def test_dead_reckoning_starts_from_an_imperfect_surveyed_pose():
    """``realistic``: the start estimate errs by about 2 cm per axis and 1 degree (drawn per start from the
    odometry stream, so the layouts stay the same); ``perfect`` and ground-truth localization: no error."""
    errors = {}
    layouts = {}
    for preset, overrides in (("realistic", {}), ("perfect", {}), ("realistic", {"localization": "ground_truth"})):
        env = make_env(preset, seed=6, **overrides)
        env.reset()
        layouts[(preset, str(overrides))] = dict(env.task.episode_parameters)
        samples = []
        for _ in range(25):
            env.task.place(env.physics)  # a new start: a new survey
            samples.append(env.task.pose_errors(env.physics))
        errors[(preset, str(overrides))] = np.concatenate(samples)
    realistic = errors[("realistic", "{}")]
    assert 0.014 < realistic[:, :2].std() < 0.027
    assert np.radians(0.7) < realistic[:, 2].std() < np.radians(1.35)
    np.testing.assert_allclose(errors[("perfect", "{}")], 0.0, atol=1e-12)
    np.testing.assert_allclose(errors[("realistic", "{'localization': 'ground_truth'}")], 0.0, atol=1e-12)
    first, *others = layouts.values()
    for other in others:
        assert other["goal"] == first["goal"] and other["obstacles"] == first["obstacles"]
