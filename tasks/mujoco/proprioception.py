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
        self._sides_of = [(rb.left_wheels.tolist(), rb.right_wheels.tolist()) for rb in robots]
        self._wheel_start = [sl.start for sl in self._slices]
        self._n_wheels = len(self._wheel_adr)
        self._views_of: int | None = None

    def reset(self, random_state: np.random.RandomState) -> None:
        """Draw the per-episode biases."""
        self.compass.reset(random_state)
        self.imu.reset(random_state)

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

        The noise is drawn in one call, in the corruptors' order (encoders, compass, IMU), and only for the
        kinds that have noise, as the corruptors do.
        """
        if self._views_of != id(data):
            self._views(data)
        angles = self._qpos.take(self._wheel_adr).tolist()
        sensors = self._sensordata.take(self._sensor_adr).tolist()
        n, w = self.n_robots, self._n_wheels
        enc, compass, imu = self.encoder, self.compass, self.imu
        jitter, compass_std = enc._jitter, compass._noise_std
        n_enc = w if jitter > 0.0 else 0
        n_compass = n if compass_std > 0.0 else 0
        n_imu = 6 * n if imu._noisy else 0
        total = n_enc + n_compass + n_imu
        z = random_state.normal(0.0, 1.0, size=total).tolist() if total else []
        # Encoders: ticks = angle / resolution + jitter, rounded half to even (as np.rint), back to radians.
        res = self._resolution
        if not enc._quantize and jitter == 0.0:
            encoders = angles
        elif jitter > 0.0:
            ticks = [a / r + jitter * e for a, r, e in zip(angles, res, z[:w])]
            encoders = [round(t) * r if enc._quantize else t * r for t, r in zip(ticks, res)]
        else:
            encoders = [round(a / r) * r for a, r in zip(angles, res)]
        # Compass: heading + bias + noise, wrapped to [-pi, pi).
        bias = compass.bias.tolist() if isinstance(compass.bias, np.ndarray) else [compass.bias] * n
        noise = [compass_std * e for e in z[n_enc:n_enc + n]] if n_compass else [0.0] * n
        headings = [(math.atan2(y, x) + b + e + math.pi) % _TAU - math.pi
                    for x, y, b, e in zip(sensors[:n], sensors[n:2 * n], bias, noise)]
        # IMU: value + bias + noise.
        values = sensors[2 * n:]
        imu_bias = imu.bias.tolist() if isinstance(imu.bias, np.ndarray) else [imu.bias] * (6 * n)
        if n_imu:
            imu_out = [v + b + e * s for v, b, e, s in zip(values, imu_bias, z[n_enc + n_compass:], self._imu_std)]
        else:
            imu_out = [v + b for v, b in zip(values, imu_bias)]
        sides = []
        for start, (left, right) in zip(self._wheel_start, self._sides_of):
            sides.append((sum(encoders[start + k] for k in left) / len(left),
                          sum(encoders[start + k] for k in right) / len(right)))
        return encoders, headings, imu_out, sides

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
