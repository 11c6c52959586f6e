"""`sqkf demo` (the README's main job): train briefly, run the physics world, write figures, a video and a
recording into one run directory.

1. Train SQKF in the planar world for a short budget (``train/``: metrics, Q-tables, learning curve, the
   filter's estimate against the difference reward).
2. Play the trained tables greedily in the planar world and draw one round (``planar_rollout.png``).
3. Build the MuJoCo world (``realistic`` sensor noise), encode its start state with the shared state encoding,
   choose the joint pushing action from the planar-trained tables, put the robots at those locations and let
   them push with constant wheel speeds. The decision level with drive controllers that approach the
   locations and re-decide is not part of this world yet; here the robots only carry out the first
   decision. Writes ``mujoco.mp4`` (a camera following the box), ``mujoco.mcap`` (true and dead-reckoned poses, slip,
   the decision; viewable in Foxglove) and ``mujoco_odometry.png``.
"""

from __future__ import annotations

import json
import math
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from sqkf.atomic import atomic_write_text
from sqkf.errors import ConfigError


def _planar(out: Path, rounds: int) -> tuple[Path, dict]:
    from analysis import figures
    from analysis.config import TrainConfig
    from analysis.evaluate import evaluate, play_round
    from analysis.factory import build_world
    from analysis.train import train
    from sqkf import GreedyPolicy

    config = TrainConfig(rounds=rounds, seed=0, checkpoint_every=max(1, rounds // 4))
    result = train(config, out / "train")
    world = build_world(config)
    policy = GreedyPolicy.from_file(str(out / "train" / "qtables.npz"), world.spec)
    rng = np.random.default_rng(2026)
    rollouts = [play_round(world, policy, rng) for _ in range(20)]
    best = next((r for r in rollouts if r.success), rollouts[0])
    figures.planar_rollout(best, world.task, out / "planar_rollout.png", title="planar world, greedy SQKF")
    scores = evaluate(out / "train" / "qtables.npz", rounds=100, config=config)
    return out / "train" / "qtables.npz", {"train_wall_s": result.wall_time, "evaluation": scores,
                                           "last_rounds_success": float(result.metrics["success"][-200:].mean())}


def _mujoco(out: Path, qtables: Path, seconds: float, fps: int = 10) -> dict:
    from analysis import figures
    from analysis.recording import Recorder
    from analysis.video import write_mp4
    from sqkf import GreedyPolicy
    from tasks import state_encoding
    from tasks.mujoco import make_env

    env = make_env(preset="realistic", seed=0)
    env.reset()
    task, physics = env.task, env.physics
    d = task.config.definition
    box = task.box_pose(physics)
    goal = task.goal
    obstacles = [(x, y, r) for _, x, y, r in task.episode_parameters["obstacles"]]
    state = state_encoding.encode_world(box, goal, obstacles)
    policy = GreedyPolicy.from_file(str(qtables), d.spec)
    actions = policy.act(state).actions
    task.place(physics, robots=[task.pushing_pose(box, i, a) for i, a in enumerate(actions)])
    physics.forward()

    # Wheel speed for 0.4 m/s with each robot's own wheel radius, within its actuator range [rad/s].
    speeds = [np.full(2, min(0.4 / float(np.mean(rb.wheel_radii)), rb.max_wheel_speed)) for rb in task.robots]
    import mujoco

    # A free camera that moves with the box (the arena's `tracking` camera turns toward it from a fixed place).
    renderer = mujoco.Renderer(physics.model.ptr, height=360, width=480)
    camera = mujoco.MjvCamera()
    camera.distance, camera.elevation, camera.azimuth = 6.0, -40.0, 90.0 + math.degrees(box[2])
    control_dt = task.config.control_timestep
    n_steps = int(round(seconds / control_dt))
    frame_every = max(1, int(round(1.0 / (fps * control_dt))))
    frames, box_path, true_paths, est_paths = [], [], [], []
    with Recorder(out / "mujoco.mcap") as rec:
        rec.event(0.0, "/decision", {"state": int(state), "actions": list(actions),
                                     "robots": list(d.robot_names), "goal": [float(goal[0]), float(goal[1])]})
        for k in range(n_steps):
            ts = env.step(speeds)
            t = (k + 1) * control_dt
            bx, by, byaw = task.box_pose(physics)
            rec.pose(t, "box", bx, by, 0.25, byaw)
            box_path.append((bx, by))
            truth = task.true_poses(physics)
            est = np.array([rb.readings.pose_estimate for rb in task.robots])
            true_paths.append(truth[:, :2].copy())
            est_paths.append(est[:, :2].copy())
            for name, p, q in zip(d.robot_names, truth, est):
                rec.pose(t, name, p[0], p[1], 0.0, p[2])
                rec.pose(t, f"{name}_dead_reckoning", q[0], q[1], 0.0, q[2])
            rec.event(t, "/slip", {name: [float(v) for v in ratio]
                                   for name, ratio in zip(d.robot_names, task.slip_ratios(physics))})
            rec.event(t, "/reward", {"progress": float(ts.reward[0])})
            if k % frame_every == 0:
                camera.lookat[:] = (bx, by, 0.25)
                renderer.update_scene(physics.data.ptr, camera=camera)
                frames.append(renderer.render().copy())
            if ts.last():
                break
    renderer.close()
    n_frames = write_mp4(frames, out / "mujoco.mp4", fps=fps)
    moved = float(np.hypot(*(np.array(box_path[-1]) - box[:2])))
    error = np.linalg.norm(np.array(est_paths[-1]) - np.array(true_paths[-1]), axis=1)
    figures.odometry_paths(np.array(box_path), np.array(true_paths), np.array(est_paths), d.robot_names,
                           goal, obstacles, out / "mujoco_odometry.png",
                           title=f"MuJoCo world, realistic noise: joint action {actions} from the planar tables")
    return {"state": int(state), "actions": list(actions), "box_moved_m": moved, "frames": n_frames,
            "dead_reckoning_error_m": [float(e) for e in error], "simulated_s": len(box_path) * control_dt}


def main(out: str | Path | None = None, rounds: int = 1000, seconds: float = 8.0) -> int:
    if rounds < 1:
        raise ConfigError(f"--rounds must be >= 1, got {rounds}")
    if not 0.5 <= seconds <= 120:
        raise ConfigError(f"--seconds must lie in [0.5, 120], got {seconds}")
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S")
    out = Path(out) if out else Path("runs") / f"demo__{stamp}"
    if out.exists() and any(out.iterdir()):
        raise ConfigError(f"demo directory {str(out)!r} already exists and is not empty; choose another --out")
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    print(f"[1/2] planar world: training SQKF for {rounds} rounds")
    qtables, planar = _planar(out, rounds)
    g = planar["evaluation"]["greedy"]
    print(f"      greedy evaluation over 100 new layouts: success rate {g['success_rate']:.2f}, "
          f"{g['mean_steps']:.1f} steps per round")
    print(f"[2/2] MuJoCo world: {seconds:.0f} s of pushing with the first decision of the planar tables")
    mujoco = _mujoco(out, qtables, seconds)
    print(f"      joint action {tuple(mujoco['actions'])} in state {mujoco['state']}: box moved "
          f"{mujoco['box_moved_m']:.2f} m; dead-reckoning error "
          + ", ".join(f"{e * 1000:.0f} mm" for e in mujoco["dead_reckoning_error_m"]))
    summary = {"planar": planar, "mujoco": mujoco, "wall_s": time.perf_counter() - t0}
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    print(f"\nwrote {out}/ in {summary['wall_s']:.0f} s:")
    for name in ("train/learning_curve.png", "train/filter_trace.png", "planar_rollout.png", "mujoco.mp4",
                 "mujoco.mcap", "mujoco_odometry.png", "summary.json"):
        print(f"  {out / name}")
    return 0
