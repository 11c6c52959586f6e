"""Episode set-up of the MuJoCo world: physics randomization, the layout, and placing things by hand.

Everything is written into the compiled model (no recompilation):

- **Physics** (``randomize_physics``, from the episode's ``physics`` stream): wheel friction, box friction,
  box mass (inertia scaled with it) and each robot's motor strength, drawn from ``config.Randomization``.
  After the masses change, ``mujoco.mj_setConst`` recomputes what the compiler derives from them
  (``body_subtreemass``, ``body_invweight0``, ``dof_invweight0``, ``actuator_acc0``), so a randomized model
  moves exactly as a model compiled with the drawn values would.
- **Layout** (``sample_layout``, from the ``layout`` stream): box pose and goal, then the robots facing
  distinct random pushing locations (from the ``robots`` stream), then a random number of the pre-built
  obstacle slots placed clear of the box, the goal, the robots and each other; the others are parked
  outside the walls (``PARK``).

The draws use ``dm_control.composer.variation`` distributions, each called with the stream it belongs to.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from dm_control.composer.variation import distributions

from sqkf.errors import ConfigError
from tasks.mujoco.entities import Obstacle

__all__ = ["EpisodeInitializer", "PARK", "yaw_quat"]

#: Where unused obstacles wait: outside the walls, out of every sensor's reach [m]. Slot k sits 3 m further
#: along x than slot k - 1.
PARK = np.array([40.0, 40.0, 0.0])
_PARK_STEP = np.array([3.0, 0.0, 0.0])
_TRIES = 200  # rejection-sampling attempts per goal or obstacle
_ROBOT_MARGIN = 0.6  # room for a robot (about 0.5 m long) behind every pushing location [m]
_PATH_FRACTION = (0.35, 0.75)  # where on the start-goal line the on-path obstacle is centred
_PATH_OFFSET = 0.5  # its largest sideways offset from that line [m]
_ROBOT_ROOM = 0.7  # least gap between an obstacle's footprint and the box's circumscribed circle [m]
_ROBOT_GAP = 0.45  # least distance from an obstacle's footprint to a robot's origin [m]


def yaw_quat(yaw: float) -> np.ndarray:
    """The unit quaternion (w, x, y, z) of a rotation by ``yaw`` [rad] about z."""
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


class EpisodeInitializer:
    """Draws and writes the physics parameters and the layout of each episode.

    Args:
        task: The ``BoxPushing`` task (its config, box, robots, obstacles and pushing poses).
    """

    def __init__(self, task):
        self._task = task
        cfg, d = task.config, task.config.definition
        r = cfg.randomization
        half = d.arena_size / 2
        box_reach = half - d.box_radius - d.wall_clearance - _ROBOT_MARGIN
        goal_reach = half - d.goal_radius - d.wall_clearance
        self._box_xy = distributions.Uniform(-box_reach, box_reach)
        self._yaw = distributions.Uniform(-math.pi, math.pi)
        self._goal_xy = distributions.Uniform(-goal_reach, goal_reach)
        self._obstacle_xy = distributions.Uniform(-(half - d.wall_clearance), half - d.wall_clearance)
        lo, hi = d.obstacle_count_range
        self._obstacle_count = distributions.UniformInteger(lo, min(hi, len(task.obstacles)) + 1)
        self._obstacle_kind = distributions.UniformChoice(Obstacle.KINDS)
        self._unit = distributions.Uniform(0.0, 1.0)
        self._wheel_friction = distributions.Uniform(*r.wheel_friction)
        self._box_friction = distributions.Uniform(*r.box_friction)
        self._box_mass = distributions.Uniform(*r.box_mass)
        self._motor_strength = distributions.Uniform(*r.motor_strength)
        self._nominal: dict = {}
        self._ids: dict = {}

    def bind(self, physics, ids: dict) -> None:
        """Remember the compiled model's nominal parameters and the ids in ``ids`` (box_body, box_geom,
        goal_mocap, wheel_geoms, obstacle_frame_bodies), after each compilation."""
        m = physics.model.ptr
        self._ids = ids
        robots = self._task.robots
        self._nominal = {
            "box_mass": float(m.body_mass[ids["box_body"]]),
            "box_inertia": m.body_inertia[ids["box_body"]].copy(),
            "gain": [m.actuator_gainprm[rb.actuator_ids, 0].copy() for rb in robots],
            "bias": [m.actuator_biasprm[rb.actuator_ids, 2].copy() for rb in robots],
            "forcerange": [m.actuator_forcerange[rb.actuator_ids].copy() for rb in robots],
        }

    def randomize_physics(self, physics, random_state) -> dict:
        """Draw and write this episode's physics parameters; return them (wheel_friction, box_friction,
        box_mass, motor_strength per robot). Call before the state is set: ``mj_setConst`` uses the data."""
        m, ids, nominal = physics.model.ptr, self._ids, self._nominal
        mu = float(self._wheel_friction(random_state=random_state))
        m.geom_friction[ids["wheel_geoms"], 0] = mu
        box_mu = float(self._box_friction(random_state=random_state))
        m.geom_friction[ids["box_geom"], 0] = box_mu
        mass = float(self._box_mass(random_state=random_state))
        m.body_mass[ids["box_body"]] = mass
        m.body_inertia[ids["box_body"]] = nominal["box_inertia"] * (mass / nominal["box_mass"])
        strengths = []
        for i, rb in enumerate(self._task.robots):
            s = float(self._motor_strength(random_state=random_state))
            m.actuator_gainprm[rb.actuator_ids, 0] = nominal["gain"][i] * s
            m.actuator_biasprm[rb.actuator_ids, 2] = nominal["bias"][i] * s
            m.actuator_forcerange[rb.actuator_ids] = nominal["forcerange"][i] * s
            strengths.append(s)
        extent = float(m.stat.extent)
        mujoco.mj_setConst(m, physics.data.ptr)
        m.stat.extent = extent  # the task's deliberate extent (near clip plane), not the compiler's
        return {"wheel_friction": mu, "box_friction": box_mu, "box_mass": mass, "motor_strength": strengths}

    def sample_layout(self, physics, layout_state, robot_state) -> dict:
        """Draw and write the box pose, the goal, the robots' start poses and the obstacles; return the
        layout (goal, pushing_locations, obstacles) for ``episode_parameters``."""
        task = self._task
        d = task.config.definition
        box_xy = np.array([self._box_xy(random_state=layout_state) for _ in range(2)])
        box_yaw = float(self._yaw(random_state=layout_state))
        goal = box_xy
        for _ in range(_TRIES):
            goal = np.array([self._goal_xy(random_state=layout_state) for _ in range(2)])
            if np.linalg.norm(goal - box_xy) >= d.min_start_goal_distance:
                break
        locations = robot_state.choice(len(d.pushing_locations), size=len(task.robots), replace=False)
        poses = [task.pushing_pose((box_xy[0], box_xy[1], box_yaw), i, int(loc)) for i, loc in enumerate(locations)]
        robot_xy = [np.array(p[:2]) for p in poses]
        obstacles = self._sample_obstacles(layout_state, box_xy, goal, robot_xy)
        self.place(physics, box=(box_xy[0], box_xy[1], box_yaw), robots=poses, obstacles=obstacles, goal=goal,
                   reset_wheels=True)
        return {"pushing_locations": [int(x) for x in locations], "goal": (float(goal[0]), float(goal[1]))}

    def _sample_obstacles(self, random_state, box_xy, goal, robot_xy) -> list:
        """A random number of obstacles (kind, x, y, yaw) that fit the free slots, the box, goal and robots."""
        d = self._task.config.definition
        count = int(self._obstacle_count(random_state=random_state))
        free = self._free_slots()
        placed: list[tuple[str, float, float, float]] = []
        radii: list[float] = []
        half = d.arena_size / 2 - d.wall_clearance
        for j in range(count):
            kind = str(self._obstacle_kind(random_state=random_state))
            if not free[kind]:
                kind = next(k for k, v in free.items() if v)
            radius = self._task.obstacles[free[kind][0]].footprint_radius
            near_path = j == 0 and float(self._unit(random_state=random_state)) < d.path_obstacle_probability
            for _ in range(_TRIES):
                if near_path:
                    lo, hi = _PATH_FRACTION
                    t = lo + (hi - lo) * float(self._unit(random_state=random_state))
                    lateral = _PATH_OFFSET * (2.0 * float(self._unit(random_state=random_state)) - 1.0)
                    direction = (goal - box_xy) / max(np.linalg.norm(goal - box_xy), 1e-9)
                    xy = box_xy + t * (goal - box_xy) + lateral * np.array([-direction[1], direction[0]])
                else:
                    xy = np.array([self._obstacle_xy(random_state=random_state) for _ in range(2)])
                if self._obstacle_fits(xy, radius, box_xy, goal, robot_xy, placed, radii, half):
                    break
                near_path = False
            else:
                continue
            yaw = float(self._yaw(random_state=random_state))
            free[kind].pop(0)
            placed.append((kind, float(xy[0]), float(xy[1]), yaw))
            radii.append(radius)
        return placed

    def _obstacle_fits(self, xy, radius, box_xy, goal, robot_xy, placed, radii, half) -> bool:
        d = self._task.config.definition
        if np.any(np.abs(xy) > half - radius):
            return False
        if np.linalg.norm(xy - box_xy) < d.box_radius + radius + _ROBOT_ROOM:
            return False
        if np.linalg.norm(xy - goal) < d.goal_radius + radius + d.box_radius:
            return False
        if any(np.linalg.norm(xy - r) < radius + _ROBOT_GAP for r in robot_xy):
            return False
        return all(math.hypot(xy[0] - x, xy[1] - y) >= radius + r + d.wall_clearance
                   for (_, x, y, _), r in zip(placed, radii))

    def _free_slots(self) -> dict[str, list[int]]:
        return {kind: [i for i, o in enumerate(self._task.obstacles) if o.kind == kind] for kind in Obstacle.KINDS}

    def place(self, physics, box=None, robots=None, obstacles=None, goal=None, reset_wheels=False) -> None:
        """Write a layout into the model and the state (``BoxPushing.place`` documents the arguments);
        ``reset_wheels`` also zeroes the wheel angles."""
        m, data, ids, task = physics.model.ptr, physics.data.ptr, self._ids, self._task
        if box is not None:
            task.box.set_pose(physics, position=[box[0], box[1], 0.0], quaternion=yaw_quat(box[2]))
            task.box.set_velocity(physics, velocity=np.zeros(3), angular_velocity=np.zeros(3))
        for rb, pose in zip(task.robots, robots or ()):
            if pose is not None:
                rb.set_pose(physics, position=[pose[0], pose[1], 0.0], quaternion=yaw_quat(pose[2]))
                rb.set_velocity(physics, velocity=np.zeros(3), angular_velocity=np.zeros(3))
                data.qvel[rb.wheel_qvel_adr] = 0.0
                if reset_wheels:
                    data.qpos[rb.wheel_qpos_adr] = 0.0
        if obstacles is not None:
            task.episode_parameters["obstacles"] = self._place_obstacles(m, obstacles)
        if goal is not None:
            task.set_goal(goal)
            data.mocap_pos[ids["goal_mocap"]] = [goal[0], goal[1], 0.0]

    def _place_obstacles(self, m, obstacles) -> list[tuple[str, float, float, float]]:
        frames = self._ids["obstacle_frame_bodies"]
        for k, frame_body in enumerate(frames):
            m.body_pos[frame_body] = PARK + k * _PARK_STEP
        free = self._free_slots()
        placed = []
        for spec in obstacles:
            kind, x, y = spec[0], float(spec[1]), float(spec[2])
            yaw = float(spec[3]) if len(spec) > 3 else 0.0
            if kind not in free:
                raise ConfigError(f"unknown obstacle kind {kind!r}; accepted: {', '.join(free)}")
            if not free[kind]:
                raise ConfigError(f"more {kind} obstacles than the {self._task.config.n_obstacle_slots} "
                                  "pre-built slots")
            slot = free[kind].pop(0)
            m.body_pos[frames[slot]] = [x, y, 0.0]
            m.body_quat[frames[slot]] = yaw_quat(yaw)
            placed.append((kind, x, y, self._task.obstacles[slot].footprint_radius))
        return placed
