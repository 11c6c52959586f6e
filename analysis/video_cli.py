"""`sqkf video`: render an episode offscreen to MP4 (PyAV; no system ffmpeg), with a progress bar.

Sources:

* ``sqkf video ROUND.mcap``: a 2-D top-down animation of a recorded round.
* ``sqkf video RUN_DIR`` (``--world planar``, the default): play one greedy round with the run's tables in
  the planar world (``--learn``: the run's learner plays on from its checkpoint and learns), record it to
  ``OUT.mcap`` beside the video, and animate it.
* ``sqkf video RUN_DIR --world mujoco`` or ``sqkf video --world mujoco --actions 0,3,1``: a decision-level
  round of the MuJoCo world (``--decisions`` steps at most; the run's greedy tables, or one joint action at
  every decision) from the arena's ``overhead`` or ``tracking`` camera (``--camera both``: side by side),
  optionally with a robot's onboard camera inset (``--pip ROBOT``), playing ``--speedup`` times faster than
  simulated time. ``--scripted``: a quick push without drive controllers (:class:`analysis.video.MujocoPush`).

Every frame carries an overlay of the decision step, each robot's pushing location and the reward. Bad
input raises :class:`~sqkf.errors.ConfigError`, which ``sqkf`` prints in one line before exiting with 2;
nothing is written then (the MP4 appears atomically when encoding is done).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sqkf.errors import ConfigError

WORLDS = ("planar", "mujoco")


def _parse_actions(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid actions {text!r} (accepted: comma-separated pushing "
                                         "locations in world robot order, e.g. 0,3,1)") from None


def _parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid size {text!r} (accepted: WIDTHxHEIGHT, e.g. 640x480)") from None
    return w, h


def _checked_out(args: argparse.Namespace, default: Path) -> Path:
    out = Path(args.out) if args.out else default
    if out.suffix.lower() != ".mp4":
        raise ConfigError(f"--out must be an .mp4 file, got {str(out)!r}")
    return out


class _KeepLast:
    """Pass frames through, keeping the last one (for ``--still``)."""

    def __init__(self, frames):
        self.frames, self.last = frames, None

    def __iter__(self):
        for frame in self.frames:
            self.last = frame
            yield frame


def _write_still(frame, path: Path) -> None:
    from analysis.io.recording import encode_png
    from sqkf.atomic import atomic_open

    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(path, "wb") as f:
        f.write(encode_png(frame))


def _mujoco_round(source: Path | None, args: argparse.Namespace, width: int, height: int):
    """The decision-level MuJoCo round of `source`'s tables (greedy) or of a fixed ``--actions``.

    A MuJoCo run's world settings come from its config; a planar run's tables play in the MuJoCo world of
    the same task definition (the sim-to-real transfer) with the default MuJoCo settings.
    """
    import numpy as np

    from analysis.config import MujocoSettings
    from analysis.factory import build_mujoco_world
    from analysis.video import CAMERAS, MujocoRound, check_frame_size, check_joint_action, frame_schedule
    from tasks.box_task import BoxPushingTask

    check_frame_size(width, height)
    frame_schedule(args.fps, args.speedup, 0.1)  # checks fps and speedup before any physics
    if args.camera not in CAMERAS:
        raise ConfigError(f"unknown camera {args.camera!r}; accepted: {', '.join(CAMERAS)}")
    if source is not None:
        from analysis.train import load_run_config

        config = load_run_config(source, action="render")
        if not (source / "qtables.npz").is_file():
            raise ConfigError(f"{str(source)!r} holds no qtables.npz: is the run complete?")
        task, settings = config.task, config.mujoco if config.world == "mujoco" else MujocoSettings()
    else:
        task, settings = BoxPushingTask(), MujocoSettings()
        check_joint_action(task.spec, args.actions)
    world = build_mujoco_world(task, settings)
    if source is not None:
        from sqkf import GreedyPolicy

        player = GreedyPolicy.from_file(str(source / "qtables.npz"), world.spec)
    else:
        player = args.actions
    return MujocoRound(world, player, np.random.default_rng(args.seed), max_decisions=args.decisions,
                       fps=args.fps, speedup=args.speedup, width=width, height=height, camera=args.camera,
                       pip=args.pip)


def cmd_video(args: argparse.Namespace) -> int:
    """Render the source to MP4; print the file, its frame count, size and fps."""
    from analysis.video import MujocoPush, check_frame_size, planar_frame_count, planar_frames, write_mp4

    width, height = args.size
    check_frame_size(width, height)
    if not 1 <= args.fps <= 60:
        raise ConfigError(f"--fps must lie in 1..60, got {args.fps}")
    source = Path(args.source) if args.source else None
    if source is not None and not source.exists():
        raise ConfigError(f"no run directory or recording at {args.source!r}")
    bar = None if args.no_progress else "video"
    if args.still is not None and Path(args.still).suffix.lower() != ".png":
        raise ConfigError(f"--still must be a .png file, got {args.still!r}")
    if args.world == "mujoco":
        if source is not None and source.suffix == ".mcap":
            raise ConfigError("--world mujoco renders from a run's tables or --actions, not from a recording")
        if (source is None) == (args.actions is None):
            raise ConfigError("--world mujoco needs exactly one of RUN_DIR (its tables) and --actions")
        out = _checked_out(args, (source if source else Path("runs") / "videos") / "video_mujoco.mp4")
        if args.scripted:
            push = MujocoPush(seed=args.seed, seconds=args.seconds, fps=args.fps, width=width, height=height,
                              camera=args.camera, pip=args.pip, qtables=source, actions=args.actions)
            out.parent.mkdir(parents=True, exist_ok=True)
            frames = _KeepLast(push.frames())
            n = write_mp4(frames, out, fps=args.fps, progress=bar, total=push.episode.frames)
            detail = f"scripted push, joint action {push.episode.actions} in state {push.episode.state}"
        else:
            rnd = _mujoco_round(source, args, width, height)
            out.parent.mkdir(parents=True, exist_ok=True)
            frames = _KeepLast(rnd.frames())
            n = write_mp4(frames, out, fps=args.fps, progress=bar)
            took = ", ".join(str(tuple(r.info["actions"])) for r in rnd.results)
            detail = (f"{len(rnd.results)} decisions, {rnd.control_steps} control steps, a frame every "
                      f"{rnd.frame_every}; joint actions {took}")
    else:
        if args.actions is not None or args.pip is not None:
            raise ConfigError("--actions and --pip apply to --world mujoco only")
        if args.learn and (source is None or not source.is_dir()):
            raise ConfigError("--learn continues a run's learner: pass a run directory")
        if args.frames_per_step < 1:
            raise ConfigError(f"--frames-per-step must be >= 1, got {args.frames_per_step}")
        if source is None:
            raise ConfigError("the planar world renders a recording (.mcap) or a run directory; pass SOURCE")
        from analysis.figures_round import load_round

        if source.is_dir():
            out = _checked_out(args, source / "video_planar.mp4")
            from analysis.io.planar_recording import record_run_round

            recording = record_run_round(source, out.with_suffix(".mcap"), args.seed, args.learn)
        else:
            out = _checked_out(args, source.with_suffix(".mp4"))
            recording = source
        rnd = load_round(recording)
        out.parent.mkdir(parents=True, exist_ok=True)
        frames = _KeepLast(planar_frames(rnd, width, height, args.frames_per_step))
        n = write_mp4(frames, out, fps=args.fps, progress=bar,
                      total=planar_frame_count(len(rnd.actions), args.frames_per_step))
        detail = f"{len(rnd.actions)} decisions from {recording}"
    print(f"wrote {out}: {n} frames, {width}x{height}, {args.fps} fps ({detail})")
    if args.still is not None and frames.last is not None:
        _write_still(frames.last, Path(args.still))
        print(f"wrote {args.still} (the last frame)")
    return 0


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``video`` to the ``sqkf`` parser's subparsers."""
    p = subparsers.add_parser("video", help="render an episode offscreen to MP4",
                              description="Render a recorded round, a run's tables played in the planar "
                              "world, or a MuJoCo episode offscreen to MP4, with overlays of the decision "
                              "step, each robot's pushing location and the reward.")
    p.add_argument("source", nargs="?", default=None,
                   help="a round's .mcap recording, or a run directory (its qtables.npz)")
    p.add_argument("--world", choices=WORLDS, default="planar",
                   help="planar: 2-D top-down animation; mujoco: offscreen camera renders (default: planar)")
    p.add_argument("--out", "-o", default=None, help="the .mp4 (default: beside the source)")
    p.add_argument("--size", type=_parse_size, default=(640, 480), metavar="WxH",
                   help="frame size in pixels, both even (default: 640x480)")
    p.add_argument("--fps", type=int, default=10, help="frames per second (default: 10)")
    p.add_argument("--seed", type=int, default=0, help="seed of the round's layout and noise (default: 0)")
    p.add_argument("--frames-per-step", type=int, default=4,
                   help="planar: frames per decision step, the box moving between them (default: 4)")
    p.add_argument("--learn", action="store_true",
                   help="planar run: the run's learner plays on from its checkpoint and learns (its filters are "
                   "recorded on /filter) instead of the greedy policy of its tables")
    p.add_argument("--camera", choices=("overhead", "tracking", "both"), default="tracking",
                   help="mujoco: the arena camera, or both side by side (default: tracking)")
    p.add_argument("--pip", default=None, metavar="ROBOT", help="mujoco: inset this robot's onboard camera")
    p.add_argument("--decisions", type=int, default=5,
                   help="mujoco: stop after this many decision steps (default: 5)")
    p.add_argument("--speedup", type=float, default=10.0,
                   help="mujoco: the video plays this many times faster than simulated time (default: 10)")
    p.add_argument("--actions", type=_parse_actions, default=None, metavar="A1,A2,A3",
                   help="mujoco: a joint action (world robot order) taken at every decision instead of a run's "
                   "greedy tables")
    p.add_argument("--scripted", action="store_true",
                   help="mujoco: a quick scripted push instead of the drive controllers: the robots are placed at "
                   "the first joint action and drive straight for --seconds, one frame per control step at most")
    p.add_argument("--seconds", type=float, default=4.0, help="mujoco --scripted: simulated seconds (default: 4)")
    p.add_argument("--still", default=None, metavar="PNG", help="also write the last frame as a PNG")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_video)
    return p


def main(argv: list[str] | None = None) -> int:
    """``python -m analysis.video_cli ...``: the same as ``sqkf video ...``."""
    from analysis.subcommand import run_standalone

    return run_standalone("video", register, argv)


if __name__ == "__main__":
    sys.exit(main())
