"""The robots' proprioceptive sensors, read and corrupted together once per control step.

Wheel encoders (quantized to ticks, with read jitter), compass (per-episode bias and noise) and IMU (gyro
with a per-episode bias and noise, accelerometer with noise) of all robots are read from the physics and
corrupted in one compiled call (``corrupt_into``, numba): for a team of three robots (34 numbers) that is
far cheaper than numpy calls, whose fixed cost dominates on arrays this small. The corruptors are
``tasks.mujoco.sensors.noise``'s, with per-component settings; ``sample_reference`` applies them one call per
kind, and gives the same values with the noise drawn in the same order, up to the last bit of ``atan2``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numba import njit

from tasks.mujoco.sensors import noise as noise_lib

__all__ = ["Proprioception", "ProprioceptiveReading", "corrupt_into", "NOISE_BLOCK"]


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


_TAU = 2.0 * math.pi
#: Readings whose noise ``Proprioception.normals`` draws at once.
NOISE_BLOCK = 64


@njit(cache=True)
def corrupt_into(qpos, sensordata, z, wheel_adr, sensor_adr, resolution, jitter, quantize, n_enc, compass_std,
                 n_compass, compass_bias, imu_bias, imu_std, imu_noisy, out):
    """The team's corrupted proprioceptive readings into ``out`` (compiled): encoders, compass, IMU, as
    ``Proprioception.read_into`` describes, with standard normals ``z``. The same arithmetic as the corruptors
    (``sample_reference``), number by number."""
    w = wheel_adr.shape[0]
    n = compass_bias.shape[0]
    # Encoders: ticks = angle / resolution + jitter, rounded half to even (as np.rint), back to radians.
    for k in range(w):
        angle = qpos[wheel_adr[k]]
        if n_enc == 0 and not quantize:
            out[k] = angle
            continue
        ticks = angle / resolution[k]
        if n_enc > 0:
            ticks += jitter * z[k]
        out[k] = (np.rint(ticks) if quantize else ticks) * resolution[k]
    # Compass: heading + bias + noise, wrapped to [-pi, pi).
    for i in range(n):
        heading = math.atan2(sensordata[sensor_adr[n + i]], sensordata[sensor_adr[i]]) + compass_bias[i]
        if n_compass > 0:
            heading += compass_std * z[n_enc + i]
        out[w + i] = (heading + math.pi) % _TAU - math.pi
    # IMU: value + bias + noise.
    for j in range(6 * n):
        value = sensordata[sensor_adr[2 * n + j]] + imu_bias[j]
        if imu_noisy:
            value += z[n_enc + n_compass + j] * imu_std[j]
        out[w + n + j] = value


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
        n = len(robots)
        # One gather from sensordata per sample: the compasses' x, then y components, then the IMUs.
        self._sensor_adr = np.concatenate([self._compass_adr, self._compass_adr + 1, self._imu_adr])
        self._compass_x, self._compass_y, self._imu = slice(0, n), slice(n, 2 * n), slice(2 * n, None)
        # (n_robots, 2, n_wheels_total): averages of each robot's left and right wheels.
        side = np.zeros((n, 2, len(self._wheel_adr)))
        start = 0
        for i, rb in enumerate(robots):
            side[i, :, start:start + len(rb.WHEELS)] = rb.side_weights
            start += len(rb.WHEELS)
        self._side = side
        self.n_robots = n
        # Per-component constants of the compiled path (``corrupt_into``).
        self._resolution = np.array(np.broadcast_to(self.encoder.resolution, self._wheel_adr.shape), dtype=float)
        self._imu_std = np.array(self.imu._noise_std, dtype=float)
        self._n_wheels = len(self._wheel_adr)
        self._n_noisy = (self._n_wheels if self.encoder._jitter > 0.0 else 0,
                         n if self.compass._noise_std > 0.0 else 0)
        self._block = np.zeros((0, 0))
        self._block_next = 0
        self._block_source = None
        self._set_constants()

    def reset(self, random_state: np.random.RandomState) -> None:
        """Draw the per-episode biases."""
        self.compass.reset(random_state)
        self.imu.reset(random_state)
        self._set_constants()
        self._block_source = None  # a new episode draws a new block

    def _set_constants(self) -> None:
        n = self.n_robots
        self._constants = (
            self._wheel_adr, self._sensor_adr, self._resolution, float(self.encoder._jitter),
            bool(self.encoder._quantize), self._n_noisy[0], float(self.compass._noise_std), self._n_noisy[1],
            np.array(np.broadcast_to(self.compass.bias, n), dtype=float),
            np.array(np.broadcast_to(self.imu.bias, 6 * n), dtype=float), self._imu_std, bool(self.imu._noisy))

    @property
    def size(self) -> int:
        """Numbers in one reading of the team: encoders, compass headings, then IMU (gyro and accelerometer)."""
        return self._n_wheels + 7 * self.n_robots

    def kernel_constants(self) -> tuple:
        """The arguments of ``corrupt_into`` after the noise row, for this episode (biases drawn by ``reset``)."""
        return self._constants

    def read_into(self, data, random_state, out: np.ndarray) -> None:
        """Write the corrupted readings into ``out[:size]``: encoders (n_wheels_total,) [rad], compass (n_robots,)
        [rad], IMU (6 n_robots: each robot's gyro, then accelerometer).

        Each reading takes its standard normals in the corruptors' order (encoders, compass, IMU; only for the
        kinds that have noise) from ``random_state``, drawn ahead ``NOISE_BLOCK`` readings at a time: the same
        numbers as one draw per reading, as long as nothing else draws from ``random_state`` in between.
        """
        corrupt_into(data.qpos, data.sensordata, self.normals(random_state), *self._constants, out)

    def normals(self, random_state) -> np.ndarray:
        """This reading's standard normals, from a block drawn ahead from ``random_state``."""
        if random_state is not self._block_source or self._block_next == len(self._block):
            size = self._n_noisy[0] + self._n_noisy[1] + (6 * self.n_robots if self.imu._noisy else 0)
            self._block = random_state.normal(0.0, 1.0, size=(NOISE_BLOCK, size)) if size else np.zeros((1, 0))
            self._block_source = random_state
            self._block_next = 0
        z = self._block[self._block_next]
        self._block_next += 1
        return z

    def sample(self, data, random_state: np.random.RandomState) -> ProprioceptiveReading:
        """``read_into``, as a reading."""
        out = np.empty(self.size)
        self.read_into(data, random_state, out)
        n, w = self.n_robots, self._n_wheels
        enc = out[:w]
        imu = out[w + n:].reshape(n, 6)
        return ProprioceptiveReading([enc[sl] for sl in self._slices], out[w:w + n], imu[:, :3], imu[:, 3:],
                                     self._side @ enc)

    def sample_reference(self, data, random_state: np.random.RandomState) -> ProprioceptiveReading:
        """The same reading with one corruptor call per kind (numpy arithmetic), for tests."""
        enc = self.encoder(data.qpos[self._wheel_adr], random_state)
        sensors = data.sensordata[self._sensor_adr]
        compass = self.compass(np.arctan2(sensors[self._compass_y], sensors[self._compass_x]), random_state)
        imu = self.imu(sensors[self._imu], random_state).reshape(self.n_robots, 6)
        return ProprioceptiveReading([enc[sl] for sl in self._slices], compass, imu[:, :3], imu[:, 3:],
                                     self._side @ enc)
