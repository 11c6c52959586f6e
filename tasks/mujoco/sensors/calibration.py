"""Odometry calibration of each robot kind, measured in simulation as on the real Pioneers.

ARIA's robot parameter files carry per-robot calibration constants (``DistConvFactor``, ``RevCount``) because
the nominal wheel radius and track width do not give the distance and the turn a robot really makes. In
MuJoCo the same happens: the soft wheel contacts sink a little and creep under the caster's drag, and a skid
steer turns far slower than its track width predicts. So the dead reckoning uses a rolling radius and a track
width measured here, on the robot alone on the arena floor at nominal friction:

- rolling radius r = distance driven / mean wheel angle, over a straight 1 m drive at 0.2 m/s;
- track width b = r (φ_R − φ_L) / yaw turned, over a spin in place at ±0.2 m/s rim speed.

The result is cached per model file and timestep; the measurement takes a fraction of a second.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import mujoco
import numpy as np
from dm_control import mjcf

__all__ = ["OdometryCalibration", "calibrate"]

_SETTLE = 0.5  # [s]
_DRIVE_SPEED = 0.2  # rim speed [m/s]
_DRIVE_TIME = 5.0  # [s]
_SPIN_TIME = 3.0  # [s]


class OdometryCalibration(NamedTuple):
    """Measured odometry constants of one robot kind.

    Attributes:
        wheel_radius: Effective rolling radius [m].
        track_width: Effective track width [m].
        nominal_wheel_radius: Geometric wheel radius of the model [m].
        nominal_track_width: Distance between the left and right wheel centres [m].
    """

    wheel_radius: float
    track_width: float
    nominal_wheel_radius: float
    nominal_track_width: float


def calibrate(robot_class, timestep: float, xml_path: str | None = None) -> OdometryCalibration:
    """Measure the rolling radius and track width of ``robot_class`` (an ``entities.Robot`` subclass)."""
    return _calibrate(robot_class, float(timestep), None if xml_path is None else str(xml_path))


@functools.lru_cache(maxsize=16)
def _calibrate(robot_class, timestep: float, xml_path: str | None) -> OdometryCalibration:
    from tasks.mujoco import entities  # the entities use the sensors: imported here, where they are needed
    from tasks.mujoco.sensors.ranging import SensingConfig

    arena = entities.Arena()
    robot = robot_class(name="calibration", sensing=SensingConfig(), n_peers=0,
                        xml_path=xml_path)
    arena.add_free_entity(robot)
    arena.mjcf_model.option.timestep = timestep
    physics = mjcf.Physics.from_mjcf_model(arena.mjcf_model)
    m, d = physics.model.ptr, physics.data.ptr
    joints = physics.bind([robot.mjcf_model.find("joint", w) for w in robot.WHEELS])
    qadr = np.array(joints.qposadr)
    actuators = np.array(physics.bind(robot.actuators).element_id)
    left = np.array([robot.WHEELS.index(w) for w in robot.LEFT])
    right = np.array([robot.WHEELS.index(w) for w in robot.RIGHT])
    free = physics.bind(mjcf.get_frame_joints(robot.mjcf_model)[0])
    root = int(m.jnt_bodyid[free.element_id])
    radius = float(robot.SPEC.wheel_radius)
    mujoco.mj_forward(m, d)

    def run(seconds: float, left_cmd: float, right_cmd: float) -> float:
        ctrl = np.zeros(len(robot.WHEELS))
        ctrl[left], ctrl[right] = left_cmd, right_cmd
        d.ctrl[actuators] = ctrl
        yaw_turned = 0.0
        yaw = _yaw(d, root)
        for _ in range(int(round(seconds / timestep))):
            mujoco.mj_step(m, d)
            new = _yaw(d, root)
            yaw_turned += math.remainder(new - yaw, 2 * math.pi)
            yaw = new
        return yaw_turned

    w = _DRIVE_SPEED / radius
    run(_SETTLE, 0.0, 0.0)
    p0, q0 = d.xpos[root, :2].copy(), d.qpos[qadr].copy()
    run(_DRIVE_TIME, w, w)
    run(_SETTLE, 0.0, 0.0)
    dq = d.qpos[qadr] - q0
    rolling = float(np.linalg.norm(d.xpos[root, :2] - p0) / (0.5 * (dq[left].mean() + dq[right].mean())))
    q0 = d.qpos[qadr].copy()
    turned = run(_SPIN_TIME, -w, w)
    turned += run(_SETTLE, 0.0, 0.0)
    dq = d.qpos[qadr] - q0
    track = float(rolling * (dq[right].mean() - dq[left].mean()) / turned)
    offsets = [physics.bind(robot.mjcf_model.find("body", wname)).pos[1] for wname in robot.WHEELS]
    nominal_track = float(np.mean(np.abs(offsets)) * 2)
    return OdometryCalibration(rolling, track, radius, nominal_track)


def _yaw(d, body: int) -> float:
    rot = d.xmat[body]
    return math.atan2(rot[3], rot[0])
