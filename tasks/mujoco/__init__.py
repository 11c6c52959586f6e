"""The MuJoCo world: a dm_control composer task with one Pioneer 3-AT, two Pioneer 3-DX, the box and obstacles.

    from tasks.mujoco import make_env
    env = make_env(preset="realistic", seed=0)
    timestep = env.reset()
    actions = [np.zeros(2) for _ in env.action_spec()]  # wheel speeds [rad/s], one (2,) array per robot
    timestep = env.step(actions)

See `tasks.mujoco.task` for the specification (actions, observations, reward, start state, episode end).
"""

from __future__ import annotations

import os

# Headless by default (DESIGN §5): EGL, which Mesa provides without a GPU; a user's own setting wins.
if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")

from tasks.mujoco.comms import CommsConfig, CommunicationChannel
from tasks.mujoco.config import LOCALIZATION_MODES, MujocoTaskConfig, Randomization
from tasks.mujoco.environment import make_env, make_task
from tasks.mujoco.noise import PRESETS, SensorNoise, get_preset, preset_names
from tasks.mujoco.odometry import DeadReckoning
from tasks.mujoco.sensing import SensingConfig
from tasks.mujoco.task import BoxPushing

__all__ = [
    "BoxPushing",
    "CommsConfig",
    "CommunicationChannel",
    "DeadReckoning",
    "LOCALIZATION_MODES",
    "MujocoTaskConfig",
    "PRESETS",
    "Randomization",
    "SensingConfig",
    "SensorNoise",
    "get_preset",
    "make_env",
    "make_task",
    "preset_names",
]
