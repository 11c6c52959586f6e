"""An episode's first laser scan sees that episode's scene, not the one the previous episode left."""

import numpy as np
import pytest

from tasks.mujoco import make_env


@pytest.mark.parametrize("seed", [0, 3])
def test_first_scan_after_a_reset_matches_a_fresh_cast(seed):
    env = make_env("perfect", seed=seed)
    env.reset()
    for _ in range(3):
        env.step([np.zeros(2)] * len(env.action_spec()))
    first_layout = env.task.sensors.robots[0].readings.laser.copy()
    env.reset()  # a new layout: the box and the obstacles move
    suite = env.task.sensors
    first = np.array([rb.readings.laser for rb in suite.robots])
    suite.ray_scene.invalidate()
    suite.scan(env.physics.data.ptr, laser=True, sonar=False)  # `perfect`: noise-free, so a recast is exact
    recast = np.array([rb.readings.laser for rb in suite.robots])
    assert not np.array_equal(first[0], first_layout)  # the scene did change between the episodes
    np.testing.assert_array_equal(first, recast)
