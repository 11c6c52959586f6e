"""The Pioneer robots as composer entities, driven at wheel level, with their latest sensor readings."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
from dm_control import composer, mjcf
from dm_env import specs

from models import specs as model_specs
from sqkf.errors import ConfigError
from tasks.mujoco.entities.loading import load_model, remove_root_freejoint
from tasks.mujoco.entities.observables import RobotObservables
from tasks.mujoco.sensors import ranging
from tasks.mujoco.sensors.ranging import SensingConfig

__all__ = ["Robot", "Pioneer3DX", "Pioneer3AT", "RobotReadings", "ROBOT_CLASSES", "RAY_GROUP"]

#: Geom group of the collision geoms that range finders see (the models' collision class).
RAY_GROUP = 3


def _quat_to_mat(quat) -> np.ndarray:
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=float))
    return mat.reshape(3, 3)


class RobotReadings:
    """The latest sensor readings of one robot, written by the task once per control step.

    All arrays are replaced, never written in place. Those replaced at every control step (all but the goal,
    the laser and the sonar) are handed out as observations without a copy; the observations that persist
    across control steps are copied whenever they are read.
    """

    def __init__(self, n_wheels: int, n_sonar: int, n_beams: int, n_peers: int, message_sonar: int):
        self.encoders = np.zeros(n_wheels)  # [rad]
        self.compass = np.zeros(1)  # [rad]
        self.gyro = np.zeros(3)  # [rad/s]
        self.accelerometer = np.zeros(3)  # [m/s^2]
        self.laser = np.zeros(n_beams)  # [m], at the laser's scan rate
        self.sonar = np.zeros(n_sonar)  # [m], at the sonar's rate
        self.pose_estimate = np.zeros(3)  # x [m], y [m], θ [rad]
        self.wheel_slip = np.zeros(n_wheels)  # [-]
        self.goal_position = np.zeros(2)  # [m]
        self.peer_pose_estimates = np.zeros((n_peers, 3))
        self.peer_message_age = np.full(n_peers, -1.0)  # [control steps]
        self.peer_laser = np.zeros((n_peers, n_beams))
        self.peer_sonar = np.zeros((n_peers, message_sonar))


class Robot(composer.Entity):
    """A Pioneer robot, driven at wheel level.

    Action: wheel velocity commands [rad/s], (left, right); for a skid steer each command drives both
    wheels of its side. Subclasses set the class attributes below.
    """

    MODEL: str = ""
    KIND: str = ""
    SPEC = None
    WHEELS: tuple[str, ...] = ()
    LEFT: tuple[str, ...] = ()
    RIGHT: tuple[str, ...] = ()
    N_SONAR: int = 0

    def _build(
        self,
        name: str,
        sensing: SensingConfig,
        n_peers: int = 2,
        message_sonar: int = 16,
        xml_path: str | Path | None = None,
    ):
        self._name = name
        self._mjcf_root = load_model(self.MODEL, xml_path)
        self._mjcf_root.model = name
        remove_root_freejoint(self._mjcf_root)
        root = self._mjcf_root
        self._base = root.find("body", "base")
        self._wheel_joints = [root.find("joint", w) for w in self.WHEELS]
        self._wheel_geoms = [root.find("geom", f"{w}_geom") for w in self.WHEELS]
        self._actuators = [root.find("actuator", w) for w in self.WHEELS]
        missing = [w for w, j, a in zip(self.WHEELS, self._wheel_joints, self._actuators) if j is None or a is None]
        if missing:
            raise ConfigError(f"model {self.MODEL!r} lacks wheel joints/actuators {missing}; expected {self.WHEELS}")
        self._laser_site = root.find("site", "laser")
        self._sonar_sites = [root.find("site", f"sonar_{i}") for i in range(self.N_SONAR)]
        self._imu = root.find("site", "imu")
        self._gyro = root.find("sensor", "gyro")
        self._accelerometer = root.find("sensor", "accelerometer")
        self._compass = root.find("sensor", "compass")
        self._camera = root.find("camera", "onboard")
        required = {"site laser": self._laser_site, "site imu": self._imu, "sensor gyro": self._gyro,
                    "sensor accelerometer": self._accelerometer, "sensor compass": self._compass,
                    "camera onboard": self._camera, "body base": self._base,
                    **{f"site sonar_{i}": site for i, site in enumerate(self._sonar_sites)}}
        absent = [key for key, element in required.items() if element is None]
        if absent:
            raise ConfigError(f"model {self.MODEL!r} lacks {', '.join(absent)}; the task needs all of "
                              f"{', '.join(required)}")
        self.sensing = sensing
        self.readings = RobotReadings(len(self.WHEELS), self.N_SONAR, sensing.laser_beams, n_peers, message_sonar)
        self._model = self._data = None
        self._laser_caster: ranging.RayCaster | None = None
        self._sonar_caster: ranging.RayCaster | None = None
        # Filled in after_compile.
        self.root_body_id = -1
        self.free_qpos_adr = -1
        self.free_qvel_adr = -1
        self.wheel_qpos_adr = np.zeros(0, dtype=int)
        self.wheel_qvel_adr = np.zeros(0, dtype=int)
        self.actuator_ids = np.zeros(0, dtype=int)
        self.wheel_geom_ids = np.zeros(0, dtype=int)
        self.wheel_offsets = np.zeros((0, 3))
        self.wheel_radii = np.zeros(0)
        self.wheel_signs = np.zeros(0)
        self.own_geom_ids = np.zeros(0, dtype=int)
        self.gyro_adr = -1
        self.accel_adr = -1
        self.compass_adr = -1
        self._left = np.array([self.WHEELS.index(w) for w in self.LEFT])
        self._right = np.array([self.WHEELS.index(w) for w in self.RIGHT])
        #: Per wheel, the index of its command in the robot's (2,) action: 0 left, 1 right.
        self.wheel_command_index = np.zeros(len(self.WHEELS), dtype=int)
        self.wheel_command_index[self._right] = 1
        #: (2, n_wheels) weights that average the left and the right wheels' angles.
        self.side_weights = np.zeros((2, len(self.WHEELS)))
        self.side_weights[0, self._left] = 1.0 / len(self._left)
        self.side_weights[1, self._right] = 1.0 / len(self._right)

    def _build_observables(self):
        return RobotObservables(self)

    @property
    def mjcf_model(self):
        return self._mjcf_root

    @property
    def name(self) -> str:
        return self._name

    @property
    def wheel_geoms(self):
        return self._wheel_geoms

    @property
    def actuators(self):
        return self._actuators

    @property
    def left_wheels(self) -> np.ndarray:
        """Indices of the left wheels in ``WHEELS``."""
        return self._left

    @property
    def right_wheels(self) -> np.ndarray:
        return self._right

    @property
    def encoder_ticks_per_rev(self) -> float:
        """Encoder ticks per wheel revolution: 500 per motor revolution, times the gear ratio, times 4 for
        quadrature decoding (``models.specs``; the 3-AT has no gear ratio there, so the 3-DX's is used)."""
        gear = getattr(self.SPEC, "gear_ratio", model_specs.PIONEER3DX.gear_ratio)
        return float(self.SPEC.encoder_ticks) * float(gear) * 4.0

    @property
    def wheel_radius(self) -> float:
        return float(self.SPEC.wheel_radius)

    @property
    def track_width(self) -> float:
        """Track width the odometry uses [m] (calibrated effective width for a skid steer)."""
        return 2.0 * float(self.SPEC.wheel_y)

    @property
    def max_wheel_speed(self) -> float:
        return float(self._actuators[0].ctrlrange[1])

    @property
    def action_spec(self) -> specs.BoundedArray:
        w = self.max_wheel_speed
        return specs.BoundedArray(
            shape=(2,), dtype=np.float64, minimum=-w, maximum=w, name=f"{self._name}/wheel_velocity")

    def bind_physics(self, physics) -> None:
        """Cache ids and addresses in the compiled model and build the ray casters (called by the task's
        ``after_compile``, which composer runs before the entities' own hooks)."""
        m = physics.model.ptr
        # The raw MuJoCo structs, for the casts (valid until the next recompilation, which rebinds).
        self._model, self._data = m, physics.data.ptr
        free_joint = physics.bind(mjcf.get_frame_joints(self._mjcf_root)[0]).element_id
        self.free_qpos_adr = int(m.jnt_qposadr[free_joint])
        self.free_qvel_adr = int(m.jnt_dofadr[free_joint])
        self.root_body_id = int(m.jnt_bodyid[free_joint])
        self.wheel_qpos_adr = np.array(physics.bind(self._wheel_joints).qposadr, dtype=int)
        self.wheel_qvel_adr = np.array(physics.bind(self._wheel_joints).dofadr, dtype=int)
        self.actuator_ids = np.array(physics.bind(self._actuators).element_id, dtype=int)
        self.wheel_geom_ids = np.array(physics.bind(self._wheel_geoms).element_id, dtype=int)
        self.wheel_radii = np.array(physics.bind(self._wheel_geoms).size[:, 0], dtype=float)
        wheel_joint_ids = physics.bind(self._wheel_joints).element_id
        wheel_bodies = m.jnt_bodyid[wheel_joint_ids]
        # +1 where a positive joint velocity rolls the robot forward (axis along +y of the base).
        self.wheel_signs = np.sign(m.jnt_axis[wheel_joint_ids, 1]).astype(float)
        if not np.all(self.wheel_signs == 1.0):
            raise ConfigError(f"model {self.MODEL!r}: wheel joint axes must point along +y of the base, as "
                              "the encoders and the dead reckoning assume")
        # Wheel centres in the root frame, from the model's local body positions (base at the frame origin).
        base_id = physics.bind(self._base).element_id
        base_pos = m.body_pos[base_id]
        self.wheel_offsets = np.array([m.body_pos[b] + base_pos for b in wheel_bodies])
        self.gyro_adr = int(m.sensor_adr[physics.bind(self._gyro).element_id])
        self.accel_adr = int(m.sensor_adr[physics.bind(self._accelerometer).element_id])
        if self.accel_adr != self.gyro_adr + 3:
            raise ConfigError(f"model {self.MODEL!r}: the accelerometer must follow the gyro in <sensor>")
        self.compass_adr = int(m.sensor_adr[physics.bind(self._compass).element_id])
        bodies = {int(b) for b in physics.bind(self._mjcf_root.find_all("body")).element_id}
        bodies.add(self.root_body_id)
        #: The robot's own geoms (hidden from its own range finders).
        self.own_geom_ids = np.array([g for g in range(m.ngeom) if int(m.geom_bodyid[g]) in bodies], dtype=int)
        self._laser_site_id = int(physics.bind(self._laser_site).element_id)
        self._sonar_site_ids = np.array(physics.bind(self._sonar_sites).element_id, dtype=int)
        self.use_ray_scene(None)

    def use_ray_scene(self, scene: ranging.RayScene | None, owner: int | None = None) -> None:
        """Cast the laser and sonar in ``scene`` (``ranging.RayScene``, in which this robot is owner number
        ``owner``), or in the compiled model itself for None. Called after ``bind_physics``."""
        m = self._model
        s = self.sensing
        laser = self._laser_site_id
        rot = _quat_to_mat(m.site_quat[laser])
        self._laser_caster = ranging.RayCaster(
            m, int(m.site_bodyid[laser]), m.site_pos[laser],
            ranging.fan_directions(s.laser_beams, ranging.LASER_FOV) @ rot.T, None,
            s.laser_max_range, self.own_geom_ids, [RAY_GROUP], scene=scene, owner=owner, origin_site=laser)
        sonar = self._sonar_site_ids
        positions = m.site_pos[sonar]
        origin = positions.mean(axis=0)
        cone = ranging.fan_directions(s.sonar_rays, math.radians(s.sonar_cone_deg))
        directions = np.concatenate([cone @ _quat_to_mat(m.site_quat[k]).T for k in sonar])
        offsets = np.einsum("ij,ij->i", np.repeat(positions - origin, s.sonar_rays, axis=0), directions)
        self._sonar_caster = ranging.RayCaster(
            m, int(m.site_bodyid[sonar[0]]), origin, directions, offsets,
            s.sonar_max_range, self.own_geom_ids, [RAY_GROUP], scene=scene, owner=owner)

    # --- sensing -------------------------------------------------------------------------------------------

    def cast_laser(self, physics, sync_key=None) -> np.ndarray:
        """True laser ranges (n_beams,) [m], right (-90°) to left (+90°); max range where nothing is hit.

        ``sync_key``: see ``ranging.RayScene.sync`` (the task passes the simulation time)."""
        return self._laser_caster.cast(self._model, self._data, sync_key)

    def cast_sonar(self, physics, sync_key=None) -> np.ndarray:
        """True sonar ranges (n_sonar,) [m]: the nearest return within each transducer's cone."""
        ranges = self._sonar_caster.cast(self._model, self._data, sync_key)
        return np.minimum.reduce(ranges.reshape(self.N_SONAR, self.sensing.sonar_rays), axis=1)

    @property
    def laser_caster(self) -> ranging.RayCaster:
        """The laser's ray caster (rays right to left, in the frame of the laser site's body)."""
        return self._laser_caster

    @property
    def sonar_caster(self) -> ranging.RayCaster:
        """The sonar ring's ray caster: ``sensing.sonar_rays`` rays per transducer, transducer by transducer."""
        return self._sonar_caster

    def true_pose(self, physics) -> np.ndarray:
        """Ground-truth (x [m], y [m], yaw [rad]) of the robot frame."""
        d = physics.data.ptr
        x, y = d.xpos[self.root_body_id, :2]
        rot = d.xmat[self.root_body_id]
        return np.array([x, y, math.atan2(rot[3], rot[0])])


class Pioneer3DX(Robot):
    """Pioneer 3-DX: differential drive with a rear caster. Action: (left, right) wheel speeds [rad/s]."""

    MODEL = "pioneer3dx"
    KIND = "p3dx"
    SPEC = model_specs.PIONEER3DX
    WHEELS = ("left_wheel", "right_wheel")
    LEFT = ("left_wheel",)
    RIGHT = ("right_wheel",)
    N_SONAR = len(model_specs.PIONEER3DX.sonar)


class Pioneer3AT(Robot):
    """Pioneer 3-AT: four-wheel skid steer. Action: (left pair, right pair) wheel speeds [rad/s]."""

    MODEL = "pioneer3at"
    KIND = "p3at"
    SPEC = model_specs.PIONEER3AT
    WHEELS = ("front_left_wheel", "rear_left_wheel", "front_right_wheel", "rear_right_wheel")
    LEFT = ("front_left_wheel", "rear_left_wheel")
    RIGHT = ("front_right_wheel", "rear_right_wheel")
    N_SONAR = len(model_specs.PIONEER3AT.sonar)

    @property
    def track_width(self) -> float:
        """The calibrated effective track width of ``models.specs`` (skid steer turns slower than kinematics)."""
        return float(self.SPEC.effective_track_width)


ROBOT_CLASSES = {"p3dx": Pioneer3DX, "p3at": Pioneer3AT}


