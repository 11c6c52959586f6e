"""The planar world: fast quasi-static 2-D box pushing, the stand-in for the paper's training simulator."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from sqkf.errors import ConfigError
from sqkf.spec import TaskSpec
from tasks.box_task import N_PUSHING_LOCATIONS, BoxPushingTask
from tasks.interface import DecisionWorld, StepResult
from tasks.layout import Layout, Obstacle, sample_layout
from tasks.planar import contact, physics
from tasks.planar.config import PlanarConfig
from tasks.planar.robot_room import RobotRoom
from tasks.reward import global_reward, global_reward_total

# A motion is the box's pose change over one decision step in the start body frame:
# (dx, dy, dψ, substep dx, substep dy, substep dψ, sweep), sweep bounding how far any point of the box
# travels [m]; None when friction holds the box.
_Motion = tuple  # (float, float, float, float, float, float, float) | None


def _obstacle(obstacle) -> Obstacle:
    """An :class:`~tasks.layout.Obstacle` with float fields, from an Obstacle or a (kind, x, y, yaw, radius)."""
    if len(obstacle) != 5 or not isinstance(obstacle[0], str):
        raise ConfigError(f"obstacles must be tasks.layout.Obstacle (kind, x, y, yaw, radius), got {obstacle!r}")
    kind, x, y, yaw, radius = obstacle
    radius = float(radius)
    if not (math.isfinite(radius) and radius > 0.0):
        raise ConfigError(f"an obstacle's radius must be a finite number > 0 [m], got {obstacle!r}")
    return Obstacle(kind, float(x), float(y), float(yaw), radius)


class PlanarWorld(DecisionWorld):
    """Three robots push a box to a goal past obstacles (modelled as discs), in quasi-static 2-D.

    **Robots and actions.** Robot i (in ``task.robot_kinds`` order; by default robot 0 is the Pioneer
    3-AT, robots 1 and 2 the Pioneer 3-DX) picks one of the 6 pushing locations each decision step;
    no two robots may pick the same one (Ω is empty). The robot then pushes at that location along the
    face's inward normal, with its kind's force, for the whole step.

    ==  ======================================  =================================
    id  pushing location (box frame)            effect of a lone push
    ==  ======================================  =================================
    0   rear face centre (−0.6, 0), push +x     forward
    1   right face (−0.3, −0.4), push +y        sideways left, turning clockwise
    2   right face (+0.3, −0.4), push +y        sideways left, turning CCW
    3   front face centre (+0.6, 0), push −x    backward
    4   left face (+0.3, +0.4), push −y         sideways right, turning clockwise
    5   left face (−0.3, +0.4), push −y         sideways right, turning CCW
    ==  ======================================  =================================

    **Physics.** The pushes sum to a box-frame force and a moment about the box centre. Coulomb
    friction holds the box until this load leaves the ellipsoidal limit surface; beyond it the box
    slides with a speed proportional to the excess load (see :mod:`tasks.planar.physics`). The motion over
    a step is a circular arc in closed form. When the box may come near an obstacle or a wall in the
    step, the arc is followed in ``config.substeps`` sub-steps and the box stops at the last sub-step
    that does not overlap anything (``config.obstacle_contact = "stop"``, the default; ``"slide"`` lets it
    slide along what it touches, :mod:`tasks.planar.contact`): it never penetrates, and the step is flagged
    as a collision.

    **State.** The encoding that ``task.state_encoding`` selects, from :mod:`tasks.state_encoding`: by default
    ``goal8_obstacle8_near1`` (|S| = 4096), the goal's direction in the box frame in 8 sectors of 45°, which
    of 8 box-centred sectors hold an obstacle within 1.5 m of the box, and whether an obstacle lies within
    0.4 m of it; ``goal8_obstacle8`` (|S| = 2048) drops the last bit.

    **Reward.** The global reward g of :mod:`tasks.reward`, with terms (``info["reward_terms"]``):

    - ``progress``: w_progress · (d_before − d_after), d the box centre's distance to the goal [m];
    - ``rotation``: −w_rotation · |Δψ| [rad];
    - ``collision``: −w_collision when the box hit an obstacle or a wall in the step;
    - ``goal``: +w_goal when the box centre came within the goal radius (also checked along the chord
      of the step's motion, so a fast box cannot skip the goal);
    - ``time``: −w_time each step, and ``stall``: −w_stall on the step a stall ends the round; both
      weights 0.1 and 2 by default (set both to 0 for the design's four terms alone);
    - ``noise``: b_t, the random walk of paper eq. (4), b_{t+1} = b_t + z_t with
      z_t ~ N(reward_noise_drift, reward_noise_std²); 0 when off (the default).

    **Difference rewards** (``info["difference_rewards"]``, for analysis only: learners never see them):
    for each robot i, g(all) − g(all but i), where g(all but i) is the noise-free reward of a
    counterfactual step from the same pre-step pose with robot i's push removed. Noise is drawn once per
    step and shared: the counterfactuals use the same executed actions (after action noise) and the same
    push-force factors, draw nothing from the generator, and b_t cancels in the difference.

    **Start.** A layout of :mod:`tasks.layout`, the sampler both worlds share: a random box pose, a goal
    at least 3 m away, 1–4 obstacles (bins and crates, half the time one of them on the way), inside
    8 m × 8 m walls. The world models each obstacle as the disc of its footprint radius (0.25 m for a bin, 0.32 m for
    a crate). ``reset(rng, layout)`` takes the layout from the caller, typically a
    :class:`~tasks.layout.LayoutStream`, so that the layouts do not depend on the exploration and noise
    drawn from `rng`.

    **Episode end** (:mod:`tasks.round_rules`, shared with the MuJoCo world).

    - terminated: the box centre reached the goal (``info["success"]``);
    - truncated: ``task.max_decision_steps`` (100) decision steps, or a stall: over the last
      ``task.stall_window`` (10) steps the box moved less than ``task.stall_distance`` (1 cm) and turned
      less than ``task.stall_rotation`` (0.02 rad) (``info["stalled"]``).

    **Info.** Besides the interface's keys: ``collision`` (bool), ``actions`` (the executed actions,
    after action noise), ``pushed_at`` (where each robot pushed: ``actions`` unless ``config.robot_room``
    moved a robot that had no room, -1 for one that found room nowhere and did not push; as the MuJoCo world's
    key), ``fell_back`` (per robot, whether it did not push at its ``actions`` location), ``step`` (decision
    steps so far), ``goal_distance`` [m].

    **Robot room** (``config.robot_room``, off by default): a robot whose body would overlap an obstacle or
    a wall at its location pushes from another one, by the MuJoCo executor's rule
    (:mod:`tasks.planar.robot_room`).

    Args:
        task: The shared task definition; defaults to :class:`~tasks.box_task.BoxPushingTask` ().
        config: Physics and noise settings; defaults to :class:`~tasks.planar.config.PlanarConfig` ().
    """

    name = "planar"

    def __init__(self, task: BoxPushingTask | None = None, config: PlanarConfig | None = None) -> None:
        self.task = task if task is not None else BoxPushingTask()
        self.config = config if config is not None else PlanarConfig()
        if not isinstance(self.task, BoxPushingTask):
            raise ConfigError(f"task must be a BoxPushingTask, got {type(self.task).__name__}")
        if not isinstance(self.config, PlanarConfig):
            raise ConfigError(f"config must be a PlanarConfig, got {type(self.config).__name__}")
        task, cfg = self.task, self.config
        self._spec = task.spec
        self._n = len(task.robot_kinds)
        self._half_length, self._half_width = task.half_extents  # [m]
        self._box_radius = task.box_radius
        self._half_arena = task.arena_size / 2
        self._f_max, self._tau_max = physics.friction_limits(cfg.box_mass, cfg.box_friction, self._half_length,
                                                             self._half_width, cfg.box_support)
        # Box-frame wrench (fx [N], fy [N], τ [N·m]) of robot i at location a: _wrench[i][a].
        # The last entry of each row is the zero wrench of a robot that does not push (``robot_room``'s
        # PUSHES_NOT, -1, indexes it).
        self._wrench = tuple(
            tuple((f * loc.normal[0], f * loc.normal[1], f * loc.torque_arm)
                  for loc in task.pushing_locations) + ((0.0, 0.0, 0.0),)
            for f in (cfg.push_force(kind) for kind in task.robot_kinds)
        )
        self._room = (RobotRoom(task.pushing_locations, task.robot_kinds, task.arena_size / 2, task.box_radius)
                      if cfg.robot_room else None)
        self._previous: tuple[int, ...] | None = None
        self._no_fallback = (False,) * self._n
        self._motions: dict[tuple[int, ...], tuple[_Motion, tuple[_Motion, ...], float]] = {}
        w = self._weights = task.reward_weights
        self._w_progress, self._w_rotation = w.progress, w.rotation
        self._w_collision, self._w_goal = w.collision, w.goal
        self._w_time = w.time
        self._substeps = cfg.substeps
        self._goal_radius = task.goal_radius
        self._sensing_radius = task.sensing_radius
        self._encode = task.encoding.encode_pose
        self._rules = task.round_rules
        self._stall = self._rules.stall_detector()
        self._difference_rewards = cfg.difference_rewards
        self._noisy_forces = cfg.push_force_noise_std > 0.0
        self._noisy_actions = cfg.action_noise_probability > 0.0
        self._noisy_reward = cfg.reward_noise
        self._rng: np.random.Generator | None = None
        self._noise_b = 0.0
        self._nan_diffs = np.full(self._n, np.nan)
        self._started = False
        self._done = True
        self._layout: Layout | None = None

    # ------------------------------------------------------------------ interface

    @property
    def spec(self) -> TaskSpec:
        """|S| of the task's state encoding, Λ_i = {0..5} per robot, Ω empty, the encoding's name and version."""
        return self._spec

    def reset(self, rng: np.random.Generator, layout: Layout | None = None) -> int:
        """Start a round from `layout` (drawn from `rng` when None) and return s; `rng` drives the round's noise.

        Raises:
            ConfigError: `rng` is not a Generator, or the start box crosses a wall or overlaps an obstacle.
        """
        if not isinstance(rng, np.random.Generator):
            raise ConfigError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        return self.reset_to(sample_layout(self.task, rng) if layout is None else layout, rng)

    def reset_to(self, layout: Layout, rng: np.random.Generator) -> int:
        """Start a round from a given layout (to replay one, or to set up an experiment); return s.

        Raises:
            ConfigError: the start box crosses a wall or overlaps an obstacle.
        """
        if not isinstance(rng, np.random.Generator):
            raise ConfigError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        if not isinstance(layout, Layout):
            raise ConfigError(f"layout must be a tasks.layout.Layout, got {type(layout).__name__}")
        layout = Layout(tuple(float(v) for v in layout.box_pose), tuple(float(v) for v in layout.goal),
                        tuple(_obstacle(o) for o in layout.obstacles))
        x, y, yaw = layout.box_pose
        c, s = math.cos(yaw), math.sin(yaw)
        if physics.box_hits_walls(x, y, c, s, self._half_length, self._half_width, self._half_arena):
            raise ConfigError(f"the start box {layout.box_pose} crosses the arena's walls "
                              f"(±{self._half_arena} m)")
        for ox, oy, r in layout.discs:
            if physics.box_hits_disc(x, y, c, s, self._half_length, self._half_width, ox, oy, r):
                raise ConfigError(f"the start box {layout.box_pose} overlaps the obstacle {(ox, oy, r)}")
        self._rng = rng
        self._layout = layout
        self._x, self._y, self._yaw = layout.box_pose
        self._gx, self._gy = layout.goal
        self._obstacles = layout.discs
        self._goal_distance = math.hypot(self._gx - self._x, self._gy - self._y)
        self._steps = 0
        self._stall.reset(layout.box_pose)
        self._previous = None
        if self.config.reward_noise_reset:
            self._noise_b = 0.0
        self._started = True
        self._done = False
        return self._state()

    def step(self, actions: Sequence[int]) -> StepResult:
        """Execute one pushing location per robot (world robot order) for one decision step."""
        if self._done:
            raise RuntimeError("call reset() before step(): the round has not started or has ended")
        key = actions if type(actions) is tuple else tuple(actions)
        if self._noisy_actions:
            key = self._perturb_actions(key)
        pushed_at, fell_back = key, self._no_fallback
        if self._room is not None:
            pushed_at, fell_back = self._substituted(key)
        if self._noisy_forces:
            motion, counterfactuals, sweep = self._noisy_motions(pushed_at, self._force_factors())
        else:
            entry = self._motions.get(pushed_at)
            if entry is None:
                entry = self._motions[pushed_at] = self._build_motions(pushed_at)
            motion, counterfactuals, sweep = entry

        x, y, yaw = self._x, self._y, self._yaw
        c, s = math.cos(yaw), math.sin(yaw)
        near = self._near(x, y, sweep) if sweep > 0.0 else None
        nx, ny, nyaw, collided = self._move(motion, x, y, yaw, c, s, near)
        d0, d1 = self._goal_distance, math.hypot(self._gx - nx, self._gy - ny)
        reached = self._reached(x, y, nx, ny, d1, sweep)
        stall = self._stall
        reference = stall.reference()
        stalled = not reached and stall.still((nx, ny, nyaw), reference)
        stall.record((nx, ny, nyaw))
        self._steps = t = self._steps + 1

        noise = self._noise_b
        terms = global_reward(self._weights, d0, d1, nyaw - yaw, collided, reached, noise, stalled)
        g = terms.total
        if self._noisy_reward:
            self._noise_b = noise + float(self._rng.normal(self.config.reward_noise_drift,
                                                           self.config.reward_noise_std))
        if self._difference_rewards:
            difference_rewards = self._difference(g - noise, counterfactuals, near, sweep, reference)
        else:
            difference_rewards = self._nan_diffs.copy()

        self._x, self._y, self._yaw, self._goal_distance = nx, ny, nyaw, d1
        terminated, truncated = self._rules.outcome(reached, stalled, t)
        self._done = terminated or truncated
        info = {
            "reward_terms": terms.as_dict(),
            "difference_rewards": difference_rewards,
            "success": reached,
            "stalled": stalled,
            "box_pose": np.array((nx, ny, math.remainder(nyaw, 2.0 * math.pi))),
            "collision": collided,
            "actions": key,
            "fell_back": fell_back,
            "pushed_at": pushed_at,
            "step": t,
            "goal_distance": d1,
        }
        state = self._encode(nx, ny, nyaw, self._gx, self._gy, self._obstacles, self._half_length,
                             self._half_width, self._sensing_radius)
        return StepResult(state, g, terminated, truncated, info)

    def _difference(self, g_true: float, counterfactuals: tuple, near, sweep: float, reference) -> np.ndarray:
        """g(all) − g(all but i) per robot, from counterfactual steps from the pre-step pose (noise-free)."""
        x, y, yaw, d0 = self._x, self._y, self._yaw, self._goal_distance
        c, s = math.cos(yaw), math.sin(yaw)
        weights, still = self._weights, self._stall.still
        g_still = None  # g(all but i) when friction holds the box without robot i
        diffs = []
        for cf in counterfactuals:
            if cf is None:
                if g_still is None:
                    g_still = global_reward_total(weights, d0, d0, 0.0, False, False,
                                                  still((x, y, yaw), reference))
                diffs.append(g_true - g_still)
                continue
            if near is None:  # the usual case, inlined: nothing within reach, closed-form motion
                cx, cy, cyaw = x + c * cf[0] - s * cf[1], y + s * cf[0] + c * cf[1], yaw + cf[2]
                ccol = False
            else:
                cx, cy, cyaw, ccol = self._move(cf, x, y, yaw, c, s, near)
            cd = math.hypot(self._gx - cx, self._gy - cy)
            creached = self._reached(x, y, cx, cy, cd, sweep)
            cstalled = not creached and still((cx, cy, cyaw), reference)
            diffs.append(g_true - global_reward_total(weights, d0, cd, cyaw - yaw, ccol, creached, cstalled))
        return np.array(diffs)

    def _reached(self, x0: float, y0: float, x1: float, y1: float, d1: float, sweep: float) -> bool:
        """Whether the step from (x0, y0) to (x1, y1), ending `d1` from the goal, reached it (round rules).

        The rules' chord test is skipped when the end lies farther than the step's `sweep` from the goal
        radius: no point of the chord can then come within it.
        """
        if d1 <= self._goal_radius:
            return True
        if d1 - sweep > self._goal_radius:
            return False
        return self._rules.reached((x0, y0), (x1, y1), (self._gx, self._gy))

    # ------------------------------------------------------------------ read-only views

    @property
    def layout(self) -> Layout:
        """The current round's start layout."""
        if self._layout is None:
            raise RuntimeError("call reset() first: no round has started")
        return self._layout

    @property
    def box_pose(self) -> tuple[float, float, float]:
        """The box's current pose (x [m], y [m], yaw [rad] in (−π, π])."""
        if not self._started:
            raise RuntimeError("call reset() first: no round has started")
        return (self._x, self._y, math.remainder(self._yaw, 2.0 * math.pi))

    @property
    def goal(self) -> tuple[float, float]:
        """The goal point (x, y) [m]."""
        return self.layout.goal

    @property
    def obstacles(self) -> tuple[tuple[float, float, float], ...]:
        """The obstacles as the world sees them: discs (x [m], y [m], footprint radius [m])."""
        return self.layout.discs

    @property
    def reward_noise_offset(self) -> float:
        """b_t, the reward noise that the next step adds."""
        return self._noise_b

    # ------------------------------------------------------------------ internals

    def _state(self) -> int:
        return self._encode(self._x, self._y, self._yaw, self._gx, self._gy, self._obstacles, self._half_length,
                            self._half_width, self._sensing_radius)

    def _check_actions(self, key: tuple[int, ...]) -> None:
        if len(key) != self._n:
            raise ConfigError(f"step() needs one action per robot ({self._n}), got {len(key)}: {key}")
        for a in key:
            if not (isinstance(a, (int, np.integer)) and 0 <= a < N_PUSHING_LOCATIONS):
                raise ConfigError(
                    f"actions must be pushing locations 0..{N_PUSHING_LOCATIONS - 1}, got {key}"
                )
        if len(set(key)) != len(key):
            raise ConfigError(f"two robots took the same pushing location (Ω is empty), got {key}")

    def _motion(self, fx: float, fy: float, tau: float) -> _Motion:
        vx, vy, om = physics.body_twist(fx, fy, tau, self._f_max, self._tau_max, self.config.sliding_speed)
        if vx == 0.0 and vy == 0.0 and om == 0.0:
            return None
        duration = self.config.step_duration
        dx, dy, dpsi = physics.integrate(vx, vy, om, duration)
        sx, sy, spsi = physics.integrate(vx, vy, om, duration / self._substeps)
        sweep = (math.hypot(vx, vy) + abs(om) * self._box_radius) * duration
        return (dx, dy, dpsi, sx, sy, spsi, sweep)

    def _motions_for(self, key: tuple[int, ...], factors: Sequence[float]) -> tuple:
        loads = [(f * w[0], f * w[1], f * w[2]) for f, w in
                 zip(factors, (self._wrench[i][a] for i, a in enumerate(key)))]
        fx = sum(load[0] for load in loads)
        fy = sum(load[1] for load in loads)
        tau = sum(load[2] for load in loads)
        motion = self._motion(fx, fy, tau)
        counterfactuals = tuple(self._motion(fx - l[0], fy - l[1], tau - l[2]) for l in loads)
        sweep = max((m[6] for m in (motion, *counterfactuals) if m is not None), default=0.0)
        return motion, counterfactuals, sweep

    def _build_motions(self, key: tuple[int, ...]) -> tuple:
        self._check_actions(key)
        return self._motions_for(key, (1.0,) * self._n)

    def _noisy_motions(self, key: tuple[int, ...], factors: Sequence[float]) -> tuple:
        if key not in self._motions:
            self._motions[key] = self._build_motions(key)  # validates the actions once
        return self._motions_for(key, factors)

    def _substituted(self, key: tuple[int, ...]) -> tuple[tuple[int, ...], tuple[bool, ...]]:
        """The locations the robots push at under ``robot_room`` (`tasks.planar.robot_room`), and which differ
        from `key`; caches the executed key's motions (its robots' locations were checked through `key`)."""
        self._check_actions(key)
        near = self._near(self._x, self._y, self._room.reach - self._box_radius)
        executed, changed = key, self._no_fallback
        if near is not None:
            executed, changed = self._room.substitute(key, self._previous, (self._x, self._y, self._yaw), near[0])
            if executed not in self._motions:
                self._motions[executed] = self._motions_for(executed, (1.0,) * self._n)
        self._previous = executed
        return executed, changed

    def _force_factors(self) -> list[float]:
        std = self.config.push_force_noise_std
        return [max(0.0, 1.0 + std * z) for z in self._rng.standard_normal(self._n).tolist()]

    def _perturb_actions(self, key: tuple[int, ...]) -> tuple[int, ...]:
        self._check_actions(key)
        draws = self._rng.random(self._n).tolist()
        p = self.config.action_noise_probability
        if min(draws) >= p:
            return key
        executed = list(key)
        for i, u in enumerate(draws):
            if u < p:
                free = [a for a in range(N_PUSHING_LOCATIONS) if a not in executed[:i] + executed[i + 1:]]
                executed[i] = free[int(self._rng.integers(len(free)))]
        return tuple(executed)

    def _near(self, x: float, y: float, sweep: float):
        """Obstacles and walls that the box may touch within `sweep`; None when there are none."""
        reach = self._box_radius + sweep
        near = []
        for o in self._obstacles:
            dx, dy, lim = o[0] - x, o[1] - y, reach + o[2]
            if dx * dx + dy * dy <= lim * lim:
                near.append(o)
        walls = abs(x) + reach >= self._half_arena or abs(y) + reach >= self._half_arena
        if not near and not walls:
            return None
        return near, walls

    def _move(self, motion: _Motion, x: float, y: float, yaw: float, c: float, s: float,
              near) -> tuple[float, float, float, bool]:
        """Pose after `motion` from (x, y, yaw), and whether it met an obstacle or a wall.

        At a sub-step that would overlap, ``config.obstacle_contact`` "stop" keeps the box at its last free
        pose; "slide" lets it slide along what it touches (:func:`tasks.planar.contact.slide_move`).
        """
        if motion is None:
            return x, y, yaw, False
        if near is None:
            dx, dy = motion[0], motion[1]
            return x + c * dx - s * dy, y + s * dx + c * dy, yaw + motion[2], False
        obstacles, walls = near
        sx, sy, spsi = motion[3], motion[4], motion[5]
        a, b, half = self._half_length, self._half_width, self._half_arena
        if self.config.obstacle_contact == "slide":
            return contact.slide_move((sx, sy, spsi), self._substeps, (x, y, yaw), (a, b, half, obstacles, walls))
        for _ in range(self._substeps):
            nx, ny, nyaw = x + c * sx - s * sy, y + s * sx + c * sy, yaw + spsi
            nc, ns = math.cos(nyaw), math.sin(nyaw)
            if walls and physics.box_hits_walls(nx, ny, nc, ns, a, b, half):
                return x, y, yaw, True
            for ox, oy, r in obstacles:
                if physics.box_hits_disc(nx, ny, nc, ns, a, b, ox, oy, r):
                    return x, y, yaw, True
            x, y, yaw, c, s = nx, ny, nyaw, nc, ns
        return x, y, yaw, False
