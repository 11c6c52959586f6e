"""Figures of one recorded round: the box's trajectory (paper Fig. 3) and the robots' action history (Fig. 4).

Both read an MCAP recording of one round, planar (:mod:`analysis.io.planar_recording`) or MuJoCo
(:mod:`analysis.io.mujoco_recording`): the box pose in ``world`` on ``/tf``, the scene (arena walls, goal,
obstacles, box, pushing locations) in the first ``/scene`` message, and one ``/decision`` per decision step.
:func:`load_round` turns the file into numpy arrays; the figures take its result.

**Box poses at the decisions.** A planar recording holds one box pose per decision; a MuJoCo one holds one
per control step. :func:`load_round` samples the box on ``/tf`` at each ``/decision``'s time and at the end
of the last step (the time of the last ``/reward``, else of the last pose), taking the last pose at or before
each of those times, which for a planar recording is exactly its poses; the whole path stays in
``RecordedRound.path_t`` and ``path_poses``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from analysis.figures import plt, save_exact
from analysis.io.recording import RecordingError, read_json, read_messages, read_poses

#: Inward push normal (box frame) of each face name the recorders write.
FACE_NORMALS = {"rear": (1.0, 0.0), "right": (0.0, 1.0), "front": (-1.0, 0.0), "left": (0.0, -1.0)}


class Obstacle(NamedTuple):
    """An obstacle as the scene draws it: centre (x, y) [m], footprint radius [m], kind, yaw [rad] and, for a
    crate, its size (sx, sy) [m] (None for a cylinder)."""

    x: float
    y: float
    radius: float
    kind: str
    yaw: float
    size: tuple[float, float] | None


class RecordedRound(NamedTuple):
    """One round read back from a recording.

    Attributes:
        path: The MCAP file.
        arena_half: Half the arena's side [m].
        goal: (x, y) [m] of the goal.
        goal_radius: Success radius around the goal [m].
        obstacles: The obstacles of the round.
        box_size: (length, width) of the box [m].
        locations: (6, 2) contact points of the pushing locations in the box frame [m].
        normals: (6, 2) inward push normals of the pushing locations (box frame).
        faces: Face name of each pushing location.
        box_t: (K+1,) times of the box poses [s]: each decision's and the end of the last step.
        box_poses: (K+1, 3) box x [m], y [m], yaw [rad] after reset and after each decision step.
        robot_names: Robot names in world order.
        actions: (K, n) the pushing location each robot took at each decision step (world order).
        orders: (K, n) the world index of the robot choosing 1st, 2nd, ... at each step.
        decision_t: (K,) times of the decisions [s].
        rewards: (K,) global reward g of each step (NaN where the recording has no /reward).
        success: The box reached the goal at the last step.
        path_t: (M,) times of every recorded box pose [s] (M = K+1 for a planar recording, one per control
            step and decision for a MuJoCo one).
        path_poses: (M, 3) every recorded box pose.
    """

    path: Path
    arena_half: float
    goal: tuple[float, float]
    goal_radius: float
    obstacles: tuple[Obstacle, ...]
    box_size: tuple[float, float]
    locations: np.ndarray
    normals: np.ndarray
    faces: tuple[str, ...]
    box_t: np.ndarray
    box_poses: np.ndarray
    robot_names: tuple[str, ...]
    actions: np.ndarray
    orders: np.ndarray
    decision_t: np.ndarray
    rewards: np.ndarray
    success: bool
    path_t: np.ndarray | None = None
    path_poses: np.ndarray | None = None


def _first_scene(path: Path) -> Any:
    for _topic, _t, message in read_messages(path, "/scene"):
        return message
    raise RecordingError(f"no /scene message in {str(path)!r}; a round recording starts with its scene")


def _scene_parts(scene: Any) -> dict[str, Any]:
    entities = {e.id: e for e in scene.entities}
    for needed in ("arena", "goal", "box", "pushing_locations"):
        if needed not in entities:
            raise RecordingError(f"the /scene of this recording has no {needed!r} entity; "
                                 "accepted: scenes written by analysis.io.planar_recording")
    walls = entities["arena"].cubes
    arena_half = max(max(abs(c.pose.position.x) - c.size.x / 2, abs(c.pose.position.y) - c.size.y / 2)
                     for c in walls)
    goal = entities["goal"].cylinders[0]
    box = entities["box"].cubes[0]
    spheres = entities["pushing_locations"].spheres
    faces = dict((m.key, m.value) for m in entities["pushing_locations"].metadata)
    locations = np.array([(s.pose.position.x, s.pose.position.y) for s in spheres])
    face_names = tuple(faces.get(str(k), "") for k in range(len(spheres)))
    normals = np.array([FACE_NORMALS.get(f, (0.0, 0.0)) for f in face_names])
    obstacles = []
    for key in sorted(k for k in entities if k.startswith("obstacle_")):
        e = entities[key]
        meta = dict((m.key, m.value) for m in e.metadata)
        shape = (e.cubes or e.cylinders)[0]
        q = shape.pose.orientation
        yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
        radius = float(meta.get("radius_m", shape.size.x / 2))
        size = (shape.size.x, shape.size.y) if e.cubes else None
        obstacles.append(Obstacle(shape.pose.position.x, shape.pose.position.y, radius, meta.get("kind", "disc"),
                                  yaw, size))
    return {"arena_half": float(arena_half), "goal": (goal.pose.position.x, goal.pose.position.y),
            "goal_radius": goal.size.x / 2, "box_size": (box.size.x, box.size.y), "locations": locations,
            "normals": normals, "faces": face_names, "obstacles": tuple(obstacles)}


def load_round(path: str | Path) -> RecordedRound:
    """Read one round (scene, box poses, decisions, rewards) from a recording.

    Raises:
        RecordingError: The file is missing, not MCAP, incomplete, or lacks the scene, the box's poses or the
            decisions.
    """
    path = Path(path)
    parts = _scene_parts(_first_scene(path))
    path_t, xyz, yaw = read_poses(path, "box")
    path_poses = np.column_stack([xyz[:, :2], yaw])
    decision_t, decisions = read_json(path, "/decision")
    names = tuple(decisions[0]["choice"])
    actions = np.array([[int(d["choice"][n]) for n in names] for d in decisions], dtype=int)
    orders = np.array([d.get("order_index", list(range(len(names)))) for d in decisions], dtype=int)
    try:
        reward_t, rewards = read_json(path, "/reward")
        g = np.array([np.nan if r.get("g") is None else float(r["g"]) for r in rewards])
        success = bool(rewards[-1].get("success", False))
        end = float(reward_t[-1])
    except RecordingError:
        g, success, end = np.full(len(decisions), np.nan), False, float(path_t[-1])
    if g.size != len(decisions):
        g = np.resize(g, len(decisions)) if g.size else np.full(len(decisions), np.nan)
    box_t, box_poses = poses_at(path_t, path_poses, np.append(decision_t, max(end, float(decision_t[-1]))))
    return RecordedRound(path, box_t=box_t, box_poses=box_poses, robot_names=names, actions=actions,
                         orders=orders, decision_t=decision_t, rewards=g, success=success, path_t=path_t,
                         path_poses=path_poses, **parts)


def poses_at(t: np.ndarray, poses: np.ndarray, at: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(times, poses) of the last pose at or before each time in `at` (the first pose for earlier times).

    Times are compared on the recording's nanosecond grid, so a pose written at a decision's own time counts.
    """
    ns = np.round(np.asarray(t, dtype=float) * 1e9).astype(np.int64)
    at_ns = np.round(np.asarray(at, dtype=float) * 1e9).astype(np.int64)
    index = np.clip(np.searchsorted(ns, at_ns, side="right") - 1, 0, len(ns) - 1)
    return np.asarray(t)[index], np.asarray(poses)[index]


def _box_corners(pose: np.ndarray, size: tuple[float, float]) -> np.ndarray:
    """(4, 2) world corners of a box at `pose` (x, y, yaw)."""
    a, b = size[0] / 2, size[1] / 2
    c, s = math.cos(pose[2]), math.sin(pose[2])
    local = np.array([(-a, -b), (a, -b), (a, b), (-a, b)])
    return pose[:2] + local @ np.array([[c, s], [-s, c]])


def draw_scene(ax: Any, rnd: RecordedRound) -> None:
    """Arena walls, obstacles with their sensing discs and the goal, on `ax` (world frame, metres)."""
    from matplotlib.patches import Circle, Polygon, Rectangle

    h = rnd.arena_half
    ax.add_patch(Polygon([(-h, -h), (h, -h), (h, h), (-h, h)], closed=True, fill=False, lw=2, color="0.2"))
    for o in rnd.obstacles:
        if o.size is not None:
            sx, sy = o.size
            c, s = math.cos(o.yaw), math.sin(o.yaw)
            corner = (o.x - c * sx / 2 + s * sy / 2, o.y - s * sx / 2 - c * sy / 2)
            ax.add_patch(Rectangle(corner, sx, sy, angle=math.degrees(o.yaw), color="0.35"))
        else:
            ax.add_patch(Circle((o.x, o.y), o.radius, color="0.35"))
    gx, gy = rnd.goal
    ax.add_patch(Circle((gx, gy), rnd.goal_radius, color="tab:green", alpha=0.35))
    ax.plot(gx, gy, marker="*", color="tab:green", ms=14, ls="none", gid="goal")
    ax.set_xlim(-h - 0.2, h + 0.2)
    ax.set_ylim(-h - 0.2, h + 0.2)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def draw_box(ax: Any, rnd: RecordedRound, pose: np.ndarray, actions: np.ndarray | None, color: Any,
             fill: bool = False, arrows: bool = True) -> None:
    """The box outline at `pose` and, when `actions` is given, an arrow at each robot's pushing location."""
    from matplotlib.patches import Polygon

    ax.add_patch(Polygon(_box_corners(pose, rnd.box_size), closed=True, fill=fill, alpha=0.5 if fill else 0.9,
                         ec=color, fc=color, lw=0.9))
    if actions is None or not arrows:
        return
    c, s = math.cos(pose[2]), math.sin(pose[2])
    rot = np.array([[c, -s], [s, c]])
    for i, a in enumerate(actions):
        w = pose[:2] + rot @ rnd.locations[a]
        d = rot @ rnd.normals[a]
        ax.annotate("", xy=tuple(w), xytext=tuple(w - 0.4 * d),
                    arrowprops={"arrowstyle": "->", "color": f"C{i + 3}", "lw": 1.3})


def trajectory(rnd: RecordedRound, path: str | Path, title: str = "", size_px: tuple[int, int] = (840, 840),
               every: int = 1) -> plt.Figure:
    """The paper's Fig. 3: the box at each decision step on its way to the goal, past the obstacles.

    Each decision is marked by the box outline at the pose where it was taken (colour: time), arrows at the
    pushing locations the robots chose, and the step number every few steps.

    Args:
        rnd: The round (:func:`load_round`).
        path: PNG to write.
        size_px: (width, height) of the PNG [px].
        every: Draw every `every`-th decision (>= 1).

    Returns:
        The (closed) figure; its line with gid ``box_path`` holds the box centres (K+1, 2) [m] and, for a
        MuJoCo round, the one with gid ``box_track`` the centre at every recorded pose.
    """
    fig, ax = plt.subplots(figsize=(size_px[0] / 120, size_px[1] / 120), dpi=120, layout="constrained")
    draw_scene(ax, rnd)
    poses, k_steps = rnd.box_poses, len(rnd.actions)
    cmap = plt.get_cmap("viridis")
    for k in range(0, k_steps, max(1, every)):
        draw_box(ax, rnd, poses[k], rnd.actions[k], cmap(k / max(1, k_steps)), arrows=k % max(1, 3 * every) == 0)
        if k % max(1, 5 * every) == 0:
            ax.annotate(str(k), poses[k, :2], textcoords="offset points", xytext=(6, 6), fontsize=7, color="0.15")
    draw_box(ax, rnd, poses[-1], None, cmap(1.0), fill=True)
    if rnd.path_poses is not None and len(rnd.path_poses) > len(poses):  # a MuJoCo round: the box's whole path
        ax.plot(rnd.path_poses[:, 0], rnd.path_poses[:, 1], color="tab:brown", lw=0.7, alpha=0.8, gid="box_track",
                label="box centre, every control step")
    ax.plot(poses[:, 0], poses[:, 1], color="0.3", lw=0.8, ls="--", marker=".", ms=3, gid="box_path",
            label="box centre at each decision (number: step)")
    for i, name in enumerate(rnd.robot_names):  # legend entries of the push arrows
        ax.plot([], [], color=f"C{i + 3}", lw=1.3, marker=">", ms=4, label=f"{name} pushes here")
    ax.legend(fontsize=8, loc="upper left")
    outcome = "goal reached" if rnd.success else "goal not reached"
    ax.set_title(f"{title}{': ' if title else ''}{k_steps} decisions, {outcome}", fontsize=10)
    save_exact(fig, path)
    return fig


def action_history(rnd: RecordedRound, path: str | Path, title: str = "",
                   size_px: tuple[int, int] = (1080, 600)) -> plt.Figure:
    """The paper's Fig. 4: the pushing location each robot chose at each decision step.

    One panel per robot (a step plot of the location index against the decision step, location faces as
    tick labels), with the number of switches; the bottom panel shows each robot's place in the choosing
    order.

    Returns:
        The (closed) figure; the line with gid ``actions_<robot>`` holds (step, location) per decision.
    """
    n = len(rnd.robot_names)
    fig, axes = plt.subplots(n + 1, 1, figsize=(size_px[0] / 120, size_px[1] / 120), dpi=120, sharex=True,
                             layout="constrained", height_ratios=[2] * n + [1])
    steps = np.arange(len(rnd.actions))
    labels = [f"{k} {f}" for k, f in enumerate(rnd.faces)]
    for i, name in enumerate(rnd.robot_names):
        ax = axes[i]
        a = rnd.actions[:, i]
        switches = int(np.count_nonzero(np.diff(a)))
        ax.step(steps, a, where="post", color=f"C{i + 3}", lw=1.4, gid=f"actions_{name}")
        ax.plot(steps, a, ls="none", marker="o", ms=2.5, color=f"C{i + 3}")
        ax.set_yticks(range(len(labels)), labels, fontsize=7)
        ax.set_ylim(-0.5, len(labels) - 0.5)
        ax.set_ylabel(name)
        ax.set_title(f"{switches} switches in {len(a)} decisions", fontsize=8, loc="right")
        ax.grid(alpha=0.3)
    ax = axes[-1]
    position = np.argsort(rnd.orders, axis=1)  # (K, n) each robot's place in the order, 0 = first
    for i, name in enumerate(rnd.robot_names):
        ax.plot(steps, position[:, i] + 1, ls="none", marker="s", ms=2.5, color=f"C{i + 3}", label=name)
    ax.set_yticks(range(1, n + 1))
    ax.set_ylabel("order")
    ax.set_xlabel("decision step")
    ax.xaxis.get_major_locator().set_params(integer=True)
    ax.legend(fontsize=7, ncol=n, loc="upper right")
    fig.suptitle(title or "pushing location of each robot per decision step", fontsize=10)
    save_exact(fig, path)
    return fig
