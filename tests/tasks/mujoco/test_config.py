"""Every field of every MuJoCo-world config dataclass rejects a bad value with one line naming the field."""

import dataclasses
import math

import pytest

from sqkf.errors import ConfigError
from tasks.mujoco import CommsConfig, MujocoTaskConfig, Randomization, SensingConfig, SensorNoise, make_env

_INF = math.inf

#: (config class, field, bad value, message pattern); every field of every config dataclass appears.
_CASES = [
    (MujocoTaskConfig, "definition", {"arena_size": 8.0},
     r"definition must be a tasks.box_task.BoxPushingTask, got dict"),
    (MujocoTaskConfig, "noise", 3, r"unknown sensor noise preset 3; accepted: perfect, realistic, noisy"),
    (MujocoTaskConfig, "sensing", (181, 1.5), r"sensing must be a SensingConfig or None, got tuple"),
    (MujocoTaskConfig, "randomization", {"box_mass": (10, 14)}, r"randomization must be a Randomization, got dict"),
    (MujocoTaskConfig, "comms", (2, 0.1), r"comms must be a CommsConfig, got tuple"),
    (MujocoTaskConfig, "localization", ["gps"], r"unknown localization \['gps'\]; accepted: dead_reckoning, "
                                                r"ground_truth"),
    (MujocoTaskConfig, "privileged_observations", "yes", r"privileged_observations must be True or False, got 'yes'"),
    (MujocoTaskConfig, "compass_gain", 1.5, r"compass_gain must be a finite number >= 0 and <= 1, got 1.5"),
    (MujocoTaskConfig, "calibrate_odometry", 1, r"calibrate_odometry must be True or False, got 1"),
    (MujocoTaskConfig, "physics_timestep", _INF, r"physics_timestep must be a finite number > 0 and <= 0.02 \[s\], "
                                                 r"got inf"),
    (MujocoTaskConfig, "control_timestep", -0.1, r"control_timestep must be a finite number > 0 and <= 3600 \[s\]"),
    (MujocoTaskConfig, "sensing_period", _INF, r"sensing_period must be a finite number > 0 and <= 3600 \[s\], "
                                               r"got inf"),
    (MujocoTaskConfig, "sonar_period", 0.25, r"sonar_period \(0.25 s\) must be a whole multiple of control_timestep"),
    (MujocoTaskConfig, "obstacle_slots", 1.5, r"obstacle_slots must be an integer >= 0 \(or None\), got 1.5"),
    (MujocoTaskConfig, "robot_standoff", math.nan, r"robot_standoff must be a finite number >= 0 \[m\], got nan"),
    (MujocoTaskConfig, "time_limit", "60", r"time_limit must be a finite number > 0 \[s\], got '60'"),
    (Randomization, "wheel_friction", (0.5, _INF), r"wheel_friction must be a \(min, max\) pair of finite numbers"),
    (Randomization, "box_friction", 0.4, r"box_friction must be a \(min, max\) pair"),
    (Randomization, "box_mass", (14.0, 10.0), r"box_mass must be a \(min, max\) pair of finite numbers with "
                                              r"0.001 <= min <= max \[kg\]"),
    (Randomization, "motor_strength", (True, 1.0), r"motor_strength must be a \(min, max\) pair"),
    (CommsConfig, "delay", 1.5, r"comms delay must be an integer >= 0 \[control steps\], got 1.5"),
    (CommsConfig, "drop_prob", 1.0, r"comms drop_prob must be a finite number >= 0 and < 1, got 1.0"),
    (SensingConfig, "laser_beams", 0, r"laser_beams must be an integer >= 1, got 0"),
    (SensingConfig, "laser_max_range", _INF, r"laser_max_range must be a finite number > 0 \[m\], got inf"),
    (SensingConfig, "sonar_max_range", -1.0, r"sonar_max_range must be a finite number > 0 \[m\], got -1.0"),
    (SensingConfig, "sonar_cone_deg", 180.0, r"sonar_cone_deg must be a finite number > 0 and < 180 \[deg\]"),
    (SensingConfig, "sonar_rays", True, r"sonar_rays must be an integer >= 1, got True"),
    (SensorNoise, "quantize_encoders", "no", r"sensor noise quantize_encoders must be True or False, got 'no'"),
    *[(SensorNoise, f.name, _INF, rf"sensor noise {f.name} must be a finite number >= 0, got inf")
      for f in dataclasses.fields(SensorNoise) if f.name != "quantize_encoders"],
    (SensorNoise, "laser_dropout", 1.5, r"sensor noise laser_dropout is a probability in \[0, 1\], got 1.5"),
]


def test_every_config_field_has_a_case():
    covered = {(cls, name) for cls, name, _, _ in _CASES}
    for cls in (MujocoTaskConfig, Randomization, CommsConfig, SensingConfig, SensorNoise):
        for f in dataclasses.fields(cls):
            assert (cls, f.name) in covered, (cls.__name__, f.name)


@pytest.mark.parametrize(("cls", "name", "value", "message"), _CASES,
                         ids=[f"{c.__name__}.{n}" for c, n, _, _ in _CASES])
def test_a_bad_field_raises_one_config_error(cls, name, value, message):
    with pytest.raises(ConfigError, match=message) as info:
        cls(**{name: value})
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("overrides", [{"sensing_period": _INF}, {"comms": (0, 0.5)},
                                       {"randomization": {"box_mass": (10.0, 14.0)}}, {"physics_timestep": _INF}])
def test_make_env_rejects_them_before_building_anything(overrides):
    with pytest.raises(ConfigError):
        make_env("perfect", seed=0, **overrides)
