"""Configuration of the MuJoCo world: one frozen dataclass per concern, all validated on construction."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from models import specs as model_specs
from sqkf.errors import ConfigError
from tasks.box_task import BoxPushingTask
from tasks.mujoco.sensors.comms import CommsConfig
from tasks.mujoco.sensors.noise import SensorNoise, get_preset
from tasks.mujoco.sensors.ranging import SensingConfig
from tasks.mujoco.validation import check_bool, check_integer, check_number, check_type

__all__ = ["Randomization", "MujocoTaskConfig", "LOCALIZATION_MODES"]

#: Accepted pose sources of the robots: their own dead reckoning (default) or the simulator's ground truth
#: (for ablations only).
LOCALIZATION_MODES = ("dead_reckoning", "ground_truth")


def _check_range(name: str, value, lower: float, upper: float = math.inf, unit: str = "") -> None:
    ok = (isinstance(value, (tuple, list)) and len(value) == 2
          and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)
          and lower <= value[0] <= value[1] <= upper)
    if not ok:
        bound = f"{lower} <= min <= max" + (f" <= {upper}" if math.isfinite(upper) else "")
        raise ConfigError(f"{name} must be a (min, max) pair of finite numbers with {bound}{unit}, got {value!r}")


@dataclass(frozen=True)
class Randomization:
    """Per-episode physics randomization, drawn uniformly from each (min, max) range.

    Attributes:
        wheel_friction: Sliding friction of the drive wheels. The wheel geoms have ``priority=1`` in the
            models, so this is the friction the wheel-floor contacts really use [-].
        box_friction: Sliding friction of the box (also ``priority=1``: used at box-floor contacts) [-].
        box_mass: Box mass [kg]; the inertia scales with it.
        motor_strength: Factor on each robot's wheel-actuator gain and torque limit [-], drawn per robot.
    """

    wheel_friction: tuple[float, float] = (0.7, 1.0)
    box_friction: tuple[float, float] = (0.35, 0.45)
    box_mass: tuple[float, float] = (10.0, 14.0)
    motor_strength: tuple[float, float] = (0.85, 1.0)

    def __post_init__(self) -> None:
        _check_range("wheel_friction", self.wheel_friction, 0.0, unit=" (friction coefficient)")
        _check_range("box_friction", self.box_friction, 0.0, unit=" (friction coefficient)")
        _check_range("box_mass", self.box_mass, 1e-3, unit=" [kg]")
        _check_range("motor_strength", self.motor_strength, 1e-3, unit=" (factor)")

    @classmethod
    def nominal(cls, wheel_friction: float | None = None, box_friction: float | None = None,
                box_mass: float | None = None, motor_strength: float = 1.0) -> Randomization:
        """No randomization: each range collapses to the given value (None: the models' value, from
        ``models.specs``: the 3-DX's wheel friction, the box's friction and mass)."""
        wheel_friction = float(model_specs.PIONEER3DX.wheel_friction[0]) if wheel_friction is None else wheel_friction
        box_friction = float(model_specs.BOX.friction[0]) if box_friction is None else box_friction
        box_mass = float(model_specs.BOX.mass) if box_mass is None else box_mass
        return cls((wheel_friction, wheel_friction), (box_friction, box_friction), (box_mass, box_mass),
                   (motor_strength, motor_strength))


@dataclass(frozen=True)
class MujocoTaskConfig:
    """Everything that defines one MuJoCo box-pushing world.

    Attributes:
        definition: The task shared with the planar world (arena, box, goal radius, sensing radius,
            obstacle counts, robot kinds).
        noise: A noise preset name (``tasks.mujoco.sensors.noise.preset_names()``) or ``SensorNoise``.
        sensing: Range-finder geometry; the detection radius defaults to the definition's sensing radius.
        randomization: Per-episode physics randomization.
        comms: Delay and loss of the robots' communication (ideal by default).
        localization: "dead_reckoning" (default) or "ground_truth" (ablations only).
        privileged_observations: Enable the robots' ``privileged_*`` observables (true wheel slip and
            pose; ground truth, for analysis only). Off by default.
        compass_gain: Complementary-filter gain of the compass in the dead reckoning, in [0, 1].
        calibrate_odometry: Dead-reckon with the rolling radius and track width measured by
            ``tasks.mujoco.sensors.calibration`` (as ARIA's DistConvFactor/RevCount do on the real robots) instead of
            the nominal geometry.
        physics_timestep: MuJoCo timestep [s].
        control_timestep: Interval between wheel commands [s]; ARIA's 100 ms robot cycle by default.
        sensing_period: Interval between laser scans [s], a multiple of the control timestep (a SICK LMS-2xx
            on the Pioneer's 38.4 kbaud serial link delivers a 181-beam scan at about 5-10 Hz).
        sonar_period: Interval between sonar readings [s], a multiple of the control timestep (a Pioneer
            ring fires one transducer every 40 ms, so a full ring of 8 takes about 0.3 s).
        obstacle_slots: Pre-built obstacles per kind (bin, crate); unused ones are parked outside the arena.
            None: the definition's maximum obstacle count.
        robot_standoff: Gap between a robot's bumper and the box face at the start [m].
        time_limit: Episode time limit [s].
    """

    definition: BoxPushingTask = field(default_factory=BoxPushingTask)
    noise: str | SensorNoise = "realistic"
    sensing: SensingConfig | None = None
    randomization: Randomization = field(default_factory=Randomization)
    comms: CommsConfig = field(default_factory=CommsConfig)
    localization: str = "dead_reckoning"
    privileged_observations: bool = False
    compass_gain: float = 0.2
    calibrate_odometry: bool = True
    physics_timestep: float = 0.004
    control_timestep: float = 0.1
    sensing_period: float = 0.2
    sonar_period: float = 0.4
    obstacle_slots: int | None = None
    robot_standoff: float = 0.05
    time_limit: float = 120.0

    def __post_init__(self) -> None:
        check_type("definition", self.definition, BoxPushingTask, "a tasks.box_task.BoxPushingTask")
        object.__setattr__(self, "noise", get_preset(self.noise))
        if self.sensing is None:
            r = self.definition.sensing_radius
            object.__setattr__(self, "sensing", SensingConfig(laser_max_range=r, sonar_max_range=r))
        check_type("sensing", self.sensing, SensingConfig, "a SensingConfig or None")
        check_type("randomization", self.randomization, Randomization, "a Randomization")
        check_type("comms", self.comms, CommsConfig, "a CommsConfig")
        if not (isinstance(self.localization, str) and self.localization in LOCALIZATION_MODES):
            raise ConfigError(
                f"unknown localization {self.localization!r}; accepted: {', '.join(LOCALIZATION_MODES)}")
        check_bool("privileged_observations", self.privileged_observations)
        check_number("compass_gain", self.compass_gain, 0.0, 1.0)
        check_bool("calibrate_odometry", self.calibrate_odometry)
        # A timestep beyond 0.02 s makes the wheel contacts unstable; periods are capped at an hour.
        check_number("physics_timestep", self.physics_timestep, 0.0, 0.02, low_open=True, unit=" [s]")
        for name in ("control_timestep", "sensing_period", "sonar_period"):
            check_number(name, getattr(self, name), 0.0, 3600.0, low_open=True, unit=" [s]")
        check_number("time_limit", self.time_limit, 0.0, low_open=True, unit=" [s]")
        steps = self.control_timestep / self.physics_timestep
        if abs(steps - round(steps)) > 1e-6:
            raise ConfigError(
                f"control_timestep ({self.control_timestep} s) must be a multiple of physics_timestep "
                f"({self.physics_timestep} s)")
        for name in ("sensing_period", "sonar_period"):
            ratio = getattr(self, name) / self.control_timestep
            if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
                raise ConfigError(
                    f"{name} ({getattr(self, name)} s) must be a whole multiple of control_timestep "
                    f"({self.control_timestep} s)")
        if self.obstacle_slots is not None:
            check_integer("obstacle_slots", self.obstacle_slots, 0, " (or None)")
        check_number("robot_standoff", self.robot_standoff, 0.0, unit=" [m]")

    @property
    def substeps(self) -> int:
        """Physics steps per control step."""
        return int(round(self.control_timestep / self.physics_timestep))

    @property
    def sensing_steps(self) -> int:
        """Physics steps between laser/sonar scans."""
        return int(round(self.sensing_period / self.physics_timestep))

    @property
    def sonar_steps(self) -> int:
        """Physics steps between sonar readings."""
        return int(round(self.sonar_period / self.physics_timestep))

    @property
    def n_obstacle_slots(self) -> int:
        if self.obstacle_slots is not None:
            return self.obstacle_slots
        return self.definition.obstacle_count_range[1]
