"""Pictures of the robots' perception (issue 11, acceptance 6), made by one command.

``python -m analysis.tools.perception_views [--out DIR]`` (default ``docs/``) writes

- ``perception_camera.png``: a 3-DX's onboard camera image of a box corner (two faces at once), at the
  detector's resolution and scaled up, with each detected blob's bounding box and color, and the label of
  each identified face at its blobs;
- ``perception_poses.png``: top-down views in the robot frame (the robot at the origin, looking along +x)
  of ``--views`` random views of the box (0.3 m to 1.5 m from it, ``realistic`` preset): the true box
  outline, the estimated one where the robot saw the box, the laser returns and the identified faces.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from models.specs import BOX  # noqa: E402
from tasks.box_task import BoxPushingTask  # noqa: E402
from tasks.mujoco import Randomization, make_env  # noqa: E402
from tasks.mujoco.perception.perceiver import RobotPerceiver  # noqa: E402

#: The robot that looks (a 3-DX) and where the others wait.
_LOOKER = 1
_PARKED = [(-3.0, 3.0, 0.0), (-3.0, -3.0, 0.0), (3.0, -3.0, math.pi / 2)]
_COLORS = {"blue": "#1f4fff", "green": "#19c22a", "red": "#ff2020", "yellow": "#f2d40c"}


def _env(preset: str):
    env = make_env(preset, seed=0, definition=BoxPushingTask(obstacle_count_range=(0, 0)), obstacle_slots=2,
                   randomization=Randomization.nominal())
    env.reset()
    return env


def _place(env, box, robot) -> np.ndarray:
    robots = list(_PARKED)
    robots[_LOOKER] = robot
    env.task.place(env.physics, box=box, robots=robots, obstacles=[], goal=(3.0, 3.0))
    env.task.sensors.scan(env.physics.data.ptr, True, False)
    return np.array(env.task.robots[_LOOKER].readings.laser)


def _robot_facing(box, direction: float, distance: float, bearing: float):
    """A robot on the ray from the box centre along ``direction`` [rad], ``distance`` [m] from the box's
    footprint (bisection), looking at the box centre turned by ``bearing`` [rad]."""
    a, b = BOX.size[0] / 2, BOX.size[1] / 2
    c, s = math.cos(box[2]), math.sin(box[2])
    u = np.array([math.cos(direction), math.sin(direction)])

    def gap(r):
        px, py = r * u
        bx, by = c * px + s * py, -s * px + c * py
        return math.hypot(max(abs(bx) - a, 0.0), max(abs(by) - b, 0.0))

    lo, hi = 0.0, 10.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if gap(mid) < distance else (lo, mid)
    return (float(box[0] + hi * u[0]), float(box[1] + hi * u[1]), math.atan2(-u[1], -u[0]) + bearing)


def _outline(pose) -> np.ndarray:
    a, b = BOX.size[0] / 2, BOX.size[1] / 2
    corners = np.array([[a, b], [-a, b], [-a, -b], [a, -b], [a, b]])
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return corners @ np.array([[c, s], [-s, c]]) + np.asarray(pose[:2])


def _relative(pose, robot) -> np.ndarray:
    c, s = math.cos(robot[2]), math.sin(robot[2])
    dx, dy = pose[0] - robot[0], pose[1] - robot[1]
    return np.array([c * dx + s * dy, -s * dx + c * dy, pose[2] - robot[2]])


def camera_picture(env, path: Path, scale: int = 4) -> str:
    """The camera image of a box corner with the detections drawn; returns a one-line summary."""
    perceiver = RobotPerceiver(env.task.robots[_LOOKER], env.physics)
    try:
        box = (0.0, 0.0, -math.pi / 4)
        obs = perceiver.observe(env.physics.data.ptr, _place(env, box, _robot_facing(box, 0.0, 1.1, 0.0)))
        image = perceiver.image
    finally:
        perceiver.close()
    h, w = image.shape[:2]
    fig, ax = plt.subplots(figsize=(w * scale / 100, h * scale / 100), dpi=100)
    ax.imshow(image, extent=(0, w, h, 0), interpolation="nearest")
    for blob in obs.blobs:
        u0, v0, u1, v1 = blob.bbox
        ax.add_patch(plt.Rectangle((u0, v0), u1 - u0, v1 - v0, fill=False, lw=1.5, ec="white"))
        ax.plot(*blob.centroid, "+", color="white", ms=8)
        ax.text(u0, v1 + 3, blob.color, color="white", fontsize=8, va="top")
    for view in obs.faces:
        us = [obs.blobs[i].centroid[0] for i in view.match.matched]
        ax.text(float(np.mean(us)), 4, f"face {view.match.face}", color="black", fontsize=11, ha="center",
                va="top", bbox={"fc": "white", "ec": "none", "alpha": 0.8})
    ax.set_axis_off()
    fig.subplots_adjust(0, 0, 1, 1)
    fig.savefig(path)
    plt.close(fig)
    faces = ", ".join(f.match.face for f in obs.faces) or "none"
    return f"{path}: {len(obs.blobs)} blobs, faces {faces}"


def poses_picture(env, path: Path, views: int, seed: int) -> str:
    """Top-down views of estimated against true box poses; returns a one-line summary."""
    perceiver = RobotPerceiver(env.task.robots[_LOOKER], env.physics)
    rng = np.random.default_rng(seed)
    cols = 4
    rows = math.ceil(views / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 3.0 * rows), squeeze=False)
    errors = []
    try:
        for k in range(rows * cols):
            ax = axes[k // cols][k % cols]
            if k >= views:
                ax.set_axis_off()
                continue
            box = (0.0, 0.0, float(rng.uniform(-math.pi, math.pi)))
            robot = _robot_facing(box, float(rng.uniform(-math.pi, math.pi)), float(rng.uniform(0.3, 1.5)),
                                  float(rng.uniform(-0.25, 0.25)))
            ranges = _place(env, box, robot)
            obs = perceiver.observe(env.physics.data.ptr, ranges)
            truth = _relative(box, robot)
            pts, _ = perceiver.laser.points(ranges)
            ax.plot(pts[:, 0], pts[:, 1], ".", ms=2, color="0.5")
            ax.plot(*_outline(truth).T, "-", color="black", lw=1.5, label="true")
            title = "not seen"
            if obs.seen:
                ax.plot(*_outline(obs.pose).T, "--", color="tab:red", lw=1.5, label="estimated")
                err = math.hypot(*(obs.pose[:2] - truth[:2]))
                yaw = abs(math.remainder(obs.pose[2] - truth[2], 2 * math.pi))
                errors.append(err)
                title = f"{'+'.join(f.match.face for f in obs.faces)}: {100 * err:.1f} cm, {math.degrees(yaw):.1f}°"
            ax.plot([0.0], [0.0], "^", color="tab:blue", ms=8)
            ax.set_title(title, fontsize=9)
            ax.set_aspect("equal")
            ax.set_xlim(-0.3, 3.2)
            ax.set_ylim(-1.6, 1.6)
            ax.tick_params(labelsize=7)
        axes[0][0].legend(fontsize=7, loc="lower left")
    finally:
        perceiver.close()
    fig.suptitle("Box pose in the robot frame (robot ▲ at the origin looking along +x; laser returns grey)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    med = 100 * float(np.median(errors)) if errors else float("nan")
    return f"{path}: {len(errors)}/{views} views seen, median position error {med:.1f} cm"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs", help="directory for the pictures (default docs/)")
    parser.add_argument("--views", type=int, default=12, help="random views in the pose plot (default 12)")
    parser.add_argument("--seed", type=int, default=3, help="seed of the random views (default 3)")
    parser.add_argument("--preset", default="realistic", help="sensor noise preset (default realistic)")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    env = _env(args.preset)
    print(camera_picture(env, out / "perception_camera.png"))
    print(poses_picture(env, out / "perception_poses.png", args.views, args.seed))


if __name__ == "__main__":
    main()
