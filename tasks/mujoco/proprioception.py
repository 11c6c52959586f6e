"""The robots' proprioceptive sensors, read and corrupted together once per control step.

Wheel encoders (quantized to ticks, with read jitter), compass (per-episode bias and noise) and IMU (gyro
with a per-episode bias and noise, accelerometer with noise) of all robots are gathered from the physics
with one index operation per kind and corrupted with one corruptor call per kind, so the cost of a control
step does not grow with a loop over sensors. Each corruptor is one of ``tasks.mujoco.noise``'s, with
per-component settings.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from tasks.mujoco import noise as noise_lib

__all__ = ["Proprioception", "ProprioceptiveReading"]


class ProprioceptiveReading:
    """One control step's corrupted readings of all robots.

    Attributes:
        encoders: Per robot, wheel angles [rad] (n_wheels_i,).
        compass: Headings [rad] (n_robots,).
        gyro: Angular velocities in the IMU frames [rad/s] (n_robots, 3).
        accelerometer: Specific forces in the IMU frames [m/s^2] (n_robots, 3).
        sides: Mean left and right wheel angle per robot [rad] (n_robots, 2), for the dead reckoning.
    """

    __slots__ = ("encoders", "compass", "gyro", "accelerometer", "sides")

    def __init__(self, encoders, compass, gyro, accelerometer, sides):
        self.encoders = encoders
        self.compass = compass
        self.gyro = gyro
        self.accelerometer = accelerometer
        self.sides = sides


class Proprioception:
    """Reads and corrupts the proprioceptive sensors of a team of robots.

    Args:
        robots: The robots (``entities.Robot``), bound to the compiled model (``bind_physics`` done).
        noise: The noise settings.
    """

    def __init__(self, robots: Sequence, noise: noise_lib.SensorNoise):
        self._wheel_adr = np.concatenate([rb.wheel_qpos_adr for rb in robots])
        bounds = np.cumsum([0] + [len(rb.WHEELS) for rb in robots])
        self._slices = [slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:])]
        ticks = np.concatenate([np.full(len(rb.WHEELS), rb.encoder_ticks_per_rev) for rb in robots])
        self.encoder = noise_lib.EncoderCorruptor(ticks, noise)
        self.compass = noise_lib.CompassCorruptor(noise, size=len(robots))
        self.imu = noise_lib.VectorCorruptor(
            np.tile([noise.gyro_noise_std] * 3 + [noise.accel_noise_std] * 3, len(robots)),
            np.tile([noise.gyro_bias_std] * 3 + [0.0] * 3, len(robots)))
        self._imu_adr = np.concatenate([np.arange(rb.gyro_adr, rb.gyro_adr + 6) for rb in robots])
        self._compass_adr = np.array([rb.compass_adr for rb in robots])
        # (n_robots, 2, n_wheels_total): averages of each robot's left and right wheels.
        side = np.zeros((len(robots), 2, len(self._wheel_adr)))
        start = 0
        for i, rb in enumerate(robots):
            side[i, :, start:start + len(rb.WHEELS)] = rb.side_weights
            start += len(rb.WHEELS)
        self._side = side
        self.n_robots = len(robots)

    def reset(self, random_state: np.random.RandomState) -> None:
        """Draw the per-episode biases."""
        self.compass.reset(random_state)
        self.imu.reset(random_state)

    def true_headings(self, data) -> np.ndarray:
        """Headings of the IMU x axes in the floor plane (the 'compass' framexaxis sensors) [rad] (n_robots,)."""
        sd = data.sensordata
        return np.arctan2(sd[self._compass_adr + 1], sd[self._compass_adr])

    def sample(self, data, random_state: np.random.RandomState) -> ProprioceptiveReading:
        enc = self.encoder(data.qpos[self._wheel_adr], random_state)
        compass = self.compass(self.true_headings(data), random_state)
        imu = self.imu(data.sensordata[self._imu_adr], random_state).reshape(self.n_robots, 6)
        return ProprioceptiveReading([enc[sl] for sl in self._slices], compass, imu[:, :3], imu[:, 3:],
                                     self._side @ enc)

