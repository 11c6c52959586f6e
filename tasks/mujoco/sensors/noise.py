"""Sensor noise: named presets (frozen settings) and the corruptors that apply them.

Each corruptor has dm_control's corruptor signature ``corruptor(value, random_state) -> value`` and draws all
of its randomness from the ``random_state`` it is given (never from the global numpy RNG): a
``numpy.random.RandomState`` or a ``numpy.random.Generator`` (the task passes each sensor's own stream of the
episode, ``tasks.mujoco.streams``). Per-episode quantities (compass and gyro biases) are drawn in
``reset(random_state)``; the dead reckoning's initial pose error (``initial_position_std``,
``initial_heading_std``: a surveyed but imperfect start pose) is drawn by the sensor suite.

Sources of the ``realistic`` numbers (``noisy`` is three times each, ``perfect`` none):

- encoders: 500 ticks per motor revolution (Pioneer 3 operations manual / Webots guide), times the gear ratio
  of ``models/specs.py``; a read jitter of 1 tick.
- compass: the Pioneer TCM2 compass module is specified at about 1° heading accuracy; we use a per-episode
  bias with a 1° standard deviation and 0.5° read noise.
- laser: SICK LMS-2xx, 180° field, 1° resolution, ±15 mm typical range error (SICK datasheet); 1% dropouts.
- sonar: Polaroid 6500-series transducers on Pioneer rings, beam about 30° wide, a few cm of range error;
  we quantize to 2 cm and add 3 cm noise and 2% missed echoes.
- start pose: 2 cm per axis and 1° (chosen: a start pose measured by hand with a tape and a protractor).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from sqkf.errors import ConfigError
from tasks.mujoco.validation import check_bool, check_number

__all__ = [
    "SensorNoise",
    "PRESETS",
    "preset_names",
    "get_preset",
    "EncoderCorruptor",
    "CompassCorruptor",
    "VectorCorruptor",
    "RangeCorruptor",
    "PredrawnNoise",
    "range_readings_into",
]


@dataclass(frozen=True)
class SensorNoise:
    """Noise settings of all simulated sensors (frozen; one instance per named preset).

    Attributes:
        quantize_encoders: Round encoder angles to whole ticks.
        encoder_noise_ticks: Std. dev. of the additive read jitter [ticks].
        compass_bias_std: Std. dev. of the per-episode compass bias [rad].
        compass_noise_std: Std. dev. of the per-reading compass noise [rad].
        gyro_bias_std: Std. dev. of the per-episode gyro bias [rad/s].
        gyro_noise_std: Std. dev. of the gyro read noise [rad/s].
        accel_noise_std: Std. dev. of the accelerometer read noise [m/s^2].
        laser_noise_std: Std. dev. of the laser range noise [m].
        laser_dropout: Probability that a laser beam returns nothing (reads max range) [-].
        sonar_noise_std: Std. dev. of the sonar range noise [m].
        sonar_resolution: Sonar range quantum [m]; 0 disables the quantization.
        sonar_dropout: Probability that a sonar misses its echo (reads max range) [-].
        initial_position_std: Std. dev. of the error of each robot's start position given to its dead
            reckoning, per axis [m]: a surveyed but imperfect start pose.
        initial_heading_std: Std. dev. of the error of the start heading given to the dead reckoning [rad].
    """

    quantize_encoders: bool = False
    encoder_noise_ticks: float = 0.0
    compass_bias_std: float = 0.0
    compass_noise_std: float = 0.0
    gyro_bias_std: float = 0.0
    gyro_noise_std: float = 0.0
    accel_noise_std: float = 0.0
    laser_noise_std: float = 0.0
    laser_dropout: float = 0.0
    sonar_noise_std: float = 0.0
    sonar_resolution: float = 0.0
    sonar_dropout: float = 0.0
    initial_position_std: float = 0.0
    initial_heading_std: float = 0.0

    def __post_init__(self) -> None:
        check_bool("sensor noise quantize_encoders", self.quantize_encoders)
        for f in dataclasses.fields(self):
            if f.name == "quantize_encoders":
                continue
            check_number(f"sensor noise {f.name}", getattr(self, f.name), 0.0)
        for name in ("laser_dropout", "sonar_dropout"):
            if getattr(self, name) > 1.0:
                raise ConfigError(f"sensor noise {name} is a probability in [0, 1], got {getattr(self, name)!r}")

    def scaled(self, factor: float) -> SensorNoise:
        """The same preset with every noise magnitude and probability multiplied by ``factor``."""
        if not (math.isfinite(factor) and factor >= 0.0):
            raise ConfigError(f"noise scale factor must be a finite number >= 0, got {factor!r}")
        changes = {
            f.name: min(getattr(self, f.name) * factor, 1.0) if f.name.endswith("dropout")
            else getattr(self, f.name) * factor
            for f in dataclasses.fields(self)
            if f.name not in ("quantize_encoders", "sonar_resolution")
        }
        return dataclasses.replace(self, **changes)


_REALISTIC = SensorNoise(
    quantize_encoders=True,
    encoder_noise_ticks=1.0,
    compass_bias_std=math.radians(1.0),
    compass_noise_std=math.radians(0.5),
    gyro_bias_std=0.002,
    gyro_noise_std=0.005,
    accel_noise_std=0.05,
    laser_noise_std=0.01,
    laser_dropout=0.01,
    sonar_noise_std=0.03,
    sonar_resolution=0.02,
    sonar_dropout=0.02,
    initial_position_std=0.02,
    initial_heading_std=math.radians(1.0),
)

#: Named presets: ``perfect`` (noise-free features, for debugging and ablations), ``realistic`` (the
#: published sensor specifications, the default) and ``noisy`` (three times the realistic noise).
PRESETS: dict[str, SensorNoise] = {
    "perfect": SensorNoise(),
    "realistic": _REALISTIC,
    "noisy": _REALISTIC.scaled(3.0),
}


def preset_names() -> tuple[str, ...]:
    """The accepted preset names."""
    return tuple(PRESETS)


def get_preset(name: str | SensorNoise) -> SensorNoise:
    """Return the noise preset called ``name`` (a ``SensorNoise`` is passed through).

    Raises:
        ConfigError: ``name`` is not one of `preset_names()`.
    """
    if isinstance(name, SensorNoise):
        return name
    try:
        return PRESETS[name]
    except (KeyError, TypeError):
        raise ConfigError(
            f"unknown sensor noise preset {name!r}; accepted: {', '.join(preset_names())}"
        ) from None


class EncoderCorruptor:
    """Quantizes wheel angles to whole encoder ticks and adds read jitter.

    Args:
        ticks_per_rev: Encoder ticks per wheel revolution (motor ticks times the gear ratio) [-], a scalar
            or one per wheel.
        noise: The noise settings.
    """

    def __init__(self, ticks_per_rev, noise: SensorNoise):
        ticks = np.asarray(ticks_per_rev, dtype=float)
        if not np.all(ticks > 0):
            raise ConfigError(f"encoder ticks_per_rev must be > 0, got {ticks_per_rev!r}")
        self.resolution = 2.0 * math.pi / ticks  # [rad/tick], a scalar or one per wheel
        self._quantize = noise.quantize_encoders
        self._jitter = noise.encoder_noise_ticks

    def __call__(self, value: np.ndarray, random_state: np.random.RandomState) -> np.ndarray:
        """Wheel angles [rad] (n_wheels,) -> measured wheel angles [rad] (n_wheels,)."""
        if not self._quantize and self._jitter == 0.0:
            return np.array(value, dtype=float)
        ticks = np.divide(value, self.resolution)
        if self._jitter > 0.0:
            ticks += random_state.normal(0.0, self._jitter, size=ticks.shape)
        if self._quantize:
            np.rint(ticks, out=ticks)  # half to even, as np.round
        ticks *= self.resolution
        return ticks


def _wrap(angle):
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


class CompassCorruptor:
    """Adds a per-episode bias and read noise to headings and wraps them to [-π, π).

    Args:
        noise: The noise settings.
        size: Number of compasses corrupted together (None: one scalar heading).
    """

    def __init__(self, noise: SensorNoise, size: int | None = None):
        self._bias_std = noise.compass_bias_std
        self._noise_std = noise.compass_noise_std
        self._size = size
        self.bias: float | np.ndarray = 0.0  # [rad], drawn in reset()

    def reset(self, random_state: np.random.RandomState) -> None:
        self.bias = random_state.normal(0.0, self._bias_std, size=self._size) if self._bias_std > 0.0 else 0.0

    def __call__(self, value, random_state: np.random.RandomState):
        """True heading(s) [rad] -> measured heading(s) [rad]."""
        noise = random_state.normal(0.0, self._noise_std, size=self._size) if self._noise_std > 0.0 else 0.0
        if self._size is None:
            return float(_wrap(value + self.bias + noise))
        out = np.add(value, self.bias)
        out += noise
        out += np.pi  # _wrap, in place
        np.remainder(out, 2.0 * np.pi, out=out)
        out -= np.pi
        return out


class VectorCorruptor:
    """Adds a per-episode bias and white noise to a vector reading (gyro, accelerometer).

    Args:
        noise_std: Noise std. dev., a scalar or one per component.
        bias_std: Std. dev. of the per-episode bias, a scalar or one per component.
    """

    def __init__(self, noise_std, bias_std=0.0):
        self._noise_std = np.asarray(noise_std, dtype=float)
        self._bias_std = np.asarray(bias_std, dtype=float)
        self._noisy = bool(np.any(self._noise_std > 0.0))
        self.bias: np.ndarray | float = 0.0

    def reset(self, random_state: np.random.RandomState, size: int | None = None) -> None:
        if np.any(self._bias_std > 0.0):
            shape = np.shape(self._bias_std) if size is None else size
            self.bias = random_state.normal(0.0, 1.0, size=shape) * self._bias_std
        else:
            self.bias = 0.0

    def __call__(self, value: np.ndarray, random_state: np.random.RandomState) -> np.ndarray:
        out = value + self.bias
        if self._noisy:
            out += random_state.normal(0.0, 1.0, size=np.shape(value)) * self._noise_std
        return out


class RangeCorruptor:
    """Range-finder noise: Gaussian range error, optional quantization, dropouts, clipping to max range.

    A beam without a return, and a dropped beam, reads ``max_range`` (the convention of the SICK LMS and
    of ARIA's sonar readings), so that observations never hold NaN or infinity.

    The task corrupts whole scans straight from the ray casts with noise drawn ahead in blocks (``draw``, then
    ``readings_into``, one compiled call per scan); ``corrupt_returns`` is the same corruption in numpy, and
    ``__call__`` applies it with the noise drawn on the spot.
    """

    def __init__(self, max_range: float, noise_std: float, dropout: float, resolution: float = 0.0):
        self.max_range = float(max_range)
        self._noise_std = noise_std
        self._dropout = dropout
        self._resolution = resolution

    def draw(self, random_state, shape) -> np.ndarray:
        """Noise for readings of ``shape``: the Gaussian range error [m], and ``inf`` where the reading drops
        out. The draws, in this order: the errors (if ``noise_std`` > 0), then one uniform number per reading
        for the dropouts (if ``dropout`` > 0)."""
        if self._noise_std > 0.0:
            noise = random_state.normal(0.0, self._noise_std, size=shape)
        else:
            noise = np.zeros(shape)
        if self._dropout > 0.0:
            np.copyto(noise, np.inf, where=random_state.random(shape) < self._dropout)  # uniform in [0, 1)
        return noise

    def corrupt_returns(self, returns: np.ndarray, noise: np.ndarray) -> np.ndarray:
        """Measured ranges [m] (a new array) from true returns [m] (``inf`` where there is no return within
        ``max_range``) and noise from ``draw`` of the same shape."""
        out = np.add(returns, noise)
        if self._resolution > 0.0:
            out /= self._resolution
            np.rint(out, out=out)  # half to even, as np.round
            out *= self._resolution
        np.minimum(out, self.max_range, out=out)  # no return, or dropped: max range
        return np.maximum(out, 0.0, out=out)

    def readings_into(self, dist: np.ndarray, offsets: np.ndarray | None, rays_per_reading: int, noise: np.ndarray,
                      out: np.ndarray) -> None:
        """Measured ranges into ``out`` (n_readings,) straight from ``mj_multiRay``'s hit distances (n_readings
        * rays_per_reading,) (-1: no hit), less the rays' ``offsets`` (None: none): each reading is the nearest
        return among its rays (``ranging.hit_returns``), corrupted with ``noise`` (n_readings,) from ``draw``
        (``corrupt_returns``). One compiled call (``range_readings_into``), the same numbers."""
        range_readings_into(dist, _NO_OFFSETS if offsets is None else offsets, offsets is not None, self.max_range,
                            int(rays_per_reading), noise, float(self._resolution), out)

    def __call__(self, value: np.ndarray, random_state: np.random.RandomState) -> np.ndarray:
        """True ranges [m] (n,) with ``max_range`` for no return -> measured ranges [m] (n,)."""
        value = np.asarray(value, dtype=float)
        if self._noise_std == 0.0 and self._dropout == 0.0 and self._resolution == 0.0:
            return np.array(value, dtype=float)
        returns = np.where(value >= self.max_range, np.inf, value)
        return self.corrupt_returns(returns, self.draw(random_state, value.shape))


_NO_OFFSETS = np.zeros(0)


@njit(cache=True)
def range_readings_into(dist, offsets, has_offsets, max_range, rays_per_reading, noise, resolution, out):
    """``RangeCorruptor.readings_into``, compiled: the operations of ``ranging.hit_returns``, a minimum over
    each reading's rays, and ``RangeCorruptor.corrupt_returns``, in that order, number by number."""
    for j in range(out.shape[0]):
        nearest = np.inf
        for k in range(j * rays_per_reading, (j + 1) * rays_per_reading):
            d = dist[k]
            if d < 0.0:
                continue
            r = d - offsets[k] if has_offsets else d
            if r >= max_range:
                continue
            r = max(r, 0.0)
            if r < nearest:
                nearest = r
        value = nearest + noise[j]
        if resolution > 0.0:
            value = np.rint(value / resolution) * resolution
        out[j] = max(min(value, max_range), 0.0)


class PredrawnNoise:
    """A ``RangeCorruptor``'s noise for a stream of readings of one shape, drawn ``block`` readings at a time.

    Drawing a block costs one or two generator calls where drawing every reading on its own would cost them
    at every reading; the readings' noise is the same sequence of draws, taken in a different order.

    Args:
        corruptor: The corruptor whose ``draw`` makes the noise.
        random_state: The generator the noise comes from (nothing else should draw from it).
        shape: Shape of one reading.
        block: Readings per draw.
    """

    def __init__(self, corruptor: RangeCorruptor, random_state, shape, block: int = 16):
        self._corruptor = corruptor
        self._random_state = random_state
        self._shape = tuple(shape)
        self._block = int(block)
        self._noise = np.zeros((0, *self._shape))
        self._next = 0

    def next(self) -> np.ndarray:
        """The noise of the next reading (a read-only view, for ``RangeCorruptor.readings_into``)."""
        if self._next == len(self._noise):
            self._noise = self._corruptor.draw(self._random_state, (self._block, *self._shape))
            self._noise.flags.writeable = False
            self._next = 0
        noise = self._noise[self._next]
        self._next += 1
        return noise
