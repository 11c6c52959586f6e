"""The robots' proprioceptive sensors, read and corrupted together once per control step.

Wheel encoders (quantized to ticks, with read jitter), compass (per-episode bias and noise) and IMU (gyro
with a per-episode bias and noise, accelerometer with noise) of all robots are gathered from the physics
with one index operation per array (``qpos``, ``sensordata``), and their noise is drawn in one call. The
corruptors are ``tasks.mujoco.noise``'s, with per-component settings; ``sample_reference`` applies them
one call per kind.

``read`` does the arithmetic in Python floats: for a team of three robots (29 numbers) that is several
times cheaper than numpy calls, whose fixed cost dominates on arrays this small (all the more right after
the physics step, when numpy's code is out of the caches). It gives the same values as the corruptors with
the noise drawn in the same order, up to the last bit of ``atan2``.
"""

from __future__ import annotations

import math
import operator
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


_TAU = 2.0 * math.pi
#: Readings whose noise ``Proprioception.read`` draws at once.
NOISE_BLOCK = 64


def _tuple_getter(indices: list[int]):
    """``operator.itemgetter`` that returns a tuple also for one index."""
    if len(indices) > 1:
        return operator.itemgetter(*indices)
    (k,) = indices
    return lambda values: (values[k],)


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
        # Per-component constants of the fused path (``read``).
        self._resolution = np.broadcast_to(self.encoder.resolution, self._wheel_adr.shape).tolist()
        self._imu_std = self.imu._noise_std.tolist()
        # Per robot: getters of its left and right wheels' angles (always tuples) and 1 / their counts.
        self._side_terms = []
        for sl, rb in zip(self._slices, robots):
            left = [sl.start + int(k) for k in rb.left_wheels]
            right = [sl.start + int(k) for k in rb.right_wheels]
            self._side_terms.append((_tuple_getter(left), 1.0 / len(left), _tuple_getter(right), 1.0 / len(right)))
        self._n_wheels = len(self._wheel_adr)
        self._n_noisy = (self._n_wheels if self.encoder._jitter > 0.0 else 0,
                         n if self.compass._noise_std > 0.0 else 0)
        self._zeros = [0.0] * n
        self._compass_bias = self._zeros
        self._imu_bias = [0.0] * (6 * n)
        self._views_of: int | None = None
        self._block: list = []
        self._block_next = 0
        self._block_source = None

    def reset(self, random_state: np.random.RandomState) -> None:
        """Draw the per-episode biases."""
        self.compass.reset(random_state)
        self.imu.reset(random_state)
        n = self.n_robots
        self._compass_bias = np.broadcast_to(self.compass.bias, n).tolist()
        self._imu_bias = np.broadcast_to(self.imu.bias, 6 * n).tolist()
        self._block_source = None  # a new episode draws a new block

    def true_headings(self, data) -> np.ndarray:
        """Headings of the IMU x axes in the floor plane (the 'compass' framexaxis sensors) [rad] (n_robots,)."""
        sd = data.sensordata
        return np.arctan2(sd[self._compass_adr + 1], sd[self._compass_adr])

    def _views(self, data) -> None:
        self._views_of = id(data)
        self._qpos = data.qpos
        self._sensordata = data.sensordata

    def read(self, data, random_state) -> tuple[list, list, list, list]:
        """The corrupted readings as Python floats: encoders (n_wheels_total,), compass (n_robots,), IMU
        (6 n_robots: each robot's gyro, then accelerometer) and per robot its (left, right) mean wheel angle.

        Each reading takes its standard normals in the corruptors' order (encoders, compass, IMU; only for the
        kinds that have noise) from ``random_state``, drawn ahead ``NOISE_BLOCK`` readings at a time: the same
        numbers as one draw per reading, as long as nothing else draws from ``random_state`` in between.
        """
        if self._views_of != id(data):
            self._views(data)
        angles = self._qpos.take(self._wheel_adr).tolist()
        sensors = self._sensordata.take(self._sensor_adr).tolist()
        n = self.n_robots
        z = self._normals(random_state)
        n_enc, n_compass = self._n_noisy
        # Encoders: ticks = angle / resolution + jitter, rounded half to even (as np.rint), back to radians.
        res = self._resolution
        jitter, quantize = self.encoder._jitter, self.encoder._quantize
        if n_enc and quantize:
            encoders = [round(a / r + jitter * e) * r for a, r, e in zip(angles, res, z)]
        elif n_enc:
            encoders = [(a / r + jitter * e) * r for a, r, e in zip(angles, res, z)]
        elif quantize:
            encoders = [round(a / r) * r for a, r in zip(angles, res)]
        else:
            encoders = angles
        # Compass: heading + bias + noise, wrapped to [-pi, pi).
        compass_std = self.compass._noise_std
        noise = [compass_std * e for e in z[n_enc:n_enc + n]] if n_compass else self._zeros
        headings = [(math.atan2(y, x) + b + e + math.pi) % _TAU - math.pi
                    for x, y, b, e in zip(sensors[:n], sensors[n:2 * n], self._compass_bias, noise)]
        # IMU: value + bias + noise.
        if self.imu._noisy:
            imu_out = [v + b + e * s for v, b, e, s in
                       zip(sensors[2 * n:], self._imu_bias, z[n_enc + n_compass:], self._imu_std)]
        else:
            imu_out = [v + b for v, b in zip(sensors[2 * n:], self._imu_bias)]
        sides = [(sum(left(encoders)) * kl, sum(right(encoders)) * kr) for left, kl, right, kr in self._side_terms]
        return encoders, headings, imu_out, sides

    def _normals(self, random_state) -> list:
        """This reading's standard normals (a list), from a block drawn ahead from ``random_state``."""
        if random_state is not self._block_source or self._block_next == len(self._block):
            size = sum(self._n_noisy) + (6 * self.n_robots if self.imu._noisy else 0)
            self._block = random_state.normal(0.0, 1.0, size=(NOISE_BLOCK, size)).tolist() if size else [[]]
            self._block_source = random_state
            self._block_next = 0
        z = self._block[self._block_next]
        self._block_next += 1
        return z

    def sample(self, data, random_state: np.random.RandomState) -> ProprioceptiveReading:
        """``read``, as arrays."""
        encoders, headings, imu, sides = self.read(data, random_state)
        enc = np.array(encoders)
        imu = np.array(imu).reshape(self.n_robots, 6)
        return ProprioceptiveReading([enc[sl] for sl in self._slices], np.array(headings), imu[:, :3], imu[:, 3:],
                                     np.array(sides))

    def sample_reference(self, data, random_state: np.random.RandomState) -> ProprioceptiveReading:
        """The same reading with one corruptor call per kind (numpy arithmetic), for tests."""
        enc = self.encoder(data.qpos[self._wheel_adr], random_state)
        sensors = data.sensordata[self._sensor_adr]
        compass = self.compass(np.arctan2(sensors[self._compass_y], sensors[self._compass_x]), random_state)
        imu = self.imu(sensors[self._imu], random_state).reshape(self.n_robots, 6)
        return ProprioceptiveReading([enc[sl] for sl in self._slices], compass, imu[:, :3], imu[:, 3:],
                                     self._side @ enc)
