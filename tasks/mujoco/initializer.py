"""Episode set-up of the MuJoCo world: physics randomization, the layout, and placing things by hand.

Everything is written into the compiled model (no recompilation):

- **Physics** (``randomize_physics``, from the episode's ``physics`` stream): wheel friction, box friction,
  box mass (inertia scaled with it) and each robot's motor strength, drawn from ``config.Randomization``.
  After the masses change, ``mujoco.mj_setConst`` recomputes what the compiler derives from them
  (``body_subtreemass``, ``body_invweight0``, ``dof_invweight0``, ``actuator_acc0``), so a randomized model
  moves exactly as a model compiled with the drawn values would.
- **Layout** (``apply_layout``): the box pose, the goal and the obstacles of a ``tasks.layout.Layout``, the
  sampler the planar world shares (the task takes it from its ``tasks.layout.LayoutStream``, so seed k gives
  the same layouts in both worlds), and the robots facing distinct random pushing locations, drawn from the
  MuJoCo world's own ``robots`` stream. Each obstacle takes a pre-built slot of its kind; the unused slots
  are parked outside the walls (``PARK``). An obstacle with no free slot of its kind (only with
  ``obstacle_slots`` below the largest obstacle count) is left out.

The physics draws use ``dm_control.composer.variation`` distributions, each called with its stream.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from dm_control.composer.variation import distributions

from sqkf.errors import ConfigError
from tasks.mujoco.entities import Obstacle

__all__ = ["EpisodeInitializer", "PARK", "PARK_STEP", "yaw_quat"]

#: Where unused obstacles wait: outside the walls, out of every sensor's reach [m]. Slot k sits 3 m further
#: along x than slot k - 1.
PARK = np.array([40.0, 40.0, 0.0])
PARK_STEP = (3.0, 0.0, 0.0)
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
        r = task.config.randomization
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
        mujoco.mj_setConst(m, physics.data.ptr)  # leaves the model's extent (the clip planes) as it is
        return {"wheel_friction": mu, "box_friction": box_mu, "box_mass": mass, "motor_strength": strengths}

    def apply_layout(self, physics, layout, robot_state) -> dict:
        """Write ``layout`` (a ``tasks.layout.Layout``) and the robots' start poses at distinct random pushing
        locations (drawn from ``robot_state``); return the goal and the pushing locations for
        ``episode_parameters``."""
        task = self._task
        n_locations = len(task.config.definition.pushing_locations)
        locations = robot_state.choice(n_locations, size=len(task.robots), replace=False)
        poses = [task.pushing_pose(layout.box_pose, i, int(loc)) for i, loc in enumerate(locations)]
        free = {kind: len(slots) for kind, slots in self._free_slots().items()}
        obstacles = []
        for o in layout.obstacles:
            if free.get(o.kind, 0) > 0:
                free[o.kind] -= 1
                obstacles.append((o.kind, o.x, o.y, o.yaw))
        self.place(physics, box=layout.box_pose, robots=poses, obstacles=obstacles, goal=layout.goal,
                   reset_wheels=True)
        return {"pushing_locations": [int(x) for x in locations],
                "goal": (float(layout.goal[0]), float(layout.goal[1]))}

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
            m.body_pos[frame_body] = PARK + k * np.asarray(PARK_STEP)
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
