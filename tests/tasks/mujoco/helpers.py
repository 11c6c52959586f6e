"""Shared helpers of the MuJoCo-world tests: scripted layouts without random obstacles."""

from __future__ import annotations

import numpy as np

from tasks.box_task import BoxPushingTask
from tasks.mujoco import Randomization, make_env

#: Robots parked out of each other's way (x, y, yaw), for scripts that drive one robot.
PARKED = [(-3.0, 3.0, 0.0), (-3.0, -3.0, 0.0), (3.0, -3.0, np.pi / 2)]
STOP = np.zeros(2)


def scripted_env(preset="perfect", seed=0, wheel_friction=1.0, box_mass=12.0, box_friction=0.4, **overrides):
    """An env with no random obstacles and fixed physics parameters, reset once, with the robots parked
    (``PARKED``) and the box in a corner."""
    env = make_env(
        preset, seed=seed, definition=BoxPushingTask(obstacle_count_range=(0, 0)), obstacle_slots=2,
        randomization=Randomization.nominal(wheel_friction=wheel_friction, box_friction=box_friction,
                                            box_mass=box_mass),
        **overrides,
    )
    env.reset()
    env.task.place(env.physics, box=(3.0, 3.0, 0.0), robots=PARKED, obstacles=[], goal=(0.0, 0.0))
    return env


def settle(env, steps=5):
    for _ in range(steps):
        env.step([STOP] * len(env.action_spec()))
    env.task.place(env.physics)
