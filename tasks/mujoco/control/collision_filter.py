"""A collision-avoidance velocity filter for differential drives, solved by mink's differential IK.

The filter keeps a small kinematic MJCF of the team, built once: per robot a chain world → *pose* body (slide
x, slide y, hinge yaw) → *drive* body (hinge yaw ω, slide v along the body's own x) carrying the robot's
footprint box (``geometry.Footprint``). The box, the obstacles (cylinders, one slot each) and the arena walls
are mocap bodies, so that mink's ``CollisionAvoidanceLimit`` keeps their pairs with the robots: it silently
drops pairs whose bodies are weld parent and child, which a static world geom is against a chain rooted at
the world (DESIGN.md section 6).

At every control step the pose joints are set to the robots' pose estimates and the (ω, v) joints to 0, the
box and obstacles are written into mocap, and one mink step is solved: a ``PostureTask`` asks each filtered
robot's (ω, v) joints to move by its requested twist times the control period, a ``DofFreezingTask`` holds the
pose joints (and the (ω, v) joints of robots that are not filtered) exactly, and a
``CollisionAvoidanceLimit`` bounds how fast each footprint may close on the box, the obstacles, the walls and
the peers. At the zero (ω, v) configuration those two joints' velocities are exactly the unicycle's twist,
so the solution needs no projection: it is the differential-drive twist closest to the request (v in m/s
against ω weighted by ``turn_weight`` m) that keeps every footprint outside the margin. The limit lets a gap
d shrink no faster than ``rate`` · (d − margin) [m/s]: a robot slows exponentially and stops outside it.

The limit constrains only pairs closer than ``detection_distance``; a robot whose footprint is farther than
that from every shape and peer (planar distances, ``geometry.Scene``) has no constraint and its twist passes
as requested, so ``filter`` solves the QP only for the robots that have something near, with the pairs of
those robots and of the obstacle slots in use (each such limit built once). Leaving the far robots out
changes the near ones' solution by nothing but the QP's rounding (their rows and costs do not couple), and a
far robot gets its requested twist exactly instead of mink's solution of it (within 1e-12 relative).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mink
import mujoco
import numpy as np

from sqkf.errors import ConfigError
from tasks.mujoco.control.geometry import Footprint, Scene, rectangle

__all__ = ["CollisionFilterConfig", "CollisionFilter"]

_HEIGHT = 0.1  # half-height of every collision geom; all share one z-band, so distances are planar [m]
_Z = 0.2  # centre height of the band [m]
_PARK = 100.0  # where unused obstacle slots wait, far outside any detection distance [m]
_WALL = 0.1  # half-thickness of a wall [m]
#: Radius of the spheres inside the footprint's corners [m]. mink linearizes each geom pair at one witness
#: point; for a footprint face parallel to the box's face that point is arbitrary, and a single row lets the
#: QP buy forward speed with a turn that swings the witness corner back while the other corner advances
#: (the robot crept through the box that way). A row per corner closes that trade.
_CORNER = 0.01
#: A robot counts as near a shape within ``detection_distance`` plus this [m] (the planar distance and
#: MuJoCo's may differ by rounding).
_NEAR_SLACK = 1e-3


@dataclass(frozen=True)
class CollisionFilterConfig:
    """Settings of the collision filter (all chosen).

    Attributes:
        margin: Least gap the filter keeps between a footprint and any shape [m] (below the approach's
            ``dock_margin`` and ``min_margin``, so that planned legs are not held back at their ends).
        detection_distance: Gaps beyond this are not constrained [m]; at least ``top_speed / rate`` so that a
            robot at cruise speed is not braked harder than its acceleration limits allow.
        rate: A gap d may shrink at most ``rate`` · (d − margin) [1/s]; 1/s brakes 0.5 m/s at 0.5 m/s².
        turn_weight: Weight of an ω error against a v error: 1 rad/s counts as ``turn_weight`` m/s [m].
        max_obstacles: Obstacle slots of the planning model.
        solver: The QP solver mink calls (daqp is installed with mink).
        skip_far: Solve only for the robots that have something within ``detection_distance``, with the
            obstacle slots in use (False: every filtered robot and every slot, as one QP).
    """

    margin: float = 0.02
    detection_distance: float = 0.6
    rate: float = 1.0
    turn_weight: float = 0.3
    max_obstacles: int = 8
    solver: str = "daqp"
    skip_far: bool = True

    def __post_init__(self) -> None:
        for name in ("margin", "detection_distance", "rate", "turn_weight"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError(f"CollisionFilterConfig.{name} must be a finite number > 0, got {value!r}")
        if self.detection_distance <= self.margin:
            raise ConfigError(f"CollisionFilterConfig.detection_distance must exceed margin ({self.margin}), "
                              f"got {self.detection_distance!r}")
        if not isinstance(self.skip_far, bool):
            raise ConfigError(f"CollisionFilterConfig.skip_far must be a bool, got {self.skip_far!r}")
        if not (isinstance(self.max_obstacles, int) and self.max_obstacles >= 0):
            raise ConfigError(f"CollisionFilterConfig.max_obstacles must be an integer >= 0, "
                              f"got {self.max_obstacles!r}")


def _planning_xml(footprints: list[Footprint], arena_half: float, max_obstacles: int) -> str:
    band = 'contype="1" conaffinity="1"'
    robots = []
    for i, fp in enumerate(footprints):
        robots.append(
            f'<body name="pose{i}"><joint name="x{i}" type="slide" axis="1 0 0"/>'
            f'<joint name="y{i}" type="slide" axis="0 1 0"/><joint name="yaw{i}" type="hinge" axis="0 0 1"/>'
            f'<geom type="sphere" size="0.01" contype="0" conaffinity="0" mass="1"/>'
            f'<body name="drive{i}"><joint name="w{i}" type="hinge" axis="0 0 1"/>'
            f'<joint name="v{i}" type="slide" axis="1 0 0"/>'
            f'<geom name="robot{i}" type="box" pos="{fp.centre} 0 {_Z}" '
            f'size="{fp.half_length} {fp.half_width} {_HEIGHT}" {band} mass="1"/>'
            + "".join(f'<geom name="robot{i}_corner{k}" type="sphere" size="{_CORNER}" '
                      f'pos="{x - math.copysign(_CORNER, x)} {y - math.copysign(_CORNER, y)} {_Z}" {band}/>'
                      for k, (x, y) in enumerate(((fp.front, fp.half_width), (fp.front, -fp.half_width),
                                                  (fp.rear, fp.half_width), (fp.rear, -fp.half_width))))
            + '</body></body>')
    obstacles = [f'<body name="obstacle{k}" mocap="true" pos="{_PARK + 3 * k} {_PARK} {_Z}">'
                 f'<geom name="obstacle{k}" type="cylinder" size="0.1 {_HEIGHT}" {band}/></body>'
                 for k in range(max_obstacles)]
    a, t = arena_half + _WALL, _WALL
    walls = "".join(f'<geom name="wall{k}" type="box" pos="{x} {y} 0" size="{sx} {sy} {_HEIGHT}" {band}/>'
                    for k, (x, y, sx, sy) in enumerate(((a, 0, t, a + t), (-a, 0, t, a + t),
                                                        (0, a, a + t, t), (0, -a, a + t, t))))
    return (f'<mujoco model="collision_filter"><option gravity="0 0 0"/><worldbody>{"".join(robots)}'
            f'<body name="box" mocap="true" pos="0 0 {_Z}"><geom name="box" type="box" size="0.5 0.5 {_HEIGHT}" '
            f'{band}/></body>{"".join(obstacles)}<body name="walls" mocap="true" pos="0 0 {_Z}">{walls}</body>'
            f'</worldbody></mujoco>')


class CollisionFilter:
    """Filters the twists the drive controllers request so that no footprint enters the collision margin.

    Args:
        footprints: One ``Footprint`` per robot.
        arena_half: Half the arena's side: the walls' inner faces at x, y = ±arena_half [m].
        dt: The control period the twists are held for [s].
        config: Filter settings.
    """

    def __init__(self, footprints: list[Footprint], arena_half: float, dt: float,
                 config: CollisionFilterConfig | None = None):
        if not footprints or not all(isinstance(fp, Footprint) for fp in footprints):
            raise ConfigError(f"footprints must be a non-empty list of Footprint, got {footprints!r}")
        for name, value in (("arena_half", arena_half), ("dt", dt)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError(f"CollisionFilter {name} must be a finite number > 0, got {value!r}")
        self.config = config or CollisionFilterConfig()
        self.n = len(footprints)
        self.dt = float(dt)
        self.footprints = list(footprints)
        self.arena_half = float(arena_half)
        self.model = mujoco.MjModel.from_xml_string(
            _planning_xml(list(footprints), float(arena_half), self.config.max_obstacles))
        self.configuration = mink.Configuration(self.model)
        m = self.model
        dof = {name: int(m.jnt_dofadr[m.joint(name).id]) for name in
               [f"{k}{i}" for i in range(self.n) for k in ("x", "y", "yaw", "w", "v")]}
        self._pose_dofs = [dof[f"{k}{i}"] for i in range(self.n) for k in ("x", "y", "yaw")]
        self._w = [dof[f"w{i}"] for i in range(self.n)]
        self._v = [dof[f"v{i}"] for i in range(self.n)]
        self._qpos = {name: int(m.jnt_qposadr[m.joint(name).id]) for name in dof}
        self._mocap = {name: int(m.body_mocapid[m.body(name).id])
                       for name in ["box"] + [f"obstacle{k}" for k in range(self.config.max_obstacles)]}
        self._geom = {name: int(m.geom(name).id) for name in self._mocap}  # the box's and the obstacle slots' geoms
        #: The shapes by name (what ``exempt`` accepts), each with its geoms in the planning model.
        self.groups = {name: [name] for name in ["box"] + [f"obstacle{k}" for k in range(self.config.max_obstacles)]
                       + [f"wall{k}" for k in range(4)]}
        self.groups.update({f"robot{j}": [f"robot{j}"] + [f"robot{j}_corner{k}" for k in range(4)]
                            for j in range(self.n)})
        self.geom_names = list(self.groups)
        cost = np.zeros(m.nv)
        cost[self._v] = 1.0
        cost[self._w] = self.config.turn_weight
        self._posture = mink.PostureTask(m, cost=cost, gain=1.0)
        self._limits: dict = {}
        self.last_status = "idle"
        #: Robots whose twists the last ``filter`` call passed through the QP (the others had nothing near).
        self.last_solved: tuple[int, ...] = ()

    def limit(self, exempt: dict[int, frozenset] | None = None) -> mink.CollisionAvoidanceLimit:
        """The collision limit between every robot's footprint and every other shape, less each robot's
        exempted geoms (``exempt[i]``, names from ``geom_names``); built once per exemption set."""
        return self._limit(self._exempt_key(exempt), tuple(range(self.n)), self.config.max_obstacles)

    def _exempt_key(self, exempt) -> tuple:
        exempt = exempt or {}
        for i, names in exempt.items():
            unknown = set(names) - set(self.geom_names)
            if not (isinstance(i, (int, np.integer)) and 0 <= int(i) < self.n) or unknown:
                raise ConfigError(f"exempt must map a robot index 0..{self.n - 1} to shape names from "
                                  f"{self.geom_names}, got {i!r}: {sorted(map(str, names))}")
        return tuple(frozenset(exempt.get(i, ())) for i in range(self.n))

    def _limit(self, key: tuple, robots: tuple, obstacles: int) -> mink.CollisionAvoidanceLimit:
        """The limit of the footprints of ``robots`` against every other shape, with obstacle slots
        0..``obstacles`` − 1 only (the others are parked out of reach), less the exemptions ``key``."""
        if (key, robots, obstacles) not in self._limits:
            unused = {f"obstacle{k}" for k in range(obstacles, self.config.max_obstacles)}
            pairs = []
            for i in robots:
                # A peer pair is exempt where either robot exempts the other (mink drops the duplicates).
                others = [g for name in self.geom_names if name != f"robot{i}" and name not in key[i]
                          and name not in unused
                          and not (name.startswith("robot") and f"robot{i}" in key[int(name[5:])])
                          for g in self.groups[name]]
                if others:
                    pairs.append((self.groups[f"robot{i}"], others))
            cfg = self.config
            # mink bounds the step's displacement by gain · (d − margin) / dt, so a velocity bound of
            # rate · (d − margin) [m/s] needs gain = rate · dt².
            self._limits[key, robots, obstacles] = mink.CollisionAvoidanceLimit(
                self.model, pairs, gain=min(1.0, cfg.rate * self.dt ** 2), minimum_distance_from_collisions=cfg.margin,
                collision_detection_distance=cfg.detection_distance)
        return self._limits[key, robots, obstacles]

    def near(self, poses, robots, box_rect, obstacles=()) -> list[int]:
        """Those of ``robots`` whose footprint lies within the detection distance of the box, an obstacle,
        a wall or a peer's footprint (exemptions not counted): the robots the limit could hold back."""
        poses = np.asarray(poses, dtype=float)
        rects = [rectangle(p, fp) for p, fp in zip(poses, self.footprints)]
        reach = self.config.detection_distance + _NEAR_SLACK
        out = []
        for i in robots:
            scene = Scene(self.arena_half, obstacles, [box_rect] + [r for j, r in enumerate(rects) if j != int(i)])
            if scene.rectangle_clearance(rects[int(i)]) <= reach:
                out.append(int(i))
        return out

    def _check(self, poses, twists, box_rect, obstacles):
        poses = np.asarray(poses, dtype=float)
        if poses.shape != (self.n, 3) or not np.all(np.isfinite(poses)):
            raise ConfigError(f"poses must be finite ({self.n}, 3) (x [m], y [m], yaw [rad]), got shape "
                              f"{poses.shape}")
        for i, tw in twists.items():
            if not (isinstance(i, (int, np.integer)) and 0 <= int(i) < self.n) or len(tw) != 2 \
                    or not all(math.isfinite(float(u)) for u in tw):
                raise ConfigError(f"twists must map a robot index 0..{self.n - 1} to a finite (v [m/s], "
                                  f"ω [rad/s]), got {i!r}: {tw!r}")
        box = np.asarray(box_rect, dtype=float)
        if box.shape != (5,) or not np.all(np.isfinite(box)) or np.any(box[3:] <= 0):
            raise ConfigError(f"box_rect must be finite (cx, cy, yaw, half_length > 0, half_width > 0), "
                              f"got {box_rect!r}")
        obs = np.asarray(obstacles, dtype=float).reshape(-1, 3)
        if len(obs) > self.config.max_obstacles or not np.all(np.isfinite(obs)) or np.any(obs[:, 2] <= 0):
            raise ConfigError(f"obstacles must be at most {self.config.max_obstacles} finite discs (x, y, "
                              f"radius > 0) [m], got {len(obs)}")
        return poses, box, obs

    def _place(self, poses, box, obs) -> None:
        m, d = self.model, self.configuration.data
        q = np.zeros(m.nq)
        for i, (x, y, yaw) in enumerate(poses):
            q[self._qpos[f"x{i}"]], q[self._qpos[f"y{i}"]], q[self._qpos[f"yaw{i}"]] = x, y, yaw
        g = self._geom["box"]
        m.geom_size[g, :2] = box[3:]
        m.geom_rbound[g] = math.sqrt(box[3] ** 2 + box[4] ** 2 + _HEIGHT ** 2)
        k = self._mocap["box"]
        d.mocap_pos[k] = (box[0], box[1], _Z)
        d.mocap_quat[k] = (math.cos(box[2] / 2), 0.0, 0.0, math.sin(box[2] / 2))
        for slot in range(self.config.max_obstacles):
            g, k = self._geom[f"obstacle{slot}"], self._mocap[f"obstacle{slot}"]
            if slot < len(obs):
                x, y, r = obs[slot]
                m.geom_size[g, 0] = r
                m.geom_rbound[g] = math.hypot(r, _HEIGHT)
                d.mocap_pos[k] = (x, y, _Z)
            else:
                d.mocap_pos[k] = (_PARK + 3 * slot, _PARK, _Z)
        self.configuration.update(q)

    def filter(self, poses, twists: dict, box_rect, obstacles=(), exempt: dict | None = None) -> dict:
        """The twists closest to ``twists`` that keep every footprint outside the margin.

        Args:
            poses: (n, 3) every robot's pose (x [m], y [m], yaw [rad]); robots not in ``twists`` stand still.
            twists: Requested (v [m/s], ω [rad/s]) of the robots to filter, by robot index.
            box_rect: The box (cx, cy, yaw, half_length, half_width) [m, rad].
            obstacles: (k, 3) discs (x, y, radius) [m].
            exempt: Per robot, names of geoms (``geom_names``) it may touch (the box while it docks).

        Returns:
            The filtered (v [m/s], ω [rad/s]) of each robot in ``twists``: the request itself where nothing is
            within the detection distance (``last_status`` says "clear" when that holds for all), (0, 0) for
            all where the QP has no solution (``last_status`` says "failed").
        """
        poses, box, obs = self._check(poses, twists, box_rect, obstacles)
        key = self._exempt_key(exempt)
        self.last_solved = ()
        if not twists:
            self.last_status = "idle"
            return {}
        out = {int(i): (float(v), float(w)) for i, (v, w) in twists.items()}
        if self.config.skip_far:
            near, slots = tuple(sorted(self.near(poses, out, box, obs))), len(obs)
        else:
            near, slots = tuple(sorted(out)), self.config.max_obstacles
        if not near:
            self.last_status = "clear"
            return out
        limit = self._limit(key, near, slots)
        self._place(poses, box, obs)
        target = self.configuration.q.copy()
        for i in near:
            target[self._qpos[f"v{i}"]] = out[i][0] * self.dt
            target[self._qpos[f"w{i}"]] = out[i][1] * self.dt
        self._posture.set_target(target)
        idle = [dof for i in range(self.n) if i not in near for dof in (self._w[i], self._v[i])]
        freeze = mink.DofFreezingTask(self.model, dof_indices=self._pose_dofs + idle)
        self.last_solved = near
        try:
            vel = mink.solve_ik(self.configuration, [self._posture], self.dt, self.config.solver,
                                limits=[limit], constraints=[freeze])
        except mink.NoSolutionFound:
            self.last_status = "failed"
            return {i: (0.0, 0.0) for i in out}
        self.last_status = "solved"
        out.update({i: (float(vel[self._v[i]]), float(vel[self._w[i]])) for i in near})
        return out
