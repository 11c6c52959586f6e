"""The composer task: three Pioneers, the blob-marked box and random obstacles in the walled arena.

Multi-agent conventions follow dm_control's soccer task: ``action_spec()`` is a list with one
``BoundedArray`` per robot, the observables (and so the observation) are a list with one dict per robot,
and the reward is a list with one scalar per robot.

=====================  =========================================================================================
Action (per robot)     (2,) wheel velocity commands [rad/s]: 3-DX (left, right); 3-AT (left pair, right pair),
                       clipped to ±top speed / wheel radius. Held for one control step (100 ms by default).
                       Anything but one finite (2,) command per robot raises ``actions.ActionError`` before
                       the physics advances.
Observation            per robot, see ``entities.RobotObservables``; the ground-truth ``privileged_*``
                       observables are off unless ``config.privileged_observations``. dm_control's
                       observable options are honoured where they can be and rejected otherwise
                       (``entities.observables``); the laser's and sonar's update intervals are their
                       scan periods.
Reward (per robot)     the team's progress: decrease of the box-centre distance to the goal this step [m].
Discount               1; 0 on the step the box reaches the goal.
Start state            the next layout of ``tasks.layout`` (box pose, goal, obstacles; the planar world's
                       sampler and, for one seed, its sequence), robots facing distinct random pushing
                       locations; random wheel and box friction, box mass and motor strength
                       (``config.Randomization``); each robot's dead reckoning starts from its surveyed pose
                       (the true pose plus the noise preset's initial error).
Episode end            the box centre within ``goal_radius`` of the goal, or the time limit.
=====================  =========================================================================================

Lifecycle (each hook delegates): ``initialize_episode`` checks the observables' options
(``entities.observables.check_options``), spawns the episode's random streams (``streams``), and has the
``initializer.EpisodeInitializer`` draw and write the physics parameters and the layout into the compiled
model (no recompilation); the sensor suite (``sensors.suite.SensorSuite``) then restarts. ``before_step``
checks and writes the wheel commands (``actions.WheelCommands``); ``after_step`` runs the sensor suite
(scans at their rates, proprioception, slip, dead reckoning, messages) and measures the reward. Nothing runs
per physics substep.

The scene (``scene.build_scene``) sets the cameras' clip planes deliberately: the onboard cameras render from
1 cm, and the overhead and tracking cameras see the whole arena.
"""

from __future__ import annotations

import math

import numpy as np
from dm_control import composer
from dm_env import specs

from tasks.layout import LayoutStream, sample_layout
from tasks.mujoco import entities
from tasks.mujoco.actions import WheelCommands
from tasks.mujoco.config import MujocoTaskConfig
from tasks.mujoco.entities.observables import PRIVILEGED, check_options
from tasks.mujoco.initializer import EpisodeInitializer
from tasks.mujoco.scene import build_scene
from tasks.mujoco.sensors.suite import MESSAGE_SONAR, SensorSuite
from tasks.mujoco.streams import episode_streams

__all__ = ["BoxPushing"]


class BoxPushing(composer.Task):
    """Multirobot box pushing at wheel level (see the module docstring for the specification).

    Args:
        config: The world's configuration (defaults: ``MujocoTaskConfig()``).
        model_paths: Optional MJCF file per model name ("arena", "box", "bin", "crate", "pioneer3dx",
            "pioneer3at") replacing the files in ``models/``.
        layout_seed: The run seed of the episodes' layouts: episode j starts from layout j of
            ``tasks.layout.LayoutStream(config.definition, layout_seed)``, as the planar world's round j does.
            None: each episode's layout is drawn from the episode's own ``layout`` stream.
    """

    def __init__(self, config: MujocoTaskConfig | None = None, model_paths: dict[str, str] | None = None,
                 layout_seed: int | None = None):
        self.config = cfg = config or MujocoTaskConfig()
        #: The episodes' layouts (None: drawn from each episode's ``layout`` stream).
        self.layouts = None if layout_seed is None else LayoutStream(cfg.definition, layout_seed)
        paths = dict(model_paths or {})
        scene = build_scene(cfg, paths, MESSAGE_SONAR)
        self._arena, self.box, self.robots, self.obstacles, self._obstacle_frames = scene
        self.set_timesteps(control_timestep=cfg.control_timestep, physics_timestep=cfg.physics_timestep)
        for robot in self.robots:
            robot.observables.enable_all()
            robot.observables.onboard_camera.enabled = False
            for name in PRIVILEGED:
                getattr(robot.observables, name).enabled = cfg.privileged_observations
            robot.observables.laser.update_interval = cfg.sensing_steps
            robot.observables.sonar.update_interval = cfg.sonar_steps
        self._initializer = EpisodeInitializer(self)
        #: The team's sensors (proprioception, slip, dead reckoning, laser, sonar, messages).
        self.sensors = SensorSuite(self.robots, cfg, paths, entities.RAY_GROUP)
        self._commands: WheelCommands | None = None
        self._ids: dict = {}
        self._box_body = -1  # set once the model is compiled
        self._front_extent: list[float] = []
        #: Per-episode draws, for analysis: wheel_friction, box_friction, box_mass, motor_strength (list),
        #: obstacles (list of (kind, x, y, radius)), goal (x, y), pushing_locations (one per robot).
        self.episode_parameters: dict = {}
        #: The episode's random streams (``streams.episode_streams``).
        self.streams: dict = {}
        self._goal = np.zeros(2)
        self._goal_point = (0.0, 0.0)
        self._box_distance = 0.0
        self._at_goal = False
        self._reward = 0.0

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
        box_body = int(physics.bind(self.box.body).element_id)
        self._box_body = box_body
        self._ids = {
            "box_body": box_body,
            "box_geom": int(physics.bind(self.box.geom).element_id),
            "goal_mocap": int(m.body_mocapid[m.body(self._arena.goal.full_identifier).id]),
            "wheel_geoms": np.concatenate([rb.wheel_geom_ids for rb in self.robots]),
            "obstacle_frame_bodies": np.array([int(physics.bind(f).element_id) for f in self._obstacle_frames]),
        }
        self._initializer.bind(physics, self._ids)
        self.sensors.bind(physics)
        self._commands = WheelCommands(self.robots, m.nu)
        self._front_extent = [self._front(rb) for rb in self.robots]

    @staticmethod
    def _front(robot: entities.Robot) -> float:
        bumper = robot.mjcf_model.find("geom", "bumper")
        return float(bumper.pos[0] + bumper.size[0])

    # --- episode -------------------------------------------------------------------------------------------

    def initialize_episode(self, physics, random_state):
        super().initialize_episode(physics, random_state)
        n = self.physics_steps_per_control_step
        for robot in self.robots:
            for name, obs in robot.observables.as_dict(fully_qualified=False).items():
                if obs.enabled:
                    check_options(robot.name, name, obs, n)
        self.streams = episode_streams(random_state)
        self.episode_parameters = self._initializer.randomize_physics(physics, self.streams["physics"])
        d = self.config.definition
        layout = self.layouts.next() if self.layouts is not None else sample_layout(d, self.streams["layout"])
        self.episode_parameters.update(self._initializer.apply_layout(physics, layout, self.streams["robots"]))
        physics.data.ptr.ctrl[:] = 0.0
        physics.forward()
        self.sensors.reset(physics, self.streams, n)
        self._restart_goal_distance(physics)
        self._reward = 0.0

    def place(self, physics, box=None, robots=None, obstacles=None, goal=None) -> None:
        """Set a layout by hand (for scripted experiments and tests), then restart the dead reckoning (from
        the surveyed poses), the slip statistics and the messages from it.

        The lasers and sonars are not cast here: the observed scans show the scene before ``place`` until the
        next scan of each (within one scan period, two control steps by default), which casts the placed
        scene. Step the environment for one scan period before using them.

        Args:
            box: (x, y, yaw) of the box, or None to keep it.
            robots: One (x, y, yaw) or None per robot, or None to keep them all.
            obstacles: Sequence of (kind, x, y) or (kind, x, y, yaw) with kind "bin" or "crate" (every other
                obstacle is parked), or None to keep them.
            goal: (x, y) of the goal, or None to keep it.
        """
        self._initializer.place(physics, box=box, robots=robots, obstacles=obstacles, goal=goal)
        physics.forward()
        self.sensors.invalidate()
        self.sensors.restart_estimates(physics)
        self._restart_goal_distance(physics)

    def set_goal(self, goal) -> None:
        """Make (x, y) [m] this episode's goal (the robots know it; ``place`` also moves the marker)."""
        self._goal = np.array(goal, dtype=float)
        self._goal_point = (float(self._goal[0]), float(self._goal[1]))
        for rb in self.robots:
            rb.readings.goal_position = self._goal.copy()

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

    # --- stepping ------------------------------------------------------------------------------------------

    def before_step(self, physics, action, random_state):
        del random_state
        self._commands.write(physics, action)

    def after_step(self, physics, random_state):
        del random_state
        self.sensors.step(physics)
        distance = self._distance_to_goal(physics)
        self._at_goal = distance <= self.config.definition.goal_radius
        self._reward = self._box_distance - distance
        self._box_distance = distance

    def _restart_goal_distance(self, physics) -> None:
        self._box_distance = self._distance_to_goal(physics)
        self._at_goal = self._box_distance <= self.config.definition.goal_radius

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

    # --- analysis (ground truth) ---------------------------------------------------------------------------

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
        return self.sensors.pose_errors(self.true_poses(physics))

    def slip_ratios(self, physics) -> list[np.ndarray]:
        """The wheels' true slip ratios now, one array (n_wheels,) per robot."""
        return self.sensors.slip_ratios(physics)

    def slip_summary(self) -> list[dict[str, np.ndarray]]:
        """Per robot, the mean slip ratio and the mean |slip| per wheel over this episode's moving steps."""
        return self.sensors.slip_summary()

    @property
    def odometry_constants(self) -> list[tuple[float, float]]:
        """Per robot, the (wheel radius [m], track width [m]) its dead reckoning uses (``sensors.suite``)."""
        return self.sensors.odometry_constants

    def odometry_distance(self) -> np.ndarray:
        """Path length each robot has driven according to its own encoders this episode (n_robots,) [m]."""
        return self.sensors.odometry_distance()
