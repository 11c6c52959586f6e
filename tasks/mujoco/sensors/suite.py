"""The team's sensor suite: proprioception, wheel slip, dead reckoning, laser and sonar, and messages.

Once per control step, at its end (``sense``): the proprioceptive sensors of all robots are read and corrupted
(``proprioception``; one reading that the observations, the dead reckoning and the messages all use), each
robot's dead reckoning advances, the wheel slip is measured, and the robots exchange their messages
(``comms``). At the scan rates (``scan``, first) the lasers and sonars of the whole team are cast in a ray
scene of their own (``ranging.RayScene``) and corrupted together (``noise.RangeCorruptor``). The results go
into each robot's ``readings``, which the observables read. Nothing runs per physics substep.

The scan rates are the laser and sonar observables' ``update_interval`` (whole control steps; the config's
``sensing_period`` and ``sonar_period`` set their defaults), the same for every robot.

Each random process draws from a stream of its own (``tasks.mujoco.streams``): the proprioceptive noise and
biases, the laser noise, the sonar noise, the message losses and the dead reckoning's initial pose error,
so that switching one off changes nothing else.

The per-step work is written for a small team, where the fixed cost of each numpy call (a few microseconds
on arrays of a few numbers) outweighs the arithmetic: the proprioception, slip and dead reckoning of the
team run in one compiled call (``sense_team``, numba), the scans of all robots are cast and corrupted
together, and the remaining numpy calls are few and batched (``analysis.benchmarks.mujoco_task`` measures
the cost).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from models import specs as model_specs
from sqkf.errors import ConfigError
from tasks.mujoco.sensors import calibration, ranging
from tasks.mujoco.sensors.comms import CommunicationChannel
from tasks.mujoco.sensors.noise import PredrawnNoise, RangeCorruptor
from tasks.mujoco.sensors.odometry import STATE_SIZE, DeadReckoning, dead_reckoning_step, wrap_angle
from tasks.mujoco.sensors.proprioception import Proprioception, corrupt_into
from tasks.mujoco.sensors.slip import TeamSlipGauge, WheelSlipGauge, slip_into

__all__ = ["SensorSuite", "sense_team", "MESSAGE_SONAR"]

#: Sonar readings in a message: the largest ring (the 3-AT's 16); a smaller ring is padded with max range.
MESSAGE_SONAR = max(len(model_specs.PIONEER3DX.sonar), len(model_specs.PIONEER3AT.sonar))


class SensorSuite:
    """The sensors of a team of robots, read once per control step.

    Args:
        robots: The robots (``entities.Robot``).
        config: The world's ``MujocoTaskConfig``.
        model_paths: MJCF files per model name (for the odometry calibration).
        ray_group: Geom group of the geoms the range finders see.
    """

    def __init__(self, robots, config, model_paths: dict, ray_group: int):
        self.robots = list(robots)
        self.config = config
        self._ray_group = ray_group
        n = len(self.robots)
        sensing, noise = config.sensing, config.noise
        self.channel = CommunicationChannel(n, 3 + sensing.laser_beams + MESSAGE_SONAR, config.comms)
        # Message layout: pose estimate (3), laser (n_beams), sonar padded with max range (16).
        self._messages = np.full((n, self.channel.message_size), sensing.sonar_max_range)
        #: Odometry constants per robot: measured (``calibration.calibrate``) or the nominal geometry.
        self.odometry_constants = []
        for rb in self.robots:
            if config.calibrate_odometry:
                cal = calibration.calibrate(type(rb), config.physics_timestep, model_paths.get(rb.MODEL))
                self.odometry_constants.append((cal.wheel_radius, cal.track_width))
            else:
                self.odometry_constants.append((rb.wheel_radius, rb.track_width))
        #: The team's dead-reckoning states (``odometry.STATE_SIZE`` per robot), advanced by ``sense_team``.
        self._odometry_states = np.zeros((n, STATE_SIZE))
        self._odometry_geometry = np.array(self.odometry_constants, dtype=float)  # (wheel radius, track width)
        self.odometry = [DeadReckoning(r, b, config.compass_gain, state=self._odometry_states[i])
                         for i, (r, b) in enumerate(self.odometry_constants)]
        #: The range noise of every robot's laser and sonar (one setting for the team).
        self.laser_corruptor = RangeCorruptor(sensing.laser_max_range, noise.laser_noise_std, noise.laser_dropout)
        self.sonar_corruptor = RangeCorruptor(sensing.sonar_max_range, noise.sonar_noise_std, noise.sonar_dropout,
                                              noise.sonar_resolution)
        self._laser_every = self._sonar_every = 1  # control steps per scan, from the observables at each reset
        self._control_step = 0
        self._scanning: tuple = ()
        self._laser_team: ranging.TeamRayCaster | None = None
        self._sonar_team: ranging.TeamRayCaster | None = None
        self._estimates = np.zeros((n, 3))  # the latest pose estimates
        self._streams: dict = {}
        # Set in bind, once the model is compiled.
        self.gauges: list[WheelSlipGauge] = []
        self.team_slip: TeamSlipGauge | None = None
        self.proprioception: Proprioception | None = None
        self.ray_scene: ranging.RayScene | None = None
        self._model = None
        self._slip_stats = np.zeros((3, sum(len(rb.WHEELS) for rb in self.robots)))

    # --- set-up --------------------------------------------------------------------------------------------

    def bind(self, physics) -> None:
        """Build the ray scene, the slip gauges, the proprioception and the readings' layout for a newly
        compiled model (the robots' ``bind_physics`` done)."""
        m = physics.model.ptr
        #: The ray-visible geoms in a model of their own, for fast laser and sonar casts (None: cast in the
        #: compiled model, where some visible geom is not a primitive).
        self.ray_scene = ranging.RayScene.build(m, [self._ray_group], [rb.own_geom_ids for rb in self.robots])
        if self.ray_scene is not None:
            for i, robot in enumerate(self.robots):
                robot.use_ray_scene(self.ray_scene, i)
        self._model = m  # the raw model, for the casts (valid until the next recompilation)
        self._scanning = ()  # the team casters are rebuilt at the next episode start
        self.gauges = [WheelSlipGauge(rb.free_qvel_adr, rb.root_body_id, rb.wheel_qvel_adr, rb.wheel_offsets,
                                      rb.wheel_signs, rb.wheel_radii) for rb in self.robots]
        self.team_slip = TeamSlipGauge(self.gauges)
        self.proprioception = Proprioception(self.robots, self.config.noise)
        self._readings = [rb.readings for rb in self.robots]
        self._bind_layout()

    def _bind_layout(self) -> None:
        """The layout of a control step's readings in one array (``sense``): encoders, compass, IMU (gyro and
        accelerometer per robot), wheel slip, pose estimates; per robot, the slices of its readings."""
        n, w = len(self.robots), sum(len(rb.WHEELS) for rb in self.robots)
        compass0, imu0 = w, w + n
        slip0 = imu0 + 6 * n
        pose0 = slip0 + w
        self._pose_block = slice(pose0, pose0 + 3 * n)
        self._n_values = pose0 + 3 * n
        # Per wheel of the team: its robot, its side (0 left, 1 right) and its weight in that side's mean angle.
        sides = []
        for i, rb in enumerate(self.robots):
            for k in range(len(rb.WHEELS)):
                side = 0 if rb.side_weights[0, k] > 0 else 1
                sides.append((i, side, rb.side_weights[side, k]))
        robot, side, weight = zip(*sides)
        self._wheel_sides = (np.array(robot, dtype=np.int64), np.array(side, dtype=np.int64), np.array(weight))
        self._layout = [
            (sl, slice(compass0 + i, compass0 + i + 1), slice(imu0 + 6 * i, imu0 + 6 * i + 3),
             slice(imu0 + 6 * i + 3, imu0 + 6 * i + 6), slice(slip0 + sl.start, slip0 + sl.stop),
             slice(pose0 + 3 * i, pose0 + 3 * i + 3))
            for i, sl in enumerate(self.team_slip.slices)]

    def reset(self, physics, streams: dict, substeps: int) -> None:
        """Start an episode: new per-episode biases, the scans configured from the observables, a first scan,
        the dead reckoning restarted from the (surveyed) start poses, and a first reading.

        Args:
            physics: The physics, in the episode's start state.
            streams: The episode's random streams (``tasks.mujoco.streams.episode_streams``).
            substeps: Physics steps per control step.
        """
        self._streams = streams
        self.proprioception.reset(streams["proprioception"])
        self.channel.reset()
        self._control_step = 0
        self._configure_scans(substeps)
        # The scans' noise, drawn ahead a block of scans at a time.
        self._laser_noise = PredrawnNoise(self.laser_corruptor, streams["laser"], self._laser_shape)
        self._sonar_noise = PredrawnNoise(self.sonar_corruptor, streams["sonar"], (len(self._sonar_message_index),))
        if self.ray_scene is not None:
            # Before the first scan: the episode's scene (box, obstacles) is new, and it may start at the
            # time the last one started, so the cached poses would be the last episode's.
            self.ray_scene.invalidate()
        data = physics.data.ptr
        self.scan(data, laser=True, sonar=True)
        self.restart_estimates(physics)
        self.sense(physics, integrate=False)

    def _scan_period(self, name: str, substeps: int) -> int:
        """Control steps between scans of the laser or sonar: their observables' common update interval."""
        intervals = {int(getattr(rb.observables, name).update_interval) for rb in self.robots
                     if getattr(rb.observables, name).enabled}
        if len(intervals) > 1:
            raise ConfigError(f"the {name} observables of all robots must share one update_interval (the team "
                              f"scans together), got {sorted(intervals)}")
        return max(1, intervals.pop() // substeps) if intervals else 1

    def _configure_scans(self, substeps: int) -> None:
        """Build the team's ray casters over the robots whose laser / sonar observable is enabled (at each
        episode start; nothing is rebuilt while the set and the casters stay the same)."""
        self._laser_every = self._scan_period("laser", substeps)
        self._sonar_every = self._scan_period("sonar", substeps)
        laser = [rb.laser_caster for rb in self.robots if rb.observables.laser.enabled]
        sonar = [rb.sonar_caster for rb in self.robots if rb.observables.sonar.enabled]
        key = (tuple(map(id, laser)), tuple(map(id, sonar)))
        if key == self._scanning:
            self._clear_scans()
            return
        self._scanning = key
        nb, size = self.config.sensing.laser_beams, self.channel.message_size
        self._laser_team = ranging.TeamRayCaster(laser) if laser else None
        self._laser_readings = [rb.readings for rb in self.robots if rb.observables.laser.enabled]
        self._laser_rows = np.array([i for i, rb in enumerate(self.robots) if rb.observables.laser.enabled])
        self._laser_shape = (len(laser), nb)
        self._all_laser_rows = len(laser) == len(self.robots)
        self._sonar_team = ranging.TeamRayCaster(sonar) if sonar else None
        scanning = [(i, rb) for i, rb in enumerate(self.robots) if rb.observables.sonar.enabled]
        self._sonar_readings = [rb.readings for _, rb in scanning]
        bounds = np.cumsum([0] + [rb.N_SONAR for _, rb in scanning])
        self._sonar_slices = [slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:])]
        # Where each sonar reading goes in the flattened messages: after the pose (3) and the laser (nb).
        self._sonar_message_index = np.concatenate(
            [i * size + 3 + nb + np.arange(rb.N_SONAR) for i, rb in scanning] or [np.zeros(0, dtype=int)])
        self._clear_scans()

    def _clear_scans(self) -> None:
        """Until a robot scans (or if it never does), its readings and messages hold the max ranges."""
        nb, sensing = self.config.sensing.laser_beams, self.config.sensing
        self._messages[:] = sensing.sonar_max_range
        self._messages[:, 3:3 + nb] = sensing.laser_max_range
        for rb in self.robots:
            rb.readings.laser = np.full(nb, sensing.laser_max_range)
            rb.readings.sonar = np.full(rb.N_SONAR, sensing.sonar_max_range)

    def restart_estimates(self, physics) -> None:
        """Restart each robot's dead reckoning from its start pose, as surveyed: the true pose plus the noise
        preset's initial pose error (drawn from the ``odometry`` stream; none with ground-truth localization),
        and the slip statistics."""
        data = physics.data.ptr
        noise = self.config.noise
        rng = self._streams.get("odometry") if self.config.localization != "ground_truth" else None
        for i, rb in enumerate(self.robots):
            left, right = rb.side_weights @ data.qpos[rb.wheel_qpos_adr]
            pose = rb.true_pose(physics)
            if rng is not None and (noise.initial_position_std > 0.0 or noise.initial_heading_std > 0.0):
                pose = pose + rng.normal(0.0, 1.0, 3) * [noise.initial_position_std, noise.initial_position_std,
                                                        noise.initial_heading_std]
            self.odometry[i].reset(pose, left, right)
            rb.readings.pose_estimate = self.odometry[i].pose
        self._estimates = np.array([rb.readings.pose_estimate for rb in self.robots])
        self._slip_stats[:] = 0.0

    # --- per control step ----------------------------------------------------------------------------------

    def step(self, physics) -> None:
        """The sensing at the end of a control step: the scans that are due, then ``sense``."""
        self._control_step += 1
        k = self._control_step
        laser, sonar = k % self._laser_every == 0, k % self._sonar_every == 0
        if laser or sonar:
            self.scan(physics.data.ptr, laser, sonar)
        self.sense(physics, integrate=True)

    def sense(self, physics, integrate: bool) -> None:
        """One control step's proprioception, slip, dead reckoning and messages of all robots.

        The arithmetic runs in one compiled call (``sense_team``) that writes every reading of the step into
        one new array, of which each robot's readings are views.
        """
        data = physics.data.ptr
        values = np.empty(self._n_values)
        dead_reckon = self.config.localization != "ground_truth"
        sense_team(data.qpos, data.qvel, data.xmat.reshape(-1), data.sensordata,
                   self.proprioception.normals(self._streams["proprioception"]),
                   self.proprioception.kernel_constants(), self.team_slip.kernel_constants(), self._slip_stats,
                   self._wheel_sides, self._odometry_states, self._odometry_geometry, self.config.compass_gain,
                   dead_reckon, integrate, values)
        poses = values[self._pose_block]
        if not dead_reckon:
            poses[:] = np.array([rb.true_pose(physics) for rb in self.robots]).reshape(-1)
        # A copy: the observations are views of ``values``, which belong to the caller.
        self._estimates = poses.reshape(-1, 3).copy()
        self._messages[:, :3] = self._estimates
        inbox, age = self.channel.exchange_all(self._messages, self._streams["comms"])
        nb = self.config.sensing.laser_beams
        peer_poses, peer_laser, peer_sonar = inbox[:, :, :3], inbox[:, :, 3:3 + nb], inbox[:, :, 3 + nb:]
        for i, (rd, (enc, compass, gyro, accel, wheel_slip, pose)) in enumerate(zip(self._readings, self._layout)):
            rd.encoders = values[enc]
            rd.compass = values[compass]
            rd.gyro = values[gyro]
            rd.accelerometer = values[accel]
            rd.wheel_slip = values[wheel_slip]
            rd.pose_estimate = values[pose]
            rd.peer_pose_estimates = peer_poses[i]
            rd.peer_message_age = age[i]
            rd.peer_laser = peer_laser[i]
            rd.peer_sonar = peer_sonar[i]

    def scan(self, data, laser: bool, sonar: bool) -> None:
        """Cast and corrupt the lasers and/or sonars of all scanning robots at once: their readings and the
        robots' messages get the new ranges (shared in the same control step)."""
        key = data.time  # the ray scene copies the poses once for every cast at this time
        if laser and self._laser_team is not None:
            team = self._laser_team
            ranges = np.empty(self._laser_shape)
            self.laser_corruptor.readings_into(team.cast_raw(self._model, data, key), team.offsets, 1,
                                               self._laser_noise.next().reshape(-1), ranges.reshape(-1))
            if self._all_laser_rows:
                self._messages[:, 3:3 + ranges.shape[1]] = ranges
            else:
                self._messages[self._laser_rows, 3:3 + ranges.shape[1]] = ranges
            for readings, row in zip(self._laser_readings, ranges):
                readings.laser = row
        if sonar and self._sonar_team is not None:
            team = self._sonar_team
            # Each transducer reads the nearest return within its cone.
            ranges = np.empty(len(self._sonar_message_index))
            self.sonar_corruptor.readings_into(team.cast_raw(self._model, data, key), team.offsets,
                                               self.config.sensing.sonar_rays, self._sonar_noise.next(), ranges)
            self._messages.reshape(-1)[self._sonar_message_index] = ranges
            for readings, sl in zip(self._sonar_readings, self._sonar_slices):
                readings.sonar = ranges[sl]

    def invalidate(self) -> None:
        """The poses changed outside a physics step (a layout placed by hand): recopy them at the next scan."""
        if self.ray_scene is not None:
            self.ray_scene.invalidate()

    # --- analysis ------------------------------------------------------------------------------------------

    def pose_errors(self, true_poses: np.ndarray) -> np.ndarray:
        """Dead-reckoning errors (n_robots, 3) against ``true_poses`` (n_robots, 3): x, y [m], heading [rad]."""
        err = self._estimates - true_poses
        err[:, 2] = wrap_angle(err[:, 2])
        return err

    def slip_ratios(self, physics) -> list[np.ndarray]:
        """The wheels' slip ratios now, one array (n_wheels,) per robot."""
        return [g.slip(physics.data.ptr) for g in self.gauges]

    def slip_summary(self) -> list[dict[str, np.ndarray]]:
        """Per robot, the mean slip ratio and the mean |slip| per wheel over this episode's control steps
        in which the wheel moved (rim or ground speed above ``slip.MOVING_SPEED``)."""
        out = []
        stats = (x.copy() for x in self._slip_stats)
        for s, a, n in zip(*(np.split(x, self.team_slip.splits) for x in stats)):
            k = np.maximum(n, 1.0)
            out.append({"mean": s / k, "mean_abs": a / k, "steps": n.copy()})
        return out

    def odometry_distance(self) -> np.ndarray:
        """Path length each robot has driven according to its own encoders this episode (n_robots,) [m]."""
        return np.array([o.distance for o in self.odometry])


@njit(cache=True)
def sense_team(qpos, qvel, xmat, sensordata, normals, proprioception, slip, slip_stats, wheel_sides, odometry,
               geometry, compass_gain, dead_reckon, integrate, out):
    """One control step's readings of the team into ``out`` (compiled): the corrupted encoders, compasses and
    IMUs (``proprioception.corrupt_into``), the wheels' slip ratios (``slip.slip_into``) and the robots' pose
    estimates, each robot's dead reckoning advanced (``odometry.dead_reckoning_step``) from its mean left and
    right encoder angle and its compass, unless ``dead_reckon`` is False or ``integrate`` is False (at a reset).

    ``out`` holds encoders (w), compass (n), IMU (6 n), wheel slip (w), pose estimates (3 n)."""
    n = odometry.shape[0]
    robot, side, weight = wheel_sides
    w = robot.shape[0]
    corrupt_into(qpos, sensordata, normals, *proprioception, out)
    slip0 = w + 7 * n
    slip_into(qvel, xmat, *slip, out[slip0:slip0 + w], slip_stats[0], slip_stats[1], slip_stats[2], integrate)
    pose0 = slip0 + w
    for i in range(n):
        if dead_reckon and integrate:
            left = 0.0
            right = 0.0
            for k in range(w):
                if robot[k] == i:
                    if side[k] == 0:
                        left += weight[k] * out[k]
                    else:
                        right += weight[k] * out[k]
            dead_reckoning_step(odometry[i], left, right, out[w + i], True, geometry[i, 0], geometry[i, 1],
                                compass_gain)
        for c in range(3):
            out[pose0 + 3 * i + c] = odometry[i, c]
