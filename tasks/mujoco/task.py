"""The composer task: three Pioneers, the blob-marked box and random obstacles in the walled arena.

Multi-agent conventions follow dm_control's soccer task: ``action_spec()`` is a list with one
``BoundedArray`` per robot, the observables (and so the observation) are a list with one dict per robot,
and the reward is a list with one scalar per robot.

=====================  =========================================================================================
Action (per robot)     (2,) wheel velocity commands [rad/s]: 3-DX (left, right); 3-AT (left pair, right pair),
                       within ±top speed / wheel radius. Held for one control step (100 ms by default).
Observation            per robot, see ``entities.RobotObservables``.
Reward (per robot)     the team's progress: decrease of the box-centre distance to the goal this step [m].
Discount               1; 0 on the step the box reaches the goal.
Start state            random box pose and goal (at least ``min_start_goal_distance`` apart), robots facing
                       distinct random pushing locations, random obstacles; random wheel and box friction,
                       box mass and motor strength (``config.Randomization``).
Episode end            the box centre within ``goal_radius`` of the goal, or the time limit.
=====================  =========================================================================================

Lifecycle: ``initialize_episode`` draws everything with the environment's ``random_state`` through
``dm_control.composer.variation`` distributions and writes it into the compiled model (no recompilation).
``before_step`` writes the wheel commands; ``after_step`` samples the proprioceptive sensors of all robots
(``proprioception``; one reading that the observation, the dead reckoning and the messages all use), updates
each robot's dead reckoning, measures the wheel slip and exchanges the robots' messages; at the sensing rates
it first casts the lasers and sonars of the whole team in a ray scene of their own (``ranging.RayScene``) and
corrupts them together (``noise.RangeCorruptor``). The observables read the robots' readings. Nothing runs per
physics substep.

The per-reading sensor noise is drawn from ``numpy.random.Generator`` streams (proprioception, lasers, sonars)
seeded from the environment's random state at each episode start, so the environment's seed still determines
everything. The per-step work is written for a small team, where the fixed cost of each numpy call (a few
microseconds on arrays of a few numbers, more right after the physics step, when the caches hold MuJoCo's
data) outweighs the arithmetic: the proprioception, slip and dead reckoning of the team run in one compiled
call (``sense_team``, numba), the scans of all robots are cast and corrupted together, and the remaining
numpy calls are few and batched (``analysis.benchmarks.mujoco_task`` measures the cost).
"""

from __future__ import annotations

import math

import numpy as np
from dm_control import composer
from dm_control.composer.variation import distributions
from dm_env import specs
from numba import njit

from sqkf.errors import ConfigError
from tasks.mujoco import calibration, entities, ranging
from tasks.mujoco.comms import CommunicationChannel
from tasks.mujoco.config import MujocoTaskConfig
from tasks.mujoco.noise import PredrawnNoise, RangeCorruptor
from tasks.mujoco.odometry import STATE_SIZE, DeadReckoning, dead_reckoning_step, wrap_angle
from tasks.mujoco.proprioception import Proprioception, corrupt_into
from tasks.mujoco.slip import TeamSlipGauge, WheelSlipGauge, slip_into

__all__ = ["BoxPushing"]

#: Where unused obstacles wait: outside the walls, out of every sensor's reach [m].
_PARK = np.array([40.0, 40.0, 0.0])
_MESSAGE_SONAR = 16  # the 3-AT's ring; the 3-DX's 8 are padded with max range


def _yaw_quat(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


class BoxPushing(composer.Task):
    """Multirobot box pushing at wheel level (see the module docstring for the specification)."""

    def __init__(self, config: MujocoTaskConfig | None = None, model_paths: dict[str, str] | None = None):
        """Args:
        config: The world's configuration (defaults: ``MujocoTaskConfig()``).
        model_paths: Optional MJCF file per model name ("arena", "box", "bin", "crate", "pioneer3dx",
            "pioneer3at") replacing the files in ``models/``.
        """
        self.config = config or MujocoTaskConfig()
        paths = dict(model_paths or {})
        cfg = self.config
        d = cfg.definition
        self._arena = entities.Arena(xml_path=paths.get("arena"))
        self.box = entities.Box(xml_path=paths.get("box"))
        self._arena.add_free_entity(self.box)
        # The arena's tracking camera follows the whole scene's centre of mass, which the parked obstacles pull
        # away; in the task it follows the box instead.
        tracking = self._arena.mjcf_model.find("camera", "tracking")
        if tracking is not None:
            tracking.mode = "targetbody"
            tracking.target = self.box.mjcf_model.find("body", "box")
        n = len(d.robot_kinds)
        self.robots: list[entities.Robot] = []
        for kind, name in zip(d.robot_kinds, d.robot_names):
            cls = entities.ROBOT_CLASSES[kind]
            robot = cls(name=name, noise=cfg.noise, sensing=cfg.sensing, n_peers=n - 1,
                        message_sonar=_MESSAGE_SONAR, xml_path=paths.get(cls.MODEL))
            self._arena.add_free_entity(robot)
            self.robots.append(robot)
        self.obstacles: list[entities.Obstacle] = []
        self._obstacle_frames = []
        for kind in entities.Obstacle.KINDS:
            for k in range(cfg.n_obstacle_slots):
                obstacle = entities.Obstacle(kind=kind, name=f"{kind}_{k}", xml_path=paths.get(kind))
                frame = self._arena.attach(obstacle)
                frame.pos = _PARK + np.array([3.0 * len(self.obstacles), 0.0, 0.0])
                self.obstacles.append(obstacle)
                self._obstacle_frames.append(frame)
        self.set_timesteps(control_timestep=cfg.control_timestep, physics_timestep=cfg.physics_timestep)

        for robot in self.robots:
            robot.observables.enable_all()
            robot.observables.onboard_camera.enabled = False
            robot.observables.laser.update_interval = cfg.sensing_steps
            robot.observables.sonar.update_interval = cfg.sonar_steps

        # Variation distributions, each called with the environment's random state.
        r = cfg.randomization
        half = d.arena_size / 2
        robot_margin = 0.6  # room for a robot (about 0.5 m long) behind every pushing location [m]
        box_reach = half - d.box_radius - d.wall_clearance - robot_margin
        goal_reach = half - d.goal_radius - d.wall_clearance
        self._box_xy = distributions.Uniform(-box_reach, box_reach)
        self._yaw = distributions.Uniform(-math.pi, math.pi)
        self._goal_xy = distributions.Uniform(-goal_reach, goal_reach)
        self._obstacle_xy = distributions.Uniform(-(half - d.wall_clearance), half - d.wall_clearance)
        lo, hi = d.obstacle_count_range
        self._obstacle_count = distributions.UniformInteger(lo, min(hi, len(self.obstacles)) + 1)
        self._obstacle_kind = distributions.UniformChoice(entities.Obstacle.KINDS)
        self._unit = distributions.Uniform(0.0, 1.0)
        self._wheel_friction = distributions.Uniform(*r.wheel_friction)
        self._box_friction = distributions.Uniform(*r.box_friction)
        self._box_mass = distributions.Uniform(*r.box_mass)
        self._motor_strength = distributions.Uniform(*r.motor_strength)

        self.channel = CommunicationChannel(n, 3 + cfg.sensing.laser_beams + _MESSAGE_SONAR, cfg.comms)
        # Message layout: pose estimate (3), laser (n_beams), sonar padded with max range (16).
        self._messages = np.full((n, self.channel.message_size), cfg.sensing.sonar_max_range)
        #: Odometry constants per robot: measured (``calibration.calibrate``) or the nominal geometry.
        self.odometry_constants = []
        for rb in self.robots:
            if cfg.calibrate_odometry:
                cal = calibration.calibrate(type(rb), cfg.physics_timestep, paths.get(rb.MODEL))
                self.odometry_constants.append((cal.wheel_radius, cal.track_width))
            else:
                self.odometry_constants.append((rb.wheel_radius, rb.track_width))
        #: The team's dead-reckoning states (``odometry.STATE_SIZE`` per robot), advanced by ``sense_team``.
        self._odometry_states = np.zeros((n, STATE_SIZE))
        self._odometry_geometry = np.array(self.odometry_constants, dtype=float)  # (wheel radius, track width)
        self.odometry = [DeadReckoning(r, b, cfg.compass_gain, state=self._odometry_states[i])
                         for i, (r, b) in enumerate(self.odometry_constants)]
        self.gauges: list[WheelSlipGauge] = []
        # Set in after_compile, once the model is compiled.
        self.team_slip: TeamSlipGauge | None = None
        self.proprioception: Proprioception | None = None
        self._box_body = self._box_geom = self._goal_body = self._goal_mocap = -1
        self.ray_scene: ranging.RayScene | None = None
        self._obstacle_bodies = self._obstacle_frame_bodies = np.zeros(0, dtype=int)
        self._wheel_geoms = np.zeros(0, dtype=int)
        self._front_extent: list[float] = []
        #: Per-episode draws, for analysis: wheel_friction, box_friction, box_mass, motor_strength (list),
        #: obstacles (list of (kind, x, y, radius)), goal (x, y), pushing_locations (one per robot).
        self.episode_parameters: dict = {}
        n_wheels = sum(len(rb.WHEELS) for rb in self.robots)
        #: Per wheel of the team (in robot order): the sums of the slip ratio and of its magnitude over the
        #: control steps in which the wheel moved, and the count of those steps.
        self._slip_stats = np.zeros((3, n_wheels))
        noise, sensing = cfg.noise, cfg.sensing
        #: The range noise of every robot's laser and sonar (one setting for the team, applied to all
        #: robots' scans at once).
        self.laser_corruptor = RangeCorruptor(sensing.laser_max_range, noise.laser_noise_std, noise.laser_dropout)
        self.sonar_corruptor = RangeCorruptor(sensing.sonar_max_range, noise.sonar_noise_std, noise.sonar_dropout,
                                              noise.sonar_resolution)
        self._laser_every = int(round(cfg.sensing_period / cfg.control_timestep))  # control steps per scan
        self._sonar_every = int(round(cfg.sonar_period / cfg.control_timestep))
        self._control_step = 0  # control steps this episode
        # Set once the model is compiled and at each episode (robots with their laser / sonar enabled).
        self._laser_team: ranging.TeamRayCaster | None = None
        self._sonar_team: ranging.TeamRayCaster | None = None
        self._scanning: tuple = ()
        self._model = None
        self._goal = np.zeros(2)
        self._goal_point = (0.0, 0.0)
        self._box_distance = 0.0
        self._at_goal = False
        self._reward = 0.0
        self._nominal: dict[str, np.ndarray] = {}
        self._estimates = np.zeros((n, 3))  # the latest pose estimates
        #: Sources of the per-reading sensor noise, one stream each for the proprioceptive sensors (encoders,
        #: compass, IMU), the lasers and the sonars, seeded from the environment's random state at each
        #: episode start: turning a sensor off leaves the other sensors' noise as it was.
        self.noise_streams: dict[str, np.random.Generator] = {}

    # --- composer plumbing ---------------------------------------------------------------------------------

    @property
    def root_entity(self):
        return self._arena

    @property
    def arena(self) -> entities.Arena:
        return self._arena

    @property
    def observables(self):
        """One dict of observables per robot (dm_control's multi-agent convention)."""
        return [robot.observables.as_dict(fully_qualified=False) for robot in self.robots]

    def action_spec(self, physics):
        """One (2,) wheel-velocity spec per robot [rad/s]."""
        del physics
        return [robot.action_spec for robot in self.robots]

    def get_reward_spec(self):
        return [specs.Array(shape=(), dtype=np.float64, name=f"{rb.name}/reward") for rb in self.robots]

    def get_discount_spec(self):
        return specs.BoundedArray(shape=(), dtype=np.float64, minimum=0.0, maximum=1.0, name="discount")

    def after_compile(self, physics, random_state):
        super().after_compile(physics, random_state)
        m = physics.model.ptr
        for robot in self.robots:
            robot.bind_physics(physics)
        #: The ray-visible geoms in a model of their own, for fast laser and sonar casts (None: cast in the
        #: compiled model, where some visible geom is not a primitive).
        self.ray_scene = ranging.RayScene.build(m, [entities.RAY_GROUP], [rb.own_geom_ids for rb in self.robots])
        if self.ray_scene is not None:
            for i, robot in enumerate(self.robots):
                robot.use_ray_scene(self.ray_scene, i)
        self._model = m  # the raw model, for the casts (valid until the next recompilation)
        self._scanning = ()  # the team casters are rebuilt at the next episode start
        self._box_body = int(physics.bind(self.box.body).element_id)
        self._box_geom = int(physics.bind(self.box.geom).element_id)
        self._goal_body = int(m.body(self._arena.goal.full_identifier).id)
        self._goal_mocap = int(m.body_mocapid[self._goal_body])
        self._obstacle_bodies = np.array(
            [int(m.geom_bodyid[physics.bind(o.geom).element_id]) for o in self.obstacles], dtype=int)
        self._obstacle_frame_bodies = np.array(
            [int(physics.bind(f).element_id) for f in self._obstacle_frames], dtype=int)
        self._wheel_geoms = np.concatenate([rb.wheel_geom_ids for rb in self.robots])
        self.gauges = [
            WheelSlipGauge(rb.free_qvel_adr, rb.root_body_id, rb.wheel_qvel_adr, rb.wheel_offsets,
                           rb.wheel_signs, rb.wheel_radii)
            for rb in self.robots
        ]
        self.team_slip = TeamSlipGauge(self.gauges)
        self.proprioception = Proprioception(self.robots, self.config.noise)
        self._nominal = {
            "box_mass": float(m.body_mass[self._box_body]),
            "box_inertia": m.body_inertia[self._box_body].copy(),
            "gain": [m.actuator_gainprm[rb.actuator_ids, 0].copy() for rb in self.robots],
            "bias": [m.actuator_biasprm[rb.actuator_ids, 2].copy() for rb in self.robots],
            "forcerange": [m.actuator_forcerange[rb.actuator_ids].copy() for rb in self.robots],
        }
        self._front_extent = [self._front(rb) for rb in self.robots]
        # All robots' wheel actuators and, per actuator, the index of its command in the joined actions.
        self._action_ctrl_ids = np.concatenate([rb.actuator_ids for rb in self.robots])
        self._action_ctrl_map = np.concatenate([rb._ctrl_map + 2 * i for i, rb in enumerate(self.robots)])
        self._all_actuators = np.array_equal(self._action_ctrl_ids, np.arange(m.nu))  # ctrl in robot order
        self._readings = [rb.readings for rb in self.robots]
        # Layout of a control step's readings in one array (``_sense``): encoders, compass, IMU (gyro and
        # accelerometer per robot), wheel slip, pose estimates; per robot, the slices of its readings.
        n, w = len(self.robots), sum(len(rb.WHEELS) for rb in self.robots)
        compass0, imu0 = w, w + n
        slip0 = imu0 + 6 * n
        pose0 = slip0 + w
        self._pose_block = slice(pose0, pose0 + 3 * n)
        self._n_values = pose0 + 3 * n
        # Per wheel of the team: its robot, its side (0 left, 1 right) and its weight in that side's mean angle.
        sides = []
        for i, rb in enumerate(self.robots):
            weights = rb.side_weights
            for k in range(len(rb.WHEELS)):
                side = 0 if weights[0, k] > 0 else 1
                sides.append((i, side, weights[side, k]))
        robot, side, weight = zip(*sides)
        self._wheel_sides = (np.array(robot, dtype=np.int64), np.array(side, dtype=np.int64), np.array(weight))
        self._layout = []
        for i, sl in enumerate(self.team_slip.slices):
            self._layout.append((
                sl, slice(compass0 + i, compass0 + i + 1), slice(imu0 + 6 * i, imu0 + 6 * i + 3),
                slice(imu0 + 6 * i + 3, imu0 + 6 * i + 6), slice(slip0 + sl.start, slip0 + sl.stop),
                slice(pose0 + 3 * i, pose0 + 3 * i + 3)))

    @staticmethod
    def _front(robot: entities.Robot) -> float:
        bumper = robot.mjcf_model.find("geom", "bumper")
        return float(bumper.pos[0] + bumper.size[0])

    # --- episode initialization ----------------------------------------------------------------------------

    def initialize_episode(self, physics, random_state):
        super().initialize_episode(physics, random_state)
        m, data = physics.model.ptr, physics.data.ptr
        d = self.config.definition
        params: dict = {}

        # Physics parameters (written into the compiled model).
        mu = float(self._wheel_friction(random_state=random_state))
        m.geom_friction[self._wheel_geoms, 0] = mu
        box_mu = float(self._box_friction(random_state=random_state))
        m.geom_friction[self._box_geom, 0] = box_mu
        mass = float(self._box_mass(random_state=random_state))
        m.body_mass[self._box_body] = mass
        m.body_inertia[self._box_body] = self._nominal["box_inertia"] * (mass / self._nominal["box_mass"])
        strengths = []
        for i, rb in enumerate(self.robots):
            s = float(self._motor_strength(random_state=random_state))
            m.actuator_gainprm[rb.actuator_ids, 0] = self._nominal["gain"][i] * s
            m.actuator_biasprm[rb.actuator_ids, 2] = self._nominal["bias"][i] * s
            m.actuator_forcerange[rb.actuator_ids] = self._nominal["forcerange"][i] * s
            strengths.append(s)
        params.update(wheel_friction=mu, box_friction=box_mu, box_mass=mass, motor_strength=strengths)

        # Box and goal.
        box_xy = np.array([self._box_xy(random_state=random_state) for _ in range(2)])
        box_yaw = float(self._yaw(random_state=random_state))
        goal = box_xy
        for _ in range(200):
            goal = np.array([self._goal_xy(random_state=random_state) for _ in range(2)])
            if np.linalg.norm(goal - box_xy) >= d.min_start_goal_distance:
                break
        self.box.set_pose(physics, position=[box_xy[0], box_xy[1], 0.0], quaternion=_yaw_quat(box_yaw))
        self.box.set_velocity(physics, velocity=np.zeros(3), angular_velocity=np.zeros(3))
        data.mocap_pos[self._goal_mocap] = [goal[0], goal[1], 0.0]
        self._goal = goal
        self._goal_point = (float(goal[0]), float(goal[1]))

        # Robots facing distinct random pushing locations.
        locations = random_state.choice(len(d.pushing_locations), size=len(self.robots), replace=False)
        robot_xy = []
        for i, (rb, loc) in enumerate(zip(self.robots, locations)):
            x, y, yaw = self.pushing_pose((box_xy[0], box_xy[1], box_yaw), i, int(loc))
            xy = np.array([x, y])
            rb.set_pose(physics, position=[x, y, 0.0], quaternion=_yaw_quat(yaw))
            rb.set_velocity(physics, velocity=np.zeros(3), angular_velocity=np.zeros(3))
            data.qpos[rb.wheel_qpos_adr] = 0.0
            data.qvel[rb.wheel_qvel_adr] = 0.0
            robot_xy.append(xy)
        params["pushing_locations"] = [int(x) for x in locations]

        # Obstacles: a random number of the pre-built slots, the rest parked.
        placed = self._place_obstacles(physics, random_state, box_xy, goal, robot_xy)
        params["obstacles"] = placed
        params["goal"] = (float(goal[0]), float(goal[1]))
        self.episode_parameters = params

        data.ctrl[:] = 0.0
        physics.forward()
        for rb in self.robots:
            rb.readings.goal_position = goal.copy()
        self.proprioception.reset(random_state)
        # The per-reading sensor noise comes from generators seeded here from the environment's random state
        # (the only randomness source): numpy's Generator draws normals several times faster than the legacy
        # RandomState, and a scan draws hundreds of them.
        seeds = np.random.SeedSequence(random_state.randint(2**32, size=4).tolist()).spawn(3)
        self.noise_streams = {name: np.random.Generator(np.random.PCG64(seed))
                              for name, seed in zip(("proprioception", "laser", "sonar"), seeds)}
        self.channel.reset()
        self._control_step = 0
        self._configure_scans()
        # The scans' noise, drawn ahead a block of scans at a time.
        self._laser_noise = PredrawnNoise(self.laser_corruptor, self.noise_streams["laser"], self._laser_shape)
        self._sonar_noise = PredrawnNoise(self.sonar_corruptor, self.noise_streams["sonar"],
                                          (len(self._sonar_message_index),))
        self._scan(data, laser=True, sonar=True)
        self._restart_estimates(physics)
        self._sense(physics, random_state, integrate=False)
        self._reward = 0.0
        if self.ray_scene is not None:
            self.ray_scene.invalidate()  # a new episode may start at the time the last one started

    def _place_obstacles(self, physics, random_state, box_xy, goal, robot_xy) -> list:
        m = physics.model.ptr
        d = self.config.definition
        count = int(self._obstacle_count(random_state=random_state))
        free = {kind: [i for i, o in enumerate(self.obstacles) if o.kind == kind] for kind in entities.Obstacle.KINDS}
        for k, frame_body in enumerate(self._obstacle_frame_bodies):
            m.body_pos[frame_body] = _PARK + np.array([3.0 * k, 0.0, 0.0])
        placed: list[tuple[str, float, float, float]] = []
        half = d.arena_size / 2 - d.wall_clearance
        for j in range(count):
            kind = str(self._obstacle_kind(random_state=random_state))
            if not free[kind]:
                kind = next(k for k, v in free.items() if v)
            slot = free[kind][0]
            radius = self.obstacles[slot].footprint_radius
            near_path = j == 0 and float(self._unit(random_state=random_state)) < d.path_obstacle_probability
            for _ in range(200):
                if near_path:
                    t = 0.35 + 0.4 * float(self._unit(random_state=random_state))
                    lateral = 0.5 * (2.0 * float(self._unit(random_state=random_state)) - 1.0)
                    direction = (goal - box_xy) / max(np.linalg.norm(goal - box_xy), 1e-9)
                    xy = box_xy + t * (goal - box_xy) + lateral * np.array([-direction[1], direction[0]])
                else:
                    xy = np.array([self._obstacle_xy(random_state=random_state) for _ in range(2)])
                if self._obstacle_fits(xy, radius, box_xy, goal, robot_xy, placed, half):
                    break
                near_path = False
            else:
                continue
            yaw = float(self._yaw(random_state=random_state))
            frame_body = self._obstacle_frame_bodies[slot]
            m.body_pos[frame_body] = [xy[0], xy[1], 0.0]
            m.body_quat[frame_body] = _yaw_quat(yaw)
            free[kind].remove(slot)
            placed.append((kind, float(xy[0]), float(xy[1]), radius))
        return placed

    def _obstacle_fits(self, xy, radius, box_xy, goal, robot_xy, placed, half) -> bool:
        d = self.config.definition
        if np.any(np.abs(xy) > half - radius):
            return False
        if np.linalg.norm(xy - box_xy) < d.box_radius + radius + 0.7:  # keeps the robots' start room
            return False
        if np.linalg.norm(xy - goal) < d.goal_radius + radius + d.box_radius:
            return False
        if any(np.linalg.norm(xy - r) < radius + 0.45 for r in robot_xy):
            return False
        return all(math.hypot(xy[0] - x, xy[1] - y) >= radius + r + d.wall_clearance for _, x, y, r in placed)

    def pushing_pose(self, box_pose, robot: int, location: int) -> tuple[float, float, float]:
        """The pose (x [m], y [m], yaw [rad]) at which robot ``robot`` stands to push at pushing location
        ``location`` of a box at ``box_pose`` (x, y, yaw): facing the face's inward normal, its bumper
        ``config.robot_standoff`` from the contact point."""
        bx, by, byaw = (float(v) for v in box_pose)
        p = self.config.definition.pushing_locations[int(location)]
        c, s = math.cos(byaw), math.sin(byaw)
        nx, ny = c * p.normal[0] - s * p.normal[1], s * p.normal[0] + c * p.normal[1]  # world frame
        back = self._front_extent[robot] + self.config.robot_standoff
        x = bx + c * p.contact[0] - s * p.contact[1] - nx * back
        y = by + s * p.contact[0] + c * p.contact[1] - ny * back
        return x, y, math.atan2(ny, nx)

    def place(self, physics, box=None, robots=None, obstacles=None, goal=None) -> None:
        """Set a layout by hand (for scripted experiments and tests), then restart the dead reckoning,
        the slip statistics and the messages from it.

        Args:
            box: (x, y, yaw) of the box, or None to keep it.
            robots: One (x, y, yaw) or None per robot, or None to keep them all.
            obstacles: Sequence of (kind, x, y) or (kind, x, y, yaw) with kind "bin" or "crate" (every other
                obstacle is parked), or None to keep them.
            goal: (x, y) of the goal, or None to keep it.
        """
        m, data = physics.model.ptr, physics.data.ptr
        if box is not None:
            self.box.set_pose(physics, position=[box[0], box[1], 0.0], quaternion=_yaw_quat(box[2]))
            self.box.set_velocity(physics, velocity=np.zeros(3), angular_velocity=np.zeros(3))
        for rb, pose in zip(self.robots, robots or ()):
            if pose is not None:
                rb.set_pose(physics, position=[pose[0], pose[1], 0.0], quaternion=_yaw_quat(pose[2]))
                rb.set_velocity(physics, velocity=np.zeros(3), angular_velocity=np.zeros(3))
                data.qvel[rb.wheel_qvel_adr] = 0.0
        if obstacles is not None:
            for k, frame_body in enumerate(self._obstacle_frame_bodies):
                m.body_pos[frame_body] = _PARK + np.array([3.0 * k, 0.0, 0.0])
            free = {kind: [i for i, o in enumerate(self.obstacles) if o.kind == kind]
                    for kind in entities.Obstacle.KINDS}
            placed = []
            for spec in obstacles:
                kind, x, y = spec[0], float(spec[1]), float(spec[2])
                yaw = float(spec[3]) if len(spec) > 3 else 0.0
                if kind not in free:
                    raise ConfigError(f"unknown obstacle kind {kind!r}; accepted: {', '.join(free)}")
                if not free[kind]:
                    raise ConfigError(f"more {kind} obstacles than the {self.config.n_obstacle_slots} pre-built slots")
                slot = free[kind].pop(0)
                m.body_pos[self._obstacle_frame_bodies[slot]] = [x, y, 0.0]
                m.body_quat[self._obstacle_frame_bodies[slot]] = _yaw_quat(yaw)
                placed.append((kind, x, y, self.obstacles[slot].footprint_radius))
            self.episode_parameters["obstacles"] = placed
        if goal is not None:
            self._goal = np.array(goal, dtype=float)
            self._goal_point = (float(self._goal[0]), float(self._goal[1]))
            data.mocap_pos[self._goal_mocap] = [goal[0], goal[1], 0.0]
            for rb in self.robots:
                rb.readings.goal_position = self._goal.copy()
        physics.forward()
        if self.ray_scene is not None:
            self.ray_scene.invalidate()
        self._restart_estimates(physics)

    def _restart_estimates(self, physics) -> None:
        data = physics.data.ptr
        for i, rb in enumerate(self.robots):
            enc = data.qpos[rb.wheel_qpos_adr]
            left, right = rb.side_weights @ enc
            self.odometry[i].reset(rb.true_pose(physics), left, right)
            rb.readings.pose_estimate = self.odometry[i].pose
        self._estimates = np.array([rb.readings.pose_estimate for rb in self.robots])
        self._slip_stats[:] = 0.0
        self._box_distance = self._distance_to_goal(physics)
        self._at_goal = self._box_distance <= self.config.definition.goal_radius

    # --- stepping ------------------------------------------------------------------------------------------

    def before_step(self, physics, action, random_state):
        del random_state
        if len(action) == len(self.robots) and all(len(a) == 2 for a in action):
            # All robots' commands in one write.
            flat = np.concatenate(action, dtype=float)
            if flat.shape == (2 * len(self.robots),):  # each robot's command has shape (2,)
                if self._all_actuators:
                    np.take(flat, self._action_ctrl_map, out=physics.data.ptr.ctrl)
                else:
                    physics.data.ptr.ctrl[self._action_ctrl_ids] = flat[self._action_ctrl_map]
                return
        for robot, a in zip(self.robots, action):
            robot.apply_action(physics, a)

    def after_step(self, physics, random_state):
        self._control_step += 1
        k = self._control_step
        laser, sonar = k % self._laser_every == 0, k % self._sonar_every == 0
        if laser or sonar:
            self._scan(physics.data.ptr, laser, sonar)
        self._sense(physics, random_state, integrate=True)
        distance = self._distance_to_goal(physics)
        self._at_goal = distance <= self.config.definition.goal_radius
        self._reward = self._box_distance - distance
        self._box_distance = distance

    def _sense(self, physics, random_state, integrate: bool) -> None:
        """One control step's proprioception, slip, dead reckoning and messages of all robots.

        The arithmetic runs in one compiled call (``sense_team``) that writes every reading of the step into
        one new array, of which each robot's readings are views.
        """
        data = physics.data.ptr
        values = np.empty(self._n_values)
        dead_reckon = self.config.localization != "ground_truth"
        sense_team(data.qpos, data.qvel, data.xmat.reshape(-1), data.sensordata,
                   self.proprioception.normals(self.noise_streams["proprioception"]),
                   self.proprioception.kernel_constants(), self.team_slip.kernel_constants(), self._slip_stats,
                   self._wheel_sides, self._odometry_states, self._odometry_geometry, self.config.compass_gain,
                   dead_reckon, integrate, values)
        poses = values[self._pose_block]
        if not dead_reckon:
            poses[:] = self.true_poses(physics).reshape(-1)
        # A copy: the observations are views of ``values``, which belong to the caller.
        self._estimates = poses.reshape(-1, 3).copy()
        self._messages[:, :3] = self._estimates
        inbox, age = self.channel.exchange_all(self._messages, random_state)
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

    # --- laser and sonar -----------------------------------------------------------------------------------

    def _configure_scans(self) -> None:
        """Build the team's ray casters over the robots whose laser / sonar observable is enabled (at each
        episode start; nothing is rebuilt while the set and the casters stay the same)."""
        laser = [rb.laser_caster for rb in self.robots if rb.observables.laser.enabled]
        sonar = [rb.sonar_caster for rb in self.robots if rb.observables.sonar.enabled]
        key = (tuple(map(id, laser)), tuple(map(id, sonar)))
        if key == self._scanning:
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
        # Until a robot scans (or if it never does), its readings and messages hold the max ranges.
        self._messages[:] = self.config.sensing.sonar_max_range
        self._messages[:, 3:3 + nb] = self.config.sensing.laser_max_range
        for rb in self.robots:
            rb.readings.laser = np.full(nb, rb.sensing.laser_max_range)
            rb.readings.sonar = np.full(rb.N_SONAR, rb.sensing.sonar_max_range)

    def _scan(self, data, laser: bool, sonar: bool) -> None:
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

    def _distance_to_goal(self, physics) -> float:
        x, y = physics.data.ptr.xpos[self._box_body, :2].tolist()
        gx, gy = self._goal_point
        return math.hypot(x - gx, y - gy)

    def get_reward(self, physics):
        del physics
        return [np.float64(self._reward) for _ in self.robots]

    def get_discount(self, physics):
        del physics
        return np.float64(0.0 if self._at_goal else 1.0)

    def should_terminate_episode(self, physics):
        """The box centre is within the goal radius (as of the last control step)."""
        del physics
        return self._at_goal

    # --- analysis ------------------------------------------------------------------------------------------

    @property
    def goal(self) -> np.ndarray:
        """The goal point (x, y) of this episode [m]."""
        return self._goal.copy()

    def box_pose(self, physics) -> np.ndarray:
        """Ground-truth box pose (x [m], y [m], yaw [rad])."""
        data = physics.data.ptr
        rot = data.xmat[self._box_body]
        return np.array([*data.xpos[self._box_body, :2], math.atan2(rot[3], rot[0])])

    def true_poses(self, physics) -> np.ndarray:
        """Ground-truth robot poses (n_robots, 3): x [m], y [m], yaw [rad]."""
        return np.array([rb.true_pose(physics) for rb in self.robots])

    def pose_errors(self, physics) -> np.ndarray:
        """Dead-reckoning errors (n_robots, 3): position error x, y [m] and heading error [rad]."""
        err = self._estimates - self.true_poses(physics)
        err[:, 2] = wrap_angle(err[:, 2])
        return err

    def slip_ratios(self, physics) -> list[np.ndarray]:
        """The wheels' slip ratios now, one array (n_wheels,) per robot."""
        return [g.slip(physics.data.ptr) for g in self.gauges]

    def slip_summary(self) -> list[dict[str, np.ndarray]]:
        """Per robot, the mean slip ratio and the mean |slip| per wheel over this episode's control steps
        in which the wheel moved (rim or ground speed above 5 cm/s)."""
        out = []
        splits = self.team_slip.splits
        stats = (x.copy() for x in self._slip_stats)
        for s, a, n in zip(*(np.split(x, splits) for x in stats)):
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
