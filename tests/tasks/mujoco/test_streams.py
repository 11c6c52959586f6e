"""Random streams: each random process draws from its own, and the layouts are the shared sampler's."""

import numpy as np
import pytest

from tasks.layout import LayoutStream
from tasks.mujoco import CommsConfig, make_env


def _episode_starts(env, episodes: int, steps: int = 10) -> list[dict]:
    """Per episode: its parameters and start box pose, after ``steps`` control steps of the last episode."""
    starts = []
    rs = np.random.RandomState(1)
    for _ in range(episodes):
        env.reset()
        starts.append({**env.task.episode_parameters, "box": env.task.box_pose(env.physics)})
        for _ in range(steps):
            env.step([rs.uniform(-3.0, 3.0, size=2) for _ in range(3)])
    return starts


@pytest.mark.parametrize("seed", [0, 7])
def test_episode_layouts_are_the_shared_samplers(seed):
    """``make_env(seed=k)``'s episodes 1..3 start from the first three layouts of ``tasks.layout`` for seed k,
    the layouts the planar world's rounds of seed k start from."""
    env = make_env("perfect", seed=seed)
    layouts = LayoutStream(env.task.config.definition, seed).take(3)
    for start, layout in zip(_episode_starts(env, 3, steps=2), layouts):
        np.testing.assert_allclose(start["box"], layout.box_pose, atol=1e-9)
        assert start["goal"] == pytest.approx(layout.goal)
        assert [o[0] for o in start["obstacles"]] == [o.kind for o in layout.obstacles]
        np.testing.assert_allclose([o[1:] for o in start["obstacles"]] or np.zeros((0, 3)),
                                   [(o.x, o.y, o.radius) for o in layout.obstacles] or np.zeros((0, 3)))


def test_a_lossy_channel_changes_no_layout_and_no_physics():
    """With one seed, an ideal and a lossy channel start every episode from the same layout, physics and
    pushing locations (message drops draw from the comms stream, not the environment's random state)."""
    ideal = _episode_starts(make_env("realistic", seed=3), 3)
    lossy_env = make_env("realistic", seed=3, comms=CommsConfig(drop_prob=0.3))
    lossy = _episode_starts(lossy_env, 3)
    assert lossy_env.task.sensors.channel.dropped_count > 0
    for a, b in zip(ideal, lossy):
        assert a.keys() == b.keys()
        for key in a:
            np.testing.assert_array_equal(np.asarray(a[key], dtype=object), np.asarray(b[key], dtype=object),
                                          err_msg=key)


def test_switching_a_sensor_off_changes_nothing_else():
    """Without the lasers, the proprioception, dead reckoning and sonar readings are the same, step by step."""
    runs = []
    for laser in (True, False):
        env = make_env("noisy", seed=4)
        for robot in env.task.robots:
            robot.observables.laser.enabled = laser
        rs = np.random.RandomState(2)
        env.reset()
        observations = [env.step([rs.uniform(-3.0, 3.0, size=2) for _ in range(3)]).observation for _ in range(8)]
        runs.append(observations)
    keys = ("wheel_encoders", "compass", "gyro", "accelerometer", "pose_estimate", "sonar", "peer_sonar")
    for with_laser, without in zip(*runs):
        for a, b in zip(with_laser, without):
            assert "laser" in a and "laser" not in b
            for key in keys:
                np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_the_same_seed_gives_the_same_episodes():
    a = _episode_starts(make_env("realistic", seed=5), 2)
    b = _episode_starts(make_env("realistic", seed=5), 2)
    for x, y in zip(a, b):
        for key in x:
            np.testing.assert_array_equal(np.asarray(x[key], dtype=object), np.asarray(y[key], dtype=object))
