"""`sqkf demo` (the README's main job): train briefly in the planar world, then let the robots carry out the
trained tables in the MuJoCo world, with a recording, a video and the paper's figures in one run directory.

1. **Planar training** (``train/``): SQKF for ``rounds`` rounds with the default config (``config.json``,
   ``metrics.csv``, ``qtables.npz``, ``checkpoint.npz``, ``learning_curve.png``, ``filter_trace.png``), and a
   greedy evaluation on 100 new planar layouts.
2. **A MuJoCo round** (the sim-to-real transfer, as the paper's real robots): the first layout of the
   evaluation stream of the paper's experiment (``analysis.evaluate.experiment_task``: one obstacle on the
   box's path), the ``realistic`` noise preset and, by default, the ``privileged`` state source (ground-truth box,
   obstacles and poses; ``--state sensed`` uses laser scans and dead reckoning instead, where today's controllers
   dock far less reliably after a push). The paper's threshold-keep policy plays the
   planar tables; the drive controllers of ``MujocoDecisionWorld`` carry out each decision (approach,
   synchronization, a push of ``seconds``; no hand placement), for at most ``decisions`` decisions or until
   the round ends.
3. **Outputs** of that round: ``mujoco.mcap`` (written as it goes and flushed after every decision; topics
   in ``analysis.io.mujoco_recording``), ``mujoco.mp4`` (the arena camera with an overlay of the time, the
   decision, each robot's location and phase, and the last reward), ``mujoco_trajectory.png`` (paper Fig. 3),
   ``mujoco_switching.png`` (paper Fig. 4), ``mujoco_odometry.png`` (true against dead-reckoned paths) and
   ``summary.json``; a printed table of where each file went and the round's outcome.

Bad options raise :class:`~sqkf.errors.ConfigError` before anything is written.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import asdict, dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from sqkf.atomic import atomic_write_text
from sqkf.errors import ConfigError

#: What ``main`` writes into the run directory, in the order the summary lists it.
OUTPUTS = (
    ("train/", "planar SQKF run: config.json, metrics.csv, qtables.npz, checkpoint.npz"),
    ("train/learning_curve.png", "learning curves: steps per round, success rate, filter error"),
    ("train/filter_trace.png", "the filter's local-reward estimate against the difference reward"),
    ("mujoco.mcap", "recording of the MuJoCo round (Foxglove schemas; `sqkf recording info`)"),
    ("mujoco.mp4", "video of the MuJoCo round: approach, synchronization and push of every decision"),
    ("mujoco_trajectory.png", "the box's path with each decision (paper Fig. 3)"),
    ("mujoco_switching.png", "each robot's pushing location per decision (paper Fig. 4)"),
    ("mujoco_odometry.png", "true against dead-reckoned robot paths"),
    ("summary.json", "the numbers printed here"),
)

CAMERAS = ("overhead", "tracking", "both")


@dataclass(frozen=True)
class DemoOptions:
    """Settings of ``sqkf demo`` (defaults: the README's run, a few minutes on 2 cores).

    Attributes:
        rounds: Planar training rounds (>= 1).
        decisions: Decisions of the MuJoCo round at most (1..20); it ends earlier at the goal or on a stall.
        seconds: Push duration of each decision step in the MuJoCo world [s], in [0.5, 120].
        seed: Seed of the training run and of the MuJoCo round (>= 0).
        width, height: Video frame size [px], even, 32..3840.
        fps: Video frames per second (1..60).
        speedup: The video plays this many times faster than simulated time (1..1000).
        camera: Arena camera of the video: overhead, tracking or both (side by side).
        threshold: Threshold-keep policy: choose anew when the last reward fell below this.
        state: World-state source of the MuJoCo round: sensed (laser scans and dead reckoning; the obstacle is
            unknown until a laser sees it) or privileged (ground truth).
    """

    rounds: int = 1000
    decisions: int = 5
    seconds: float = 4.0
    seed: int = 0
    width: int = 640
    height: int = 480
    fps: int = 10
    speedup: float = 10.0
    camera: str = "tracking"
    threshold: float = 0.0
    state: str = "privileged"

    def __post_init__(self) -> None:
        def integer(v: Any) -> bool:
            return isinstance(v, (int, np.integer)) and not isinstance(v, bool)

        def number(v: Any) -> bool:
            return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) and math.isfinite(v)

        if not integer(self.rounds) or self.rounds < 1:
            raise ConfigError(f"--rounds must be an integer >= 1, got {self.rounds!r}")
        if not integer(self.decisions) or not 1 <= self.decisions <= 20:
            raise ConfigError(f"--decisions must be an integer in 1..20, got {self.decisions!r}")
        if not number(self.seconds) or not 0.5 <= self.seconds <= 120:
            raise ConfigError(f"--seconds must lie in [0.5, 120], got {self.seconds!r}")
        if not integer(self.seed) or self.seed < 0:
            raise ConfigError(f"--seed must be an integer >= 0, got {self.seed!r}")
        for name, v in (("width", self.width), ("height", self.height)):
            if not integer(v) or v % 2 or not 32 <= v <= 3840:
                raise ConfigError(f"video {name} must be an even number of pixels in 32..3840, got {v!r}")
        if not integer(self.fps) or not 1 <= self.fps <= 60:
            raise ConfigError(f"--fps must be an integer in 1..60, got {self.fps!r}")
        if not number(self.speedup) or not 1 <= self.speedup <= 1000:
            raise ConfigError(f"--speedup must be a number in [1, 1000], got {self.speedup!r}")
        if self.camera not in CAMERAS:
            raise ConfigError(f"unknown camera {self.camera!r}; accepted: {', '.join(CAMERAS)}")
        if self.state not in ("sensed", "privileged"):
            raise ConfigError(f"unknown state source {self.state!r}; accepted: sensed, privileged")
        if not number(self.threshold):
            raise ConfigError(f"--threshold must be a finite number, got {self.threshold!r}")


# ------------------------------------------------------------------------------------------------ planar

def _train(out: Path, options: DemoOptions) -> tuple[Any, Path, dict[str, Any]]:
    """Train SQKF in the planar world into ``out/train``; returns (config, qtables.npz, numbers)."""
    from analysis.config import TrainConfig
    from analysis.evaluate import evaluate
    from analysis.train import train

    config = TrainConfig(rounds=options.rounds, seed=options.seed, checkpoint_every=max(1, options.rounds // 4))
    result = train(config, out / "train")
    qtables = out / "train" / "qtables.npz"
    scores = evaluate(qtables, rounds=100, config=config, threshold=options.threshold)
    return config, qtables, {"rounds": options.rounds, "train_wall_s": float(result.wall_time),
                             "last_rounds_success": float(np.mean(result.metrics["success"][-200:])),
                             "evaluation_100_layouts": scores}


# ------------------------------------------------------------------------------------------------ MuJoCo

class DemoRound:
    """One MuJoCo round of the threshold-keep policy, recorded and filmed inside its control steps.

    The recording is :class:`analysis.io.mujoco_recording.MujocoRoundRecorder`'s (shared with ``sqkf
    evaluate`` and ``sqkf train``); the video frames are taken in the same control-step hook.

    Args:
        world: A ``MujocoDecisionWorld``.
        policy: A ``ThresholdKeepPolicy`` (``act(state, last_reward)``, ``base`` the greedy tables).
        recorder: An open ``analysis.io.recording.Recorder``.
        views: An ``analysis.video.CameraViews`` of ``world.env``.
        frame_every: A video frame after every this many control steps.
        decisions: Decisions at most.
        verbose: Print one line per decision.
    """

    def __init__(self, world: Any, policy: Any, recorder: Any, views: Any, frame_every: int, decisions: int,
                 verbose: bool = False) -> None:
        from analysis.io.mujoco_recording import MujocoRoundRecorder

        self.world, self.policy, self.views = world, policy, views
        self.frame_every, self.decisions, self.verbose = int(frame_every), int(decisions), bool(verbose)
        self.names = tuple(world.spec.robot_names)
        self.faces = tuple(loc.face for loc in world.task.pushing_locations)
        self.recording = MujocoRoundRecorder(world, recorder, keep_paths=True)
        self.frames: list[np.ndarray] = []
        self.results: list[Any] = []
        self.kept: list[bool] = []
        self._caption: list[str] = []
        self._actions: tuple[int, ...] = ()

    @property
    def t(self) -> float:
        """Simulation time since the round's reset [s]."""
        return self.recording.t

    @property
    def steps(self) -> int:
        """Control steps so far."""
        return self.recording.control_steps

    def _on_control_step(self, _timestep: Any) -> None:
        """After the recorder's own work in the same hook: a video frame every `frame_every` control steps."""
        if self.steps % self.frame_every == 0:
            self.frames.append(self._frame())

    def _frame(self) -> np.ndarray:
        lines = [f"t = {self.t:5.1f} s   {self._caption[0]}"] if self._caption else [f"t = {self.t:5.1f} s"]
        for name, a, phase in zip(self.names, self._actions, self.recording.phases, strict=False):
            lines.append(f"{name}: location {a} ({self.faces[a]}), {phase}")
        lines += self._caption[1:]
        return self.views.frame(lines)

    def play(self, rng: np.random.Generator, layout: Any) -> None:
        """Reset the world to `layout` with `rng` and play the round; everything goes to the recorder."""
        state = self.world.reset(rng, layout)
        self.policy.reset()
        self.world.on_control_step = self._on_control_step  # the recorder calls it after its own work
        self.recording.start(state)
        self._actions = tuple(int(a) for a in self.world.env.task.episode_parameters["pushing_locations"])
        self._caption = [f"start, state {state}"]
        self.frames.append(self._frame())
        last, previous = None, None
        try:
            for k in range(self.decisions):
                decision = self.policy.act(state, last)
                actions = tuple(int(a) for a in decision.actions)
                kept = previous is not None and last is not None and last >= self.policy.threshold  # the paper's
                self.kept.append(kept)
                self.recording.decision(k, state, decision, self.policy.base, kept=kept)
                reward = "g of the last decision: " + ("n/a" if last is None else f"{last:+.3f}")
                how = "kept (threshold-keep)" if kept else "chosen anew"
                self._caption = [f"decision {k + 1}/{self.decisions}, state {state}, {how}", reward]
                self._actions = actions
                result = self.world.step(actions)
                self.results.append(result)
                self.recording.result(result)
                if self.verbose:
                    self._print_step(k, kept, actions, result)
                state, last, previous = result.state, float(result.reward), actions
                if result.terminated or result.truncated:
                    break
        finally:
            self.recording.stop()
        self._caption = [f"end: {len(self.results)} decisions, "
                         + ("goal reached" if self.success else "goal not reached"),
                         f"g of the last decision: {last:+.3f}"]
        self.frames.append(self._frame())

    @staticmethod
    def _print_step(k: int, kept: bool, actions: tuple[int, ...], result: Any) -> None:
        info = result.info
        c = info["approach_contacts"]
        movers = [d for d, m in zip(info["docked"], info["moved"], strict=True) if m]
        print(f"      decision {k + 1}: {'kept' if kept else 'chose'} {actions}, g = {result.reward:+.3f}, "
              f"{info['duration']:.1f} s simulated, {sum(movers)}/{len(movers)} moving robots docked, goal "
              f"{info['goal_distance']:.2f} m away, approach contacts robot-robot {c['robot_robot']}, robot-box "
              f"{c['robot_box']}, robot-obstacle {c['robot_obstacle']}", flush=True)

    # ---------------------------------------------------------------------------------------- outcome
    @property
    def success(self) -> bool:
        return bool(self.results and self.results[-1].info["success"])

    def outcome(self) -> dict[str, Any]:
        """The round's numbers: decisions, success, simulated time, contacts, switches, localization error."""
        contacts = {"robot_robot": 0, "robot_box": 0, "robot_obstacle": 0, "push_robot_robot": 0}
        for r in self.results:
            for kind in contacts:
                contacts[kind] += int(r.info["approach_contacts"][kind])
        acts = [tuple(r.info["actions"]) for r in self.results]
        last = self.results[-1].info
        return {"decisions": len(self.results), "success": self.success,
                "ended": "goal" if self.success else ("stall" if last["stalled"] else
                                                      "round cap" if self.results[-1].truncated else "decision cap"),
                "simulated_s": float(self.world.simulated_time),
                "decision_durations_s": [float(r.info["duration"]) for r in self.results],
                "joint_actions": [list(a) for a in acts], "kept": self.kept,
                "action_switches": int(sum(x != y for a, b in zip(acts, acts[1:]) for x, y in zip(a, b))),
                "rewards": [float(r.reward) for r in self.results],
                "approach_collisions": {k: contacts[k] for k in ("robot_robot", "robot_box", "robot_obstacle")},
                "push_robot_robot": contacts["push_robot_robot"],
                "approaches": int(sum(sum(r.info["moved"]) for r in self.results)),
                "approaches_docked": int(sum(sum(d and m for d, m in zip(r.info["docked"], r.info["moved"]))
                                             for r in self.results)),
                "box_collisions": int(sum(bool(r.info["collision"]) for r in self.results)),
                "goal_distance_m": {"start": float(np.hypot(*(np.asarray(self.world.layout.box_pose[:2])
                                                               - self.world.layout.goal))),
                                    "end": float(last["goal_distance"])},
                "localization_error_m": [float(v) for v in last["localization_error"]],
                "control_steps": self.steps, "frames": len(self.frames)}


def _figures(out: Path, rnd: DemoRound, layout: Any) -> None:
    """Fig. 3 and Fig. 4 of the round from its recording (box poses at the decisions), and the odometry figure."""
    from analysis import figures, figures_round

    recorded = figures_round.load_round(out / "mujoco.mcap")
    figures_round.trajectory(recorded, out / "mujoco_trajectory.png", title="MuJoCo world, planar SQKF tables")
    figures_round.action_history(recorded, out / "mujoco_switching.png",
                                 title="MuJoCo world: pushing location of each robot per decision (threshold-keep)")
    paths = rnd.recording
    figures.odometry_paths(np.array(paths.box_path)[:, :2], np.array(paths.true_paths)[:, :, :2],
                           np.array(paths.est_paths)[:, :, :2], rnd.names, layout.goal, layout.discs,
                           out / "mujoco_odometry.png",
                           title="MuJoCo world, realistic noise: true (solid) and dead-reckoned (dashed) paths")


def _mujoco(out: Path, config: Any, qtables: Path, options: DemoOptions) -> dict[str, Any]:
    import dataclasses

    from analysis.evaluate import experiment_task
    from analysis.io.recording import Recorder
    from analysis.video import CameraViews, frame_schedule, write_mp4
    from sqkf import GreedyPolicy, ThresholdKeepPolicy
    from tasks.layout import LayoutStream
    from tasks.mujoco.control.executor import ExecutorConfig
    from tasks.mujoco.decision_world import KEEP_TOLERANCE, MujocoDecisionWorld

    task = experiment_task(config.task)
    policy = ThresholdKeepPolicy(GreedyPolicy.from_file(str(qtables), task.spec), options.threshold)
    executor = dataclasses.replace(ExecutorConfig(keep_tolerance=KEEP_TOLERANCE), push_duration=float(options.seconds))
    world = MujocoDecisionWorld(task=task, preset="realistic", state=options.state, executor=executor)
    layout = LayoutStream(task, options.seed, "evaluation").take(1)[0]
    views = CameraViews(world.env, options.width, options.height, options.camera, None)
    frame_every = frame_schedule(options.fps, float(options.speedup), float(world.env.task.config.control_timestep))
    meta = {"demo": asdict(options), "train": config.to_dict(), "world": {
        "preset": "realistic", "state": options.state, "push_duration_s": float(options.seconds),
        "task": "analysis.evaluate.experiment_task (one obstacle on the path)"}}
    with Recorder(out / "mujoco.mcap", config=meta, seed=options.seed) as rec:
        rnd = DemoRound(world, policy, rec, views, frame_every, options.decisions, verbose=True)
        rnd.play(np.random.default_rng(options.seed), layout)
        counts = rec.counts
    write_mp4(rnd.frames, out / "mujoco.mp4", fps=options.fps)
    _figures(out, rnd, layout)
    return {**rnd.outcome(), "recording_messages": counts, "video": {
        "frames": len(rnd.frames), "width": options.width, "height": options.height, "fps": options.fps,
        "speedup": float(options.speedup), "camera": options.camera}}


# ------------------------------------------------------------------------------------------------ entry

def _print_summary(out: Path, planar: dict[str, Any], mujoco: dict[str, Any], wall: dict[str, float]) -> None:
    g = planar["evaluation_100_layouts"]["greedy"]
    c = mujoco["approach_collisions"]
    print(f"\nplanar world: {planar['rounds']} training rounds, success {planar['last_rounds_success']:.2f} "
          f"over the last {min(200, planar['rounds'])}; greedy on 100 new layouts {g['success_rate']:.2f}")
    reached = "goal reached" if mujoco["success"] else "goal not reached"
    print(f"MuJoCo world: {mujoco['decisions']} decisions, {reached}"
          f" (ended: {mujoco['ended']}), {mujoco['simulated_s']:.1f} s simulated; joint actions "
          + " ".join(str(tuple(a)) for a in mujoco["joint_actions"]))
    print(f"  box to goal {mujoco['goal_distance_m']['start']:.2f} m -> {mujoco['goal_distance_m']['end']:.2f} m; "
          f"approach collisions robot-robot {c['robot_robot']}, robot-box {c['robot_box']}, robot-obstacle "
          f"{c['robot_obstacle']}; {mujoco['approaches_docked']} of {mujoco['approaches']} approaches docked; "
          f"{mujoco['action_switches']} action switches; localization error "
          + ", ".join(f"{e:.2f}" for e in mujoco["localization_error_m"]) + " m")
    print(f"\nwrote {out}/ in {wall['total_s']:.0f} s (training {wall['train_s']:.0f} s, MuJoCo round, video and "
          f"figures {wall['mujoco_s']:.0f} s):")
    width = max(len(str(out / name)) for name, _ in OUTPUTS)
    for name, what in OUTPUTS:
        print(f"  {str(out / name):<{width}}  {what}")


def main(out: str | Path | None = None, rounds: int = 1000, seconds: float = 4.0, decisions: int = 5,
         seed: int = 0, size: tuple[int, int] = (640, 480), fps: int = 10, speedup: float = 10.0,
         camera: str = "tracking", threshold: float = 0.0, state: str = "privileged") -> int:
    """Run the demo into `out` (default ``runs/demo__<time>``); see the module docstring and :class:`DemoOptions`.

    Raises:
        ConfigError: A bad option, or `out` exists and is not empty (before anything is written).
    """
    options = DemoOptions(rounds=rounds, decisions=decisions, seconds=seconds, seed=seed, width=size[0],
                          height=size[1], fps=fps, speedup=speedup, camera=camera, threshold=threshold,
                          state=state)
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S")
    out = Path(out) if out else Path("runs") / f"demo__{stamp}"
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ConfigError(f"demo directory {str(out)!r} already exists and is not empty; choose another --out")
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    print(f"[1/2] planar world: training SQKF for {options.rounds} rounds", flush=True)
    config, qtables, planar = _train(out, options)
    t1 = time.perf_counter()
    print(f"[2/2] MuJoCo world: up to {options.decisions} decisions of the trained tables (threshold-keep), "
          f"carried out by the drive controllers; recording and filming", flush=True)
    mujoco = _mujoco(out, config, qtables, options)
    wall = {"train_s": t1 - t0, "mujoco_s": time.perf_counter() - t1, "total_s": time.perf_counter() - t0}
    summary = {"options": asdict(options), "planar": planar, "mujoco": mujoco, "wall": wall,
               "files": {name: what for name, what in OUTPUTS}}
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    _print_summary(out, planar, mujoco, wall)
    return 0


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid size {text!r} (accepted: WIDTHxHEIGHT, e.g. 640x480)") from None
    return w, h


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``demo`` to the ``sqkf`` parser's subparsers."""
    d = DemoOptions()
    p = subparsers.add_parser("demo", help="the main job: train briefly, let the robots carry out the tables in "
                              "physics, write a recording, a video and figures",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default=None, help="run directory (default: runs/demo__{time})")
    p.add_argument("--rounds", type=int, default=d.rounds, help=f"planar training rounds (default: {d.rounds})")
    p.add_argument("--decisions", type=int, default=d.decisions,
                   help=f"decisions of the MuJoCo round at most, 1..20 (default: {d.decisions})")
    p.add_argument("--seconds", type=float, default=d.seconds,
                   help=f"push duration of each MuJoCo decision step [s] (default: {d.seconds:g})")
    p.add_argument("--seed", type=int, default=d.seed, help=f"seed of training and round (default: {d.seed})")
    p.add_argument("--size", type=_size, default=(d.width, d.height), metavar="WxH",
                   help=f"video frame size in pixels, both even (default: {d.width}x{d.height})")
    p.add_argument("--fps", type=int, default=d.fps, help=f"video frames per second (default: {d.fps})")
    p.add_argument("--speedup", type=float, default=d.speedup,
                   help=f"video plays this many times faster than simulated time (default: {d.speedup:g})")
    p.add_argument("--camera", default=d.camera, help="video camera: overhead, tracking or both (default: tracking)")
    p.add_argument("--state", default=d.state, help="world-state source of the MuJoCo round: sensed (laser, dead "
                   "reckoning) or privileged (ground truth) (default: privileged)")
    p.add_argument("--threshold", type=float, default=d.threshold,
                   help=f"threshold-keep: choose anew when the last reward fell below this (default: {d.threshold:g})")
    p.set_defaults(func=lambda a: main(out=a.out, rounds=a.rounds, seconds=a.seconds, decisions=a.decisions,
                                       seed=a.seed, size=a.size, fps=a.fps, speedup=a.speedup, camera=a.camera,
                                       threshold=a.threshold, state=a.state))
    return p


def cli(argv: list[str] | None = None) -> int:
    """``python -m analysis.demo ...``: the same as ``sqkf demo ...`` with every option."""
    from analysis.subcommand import run_standalone

    return run_standalone("demo", register, argv)


if __name__ == "__main__":
    sys.exit(cli())
