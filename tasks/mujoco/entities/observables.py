"""The robots' observables: what each robot senses, and a privileged group of ground truth for analysis.

Most observables read ``Robot.readings``, which the task writes once per control step, at its end (the
proprioceptive readings, the pose estimate, the messages, and the laser and sonar at their scan rates). Such
a value can only honour dm_control's observable options where every sample falls on the end of a control
step; ``check_options`` rejects the rest at the episode start with a ``ConfigError``:

- ``update_interval``: an int, a whole number of control steps (the physics steps of one control step,
  ``n``, times k), or, with ``buffer_size`` 1, a divisor of ``n`` (the value then changes once per control
  step). For the laser and the sonar the interval is also the scan period: a scan is cast every
  ``update_interval / n`` control steps (every control step for a divisor of ``n``). Callable (random)
  intervals are rejected.
- ``delay``: an int, a whole number of control steps (``n`` times k); the observation then shows the
  reading of k control steps ago. Callable delays are rejected.
- ``buffer_size``: any, with a whole-control-step ``update_interval`` (the buffer holds the last readings,
  one per sample).
- ``aggregator``: any (dm_control applies it to the buffer).

``onboard_camera`` and ``privileged_pose`` are computed from the physics in their callables, so every option
means what dm_control defines for them.

The privileged observables (names starting with ``privileged_``) are ground truth no real robot measures:
they are disabled in the robots' observations by default (``MujocoTaskConfig.privileged_observations``
enables them, for analysis).
"""

from __future__ import annotations

import numpy as np
from dm_control import composer
from dm_control.composer.observation import observable

from sqkf.errors import ConfigError

__all__ = ["RobotObservables", "PRIVILEGED", "check_options"]

#: The privileged observables: ground truth, off in the robots' observations by default.
PRIVILEGED = ("privileged_wheel_slip", "privileged_pose")

#: Readings the task replaces with new arrays at every control step (``RobotReadings``); the goal stays.
_FRESH_READINGS = frozenset({
    "encoders", "compass", "gyro", "accelerometer", "pose_estimate", "wheel_slip", "peer_pose_estimates",
    "peer_message_age", "peer_laser", "peer_sonar"})


def _fresh(obs: observable.Observable, fresh: bool = True) -> observable.Observable:
    """Mark ``obs`` as returning, at every evaluation, a new float64 array that nothing writes to later, so
    that the environment's updater hands it out without a copy (``environment._ScheduledUpdater``). The
    mark holds while the observable has no corruptor or one marked ``fresh_values`` as well."""
    obs.fresh_values = fresh
    return obs


def _reader(attr: str):
    def read(physics):
        del physics
        return getattr(read.readings, attr)

    return read


def check_options(robot_name: str, name: str, obs: observable.Observable, substeps: int) -> None:
    """Reject options of an observable that reads a control-step reading (``obs.reading`` set) that it could
    not honour (see the module docstring); observables computed in their callable pass.

    Args:
        robot_name: The robot's name, for the message.
        name: The observable's name.
        obs: The observable.
        substeps: Physics steps per control step (n).

    Raises:
        ConfigError: an option the observable cannot honour, naming it and what is accepted.
    """
    if getattr(obs, "reading", None) is None:
        return
    n = substeps
    interval = obs.update_interval
    delay = 0 if obs.delay is None else obs.delay  # None: dm_control's defaults
    buffer_size = 1 if obs.buffer_size is None else obs.buffer_size
    what = f"observable {robot_name}/{name} reads a value written once per control step ({n} physics steps)"
    if not isinstance(interval, (int, np.integer)) or isinstance(interval, bool) or interval < 1 or not (
            interval % n == 0 or (buffer_size == 1 and n % interval == 0)):
        raise ConfigError(f"{what}: update_interval must be an integer multiple of {n} (or, with buffer_size 1, "
                          f"a divisor of {n}), got {interval!r}")
    if not isinstance(delay, (int, np.integer)) or isinstance(delay, bool) or delay < 0 or delay % n:
        raise ConfigError(f"{what}: delay must be an integer multiple of {n} (>= 0), got {delay!r}")


def _true_pose(robot):
    def read(physics):
        return robot.true_pose(physics)

    return read


class RobotObservables(composer.Observables):
    """Per-robot observables, read from ``Robot.readings``: the task writes the proprioceptive readings, the
    pose estimate, slip and messages once per control step, and casts and corrupts the laser and sonar of the
    whole team at these observables' update intervals (``sensors.suite``).

    ========================  ===================  ======================================================
    name                      shape                meaning
    ========================  ===================  ======================================================
    wheel_encoders            (n_wheels,)          wheel angles from the encoders [rad] (quantized, noisy)
    compass                   (1,)                 heading [rad] with bias and noise
    gyro                      (3,)                 angular velocity, IMU frame [rad/s]
    accelerometer             (3,)                 specific force, IMU frame [m/s^2]
    laser                     (n_beams,)           ranges -90°..+90° [m]; max range = no return
    sonar                     (n_sonar,)           ranges per transducer [m]; max range = no return
    pose_estimate             (3,)                 dead-reckoned x [m], y [m], θ [rad]
    goal_position             (2,)                 the goal, known in advance [m]
    peer_pose_estimates       (n_peers, 3)         the peers' shared pose estimates
    peer_message_age          (n_peers,)           control steps since each peer's message; -1 none yet
    peer_laser                (n_peers, n_beams)   the peers' shared laser scans [m]
    peer_sonar                (n_peers, 16)        the peers' shared sonar ranges [m], padded with max range
    onboard_camera            (h, w, 3)            RGB render (disabled by default)
    ========================  ===================  ======================================================

    Privileged (ground truth, disabled unless ``MujocoTaskConfig.privileged_observations``):

    ========================  ===================  ======================================================
    privileged_wheel_slip     (n_wheels,)          true slip ratio per wheel [-] (``sensors.slip``)
    privileged_pose           (3,)                 true x [m], y [m], yaw [rad] of the robot frame
    ========================  ===================  ======================================================
    """

    def _generic(self, attr: str) -> observable.Generic:
        read = _reader(attr)
        read.readings = self._entity.readings
        obs = _fresh(observable.Generic(read), attr in _FRESH_READINGS)
        #: What the observable reads (the environment's updater may read it directly, see there).
        obs.reading = (self._entity.readings, attr)
        return obs

    @composer.observable
    def wheel_encoders(self):
        return self._generic("encoders")

    @composer.observable
    def compass(self):
        return self._generic("compass")

    @composer.observable
    def gyro(self):
        return self._generic("gyro")

    @composer.observable
    def accelerometer(self):
        return self._generic("accelerometer")

    @composer.observable
    def pose_estimate(self):
        return self._generic("pose_estimate")

    @composer.observable
    def privileged_wheel_slip(self):
        return self._generic("wheel_slip")

    @composer.observable
    def privileged_pose(self):
        return observable.Generic(_true_pose(self._entity))

    @composer.observable
    def goal_position(self):
        return self._generic("goal_position")

    @composer.observable
    def peer_pose_estimates(self):
        return self._generic("peer_pose_estimates")

    @composer.observable
    def peer_message_age(self):
        return self._generic("peer_message_age")

    @composer.observable
    def peer_laser(self):
        return self._generic("peer_laser")

    @composer.observable
    def peer_sonar(self):
        return self._generic("peer_sonar")

    @composer.observable
    def laser(self):
        return self._generic("laser")

    @composer.observable
    def sonar(self):
        return self._generic("sonar")

    @composer.observable
    def onboard_camera(self):
        return observable.MJCFCamera(self._entity._camera, height=240, width=320)

