"""The MuJoCo world: a dm_control composer task with one Pioneer 3-AT, two Pioneer 3-DX, the box and obstacles.

    from tasks.mujoco import make_env
    env = make_env(preset="realistic", seed=0)
    timestep = env.reset()
    actions = [np.zeros(2) for _ in env.action_spec()]  # wheel speeds [rad/s], one (2,) array per robot
    timestep = env.step(actions)

See `tasks.mujoco.task` for the specification (actions, observations, reward, start state, episode end).

Layout: ``environment`` (the dm_env environment and its fast stepping), ``task`` (the lifecycle), ``scene``,
``initializer`` (episode set-up), ``streams`` (the random streams), ``actions`` (wheel commands),
``config`` and ``validation``; ``entities/`` (arena, box, obstacles, robots, observables), ``sensors/``
(ranging, noise, proprioception, slip, odometry, comms, the suite), ``control/`` (drive controllers),
``perception/`` (camera blobs, laser lines, box estimates), and the decision level (``decision_world``,
``state_sources``, ``contacts``).
"""

from __future__ import annotations

import models  # noqa: F401  (sets the headless MUJOCO_GL default before dm_control imports MuJoCo)
from tasks.mujoco.actions import ActionError
from tasks.mujoco.config import LOCALIZATION_MODES, MujocoTaskConfig, Randomization
from tasks.mujoco.environment import make_env, make_task
from tasks.mujoco.sensors.comms import CommsConfig, CommunicationChannel
from tasks.mujoco.sensors.noise import PRESETS, SensorNoise, get_preset, preset_names
from tasks.mujoco.sensors.odometry import DeadReckoning
from tasks.mujoco.sensors.ranging import SensingConfig
from tasks.mujoco.task import BoxPushing

__all__ = [
    "ActionError",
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
