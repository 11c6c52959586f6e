"""Offscreen videos: MP4 encoding through PyAV (FFmpeg's libraries ship in its wheel; no system ffmpeg), text
overlays and picture-in-picture on RGB frames, and the two frame sources of ``sqkf video``.

* :func:`planar_frames`: a 2-D top-down animation of a recorded round (:mod:`analysis.figures_round` reads
  it), the box moving smoothly between the poses of consecutive decisions.
* :class:`MujocoRound`: a decision-level round of ``MujocoDecisionWorld`` (the drive controllers approach,
  synchronize and push), rendered offscreen from the arena's ``overhead`` or ``tracking`` camera (or both
  side by side), optionally with a robot's onboard camera inset (:class:`CameraViews`). Frames are captured
  inside the control steps through :func:`attach_control_step_hook`.
* :class:`MujocoPush`: a scripted push without drive controllers, for quick previews: the robots are placed
  at the pushing locations of one joint action (from a run's tables or given) and drive straight ahead with
  constant wheel speeds.

Frames are ``(H, W, 3) uint8`` arrays; H.264 (yuv420p) needs H and W even.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from sqkf.atomic import atomic_open
from sqkf.errors import ConfigError

#: Views the MuJoCo videos render; "both" puts overhead and tracking side by side.
CAMERAS = ("overhead", "tracking", "both")


def write_mp4(frames: Iterable[np.ndarray], path: str | Path, fps: int = 30, *, progress: str | None = None,
              total: int | None = None) -> int:
    """Encode RGB uint8 frames of shape (H, W, 3) as H.264 MP4; returns the number of frames.

    H and W must be even (a yuv420p requirement). The file appears atomically when encoding is done.

    Args:
        frames: The frames, all of one size.
        path: The ``.mp4`` to write.
        fps: Frames per second of the video.
        progress: Show a progress bar with this description (None: no bar).
        total: Expected frame count, for the bar.
    """
    import av

    if progress is not None:
        from tqdm import tqdm

        frames = tqdm(frames, total=total, desc=progress, unit="frame")
    count = 0
    with atomic_open(path, "wb") as f:
        container = av.open(f, mode="w", format="mp4")
        stream = None
        for frame in frames:
            if stream is None:
                h, w = frame.shape[:2]
                if h % 2 or w % 2:
                    raise ValueError(f"frame size {w}x{h} must be even for yuv420p H.264")
                codec = "libx264" if "libx264" in av.codecs_available else "mpeg4"
                stream = container.add_stream(codec, rate=fps)
                stream.width, stream.height, stream.pix_fmt = w, h, "yuv420p"
                if codec == "libx264":
                    stream.options = {"crf": "23", "preset": "veryfast"}
            for packet in stream.encode(av.VideoFrame.from_ndarray(np.ascontiguousarray(frame), format="rgb24")):
                container.mux(packet)
            count += 1
        if stream is not None:
            for packet in stream.encode():
                container.mux(packet)
        container.close()
    return count


def check_frame_size(width: int, height: int) -> None:
    """Raise ConfigError unless width and height [px] are even and within 32..3840."""
    for name, v in (("width", width), ("height", height)):
        if not isinstance(v, (int, np.integer)) or v % 2 or not 32 <= v <= 3840:
            raise ConfigError(f"video {name} must be an even number of pixels in 32..3840 (H.264 yuv420p), got {v}")


# ------------------------------------------------------------------------------------------------ overlays

def _font(size: int) -> Any:
    """DejaVu Sans from matplotlib's own fonts (always installed with it), else PIL's default font."""
    import matplotlib
    from PIL import ImageFont

    path = Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSans.ttf"
    return ImageFont.truetype(str(path), size) if path.is_file() else ImageFont.load_default(size=size)


def overlay_text(frame: np.ndarray, lines: Sequence[str], *, corner: str = "top-left",
                 font_px: int | None = None) -> np.ndarray:
    """`frame` with `lines` of text on a translucent dark panel in one corner (a new array).

    Args:
        frame: (H, W, 3) uint8.
        lines: Text lines, top to bottom.
        corner: "top-left", "top-right", "bottom-left" or "bottom-right".
        font_px: Font height [px] (default: H / 32, at least 9).
    """
    from PIL import Image, ImageDraw

    if corner not in ("top-left", "top-right", "bottom-left", "bottom-right"):
        raise ConfigError(f"corner must be top-left, top-right, bottom-left or bottom-right, got {corner!r}")
    if not lines:
        return frame.copy()
    h, w = frame.shape[:2]
    font = _font(font_px or max(9, h // 32))
    image = Image.fromarray(frame).convert("RGBA")
    panel = Image.new("RGBA", image.size, (0, 0, 0, 0))
    draw = ImageDraw.Draw(panel)
    text = "\n".join(lines)
    x0, y0, x1, y1 = draw.multiline_textbbox((0, 0), text, font=font, spacing=2)
    pad = 4
    bw, bh = x1 - x0 + 2 * pad, y1 - y0 + 2 * pad
    left = pad if corner.endswith("left") else w - bw - pad
    top = pad if corner.startswith("top") else h - bh - pad
    draw.rectangle((left, top, left + bw, top + bh), fill=(0, 0, 0, 150))
    draw.multiline_text((left + pad - x0, top + pad - y0), text, font=font, fill=(255, 255, 255, 255), spacing=2)
    return np.asarray(Image.alpha_composite(image, panel).convert("RGB"))


def picture_in_picture(frame: np.ndarray, inset: np.ndarray, *, corner: str = "bottom-right",
                       border: int = 2) -> np.ndarray:
    """`frame` with `inset` pasted into a corner, framed by a white border (a new array).

    Raises:
        ConfigError: The inset (with its border) is larger than the frame, or an unknown corner.
    """
    if corner not in ("top-left", "top-right", "bottom-left", "bottom-right"):
        raise ConfigError(f"corner must be top-left, top-right, bottom-left or bottom-right, got {corner!r}")
    h, w = frame.shape[:2]
    ih, iw = inset.shape[:2]
    if ih + 2 * border > h or iw + 2 * border > w:
        raise ConfigError(f"inset {iw}x{ih} does not fit into a {w}x{h} frame")
    out = frame.copy()
    top = border if corner.startswith("top") else h - ih - border
    left = border if corner.endswith("left") else w - iw - border
    out[max(0, top - border):top + ih + border, max(0, left - border):left + iw + border] = 255
    out[top:top + ih, left:left + iw] = inset[..., :3]
    return out


# ------------------------------------------------------------------------------------ planar animation

def planar_frame_count(n_decisions: int, frames_per_step: int) -> int:
    """Frames :func:`planar_frames` yields: one at the start, `frames_per_step` per decision step."""
    return 1 + n_decisions * frames_per_step


def _interpolate(a: np.ndarray, b: np.ndarray, s: float) -> np.ndarray:
    dyaw = math.remainder(float(b[2] - a[2]), 2 * math.pi)
    return np.array([a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]), a[2] + s * dyaw])


def planar_frames(rnd: Any, width: int = 640, height: int = 640, frames_per_step: int = 4) -> Iterator[np.ndarray]:
    """Top-down animation of a recorded round, (height, width, 3) uint8 frames.

    Each decision step k moves the box from pose k to pose k+1 over `frames_per_step` frames, with arrows at
    the locations the robots chose at step k and an overlay of the step, each robot's location and g.

    Args:
        rnd: A :class:`~analysis.figures_round.RecordedRound`.
        width, height: Frame size [px] (even).
        frames_per_step: Frames per decision step (>= 1).
    """
    import matplotlib.pyplot as plt

    from analysis.figures_round import draw_box, draw_scene

    check_frame_size(width, height)
    if frames_per_step < 1:
        raise ConfigError(f"frames_per_step must be >= 1, got {frames_per_step}")
    dpi = 100
    fig = plt.figure(figsize=(width / dpi, height / dpi), dpi=dpi)
    ax = fig.add_axes((0.07, 0.06, 0.9, 0.9))
    draw_scene(ax, rnd)
    poses, k_steps = rnd.box_poses, len(rnd.actions)
    ax.plot(poses[:, 0], poses[:, 1], color="0.75", lw=0.8, ls="--")
    try:
        for k in range(-1, k_steps):
            for j in range(1 if k < 0 else frames_per_step):
                pose = poses[0] if k < 0 else _interpolate(poses[k], poses[k + 1], (j + 1) / frames_per_step)
                before = (len(ax.patches), len(ax.texts))
                draw_box(ax, rnd, pose, None if k < 0 else rnd.actions[k], "tab:brown", fill=True)
                fig.canvas.draw()
                frame = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
                for artist in ax.patches[before[0]:] + ax.texts[before[1]:]:
                    artist.remove()
                yield overlay_text(frame, _planar_caption(rnd, k), corner="top-right")
    finally:
        plt.close(fig)


def _planar_caption(rnd: Any, k: int) -> list[str]:
    if k < 0:
        return [f"start: {len(rnd.actions)} decisions follow"]
    lines = [f"decision {k + 1}/{len(rnd.actions)}  t = {rnd.decision_t[k]:.1f} s"]
    for name, a in zip(rnd.robot_names, rnd.actions[k], strict=True):
        lines.append(f"{name}: {int(a)} {rnd.faces[a] if a < len(rnd.faces) else ''}")
    g = rnd.rewards[k]
    lines.append(f"g = {g:+.3f}" if np.isfinite(g) else "g = n/a")
    return lines


# -------------------------------------------------------------------------------------- MuJoCo push

def check_joint_action(spec: Any, actions: Sequence[int]) -> tuple[int, ...]:
    """`actions` as a tuple of ints, checked against `spec` (one location per robot from Λ_i, none shared
    outside Ω).

    Raises:
        ConfigError: The joint action does not fit `spec`.
    """
    chosen = tuple(int(a) for a in actions)
    if len(chosen) != spec.n_robots or any(a not in spec.action_sets[i] for i, a in enumerate(chosen)):
        raise ConfigError(f"actions must give one pushing location per robot ({spec.n_robots}) from "
                          f"{list(spec.action_sets[0])}, got {list(chosen)}")
    busy = [a for a in chosen if a not in spec.omega]
    if len(busy) != len(set(busy)):
        raise ConfigError(f"two robots at one pushing location in {list(chosen)}; Ω is empty")
    return chosen


class CameraViews:
    """Offscreen frames of a MuJoCo physics: an arena camera (or two side by side), an optional onboard inset,
    and a caption.

    Args:
        env: The dm_control environment; its current ``physics`` is read at every frame (a reset may
            replace it).
        width, height: Frame size [px] (even); with camera "both" each view is width/2 wide.
        camera: "overhead", "tracking" or "both".
        pip: A robot name whose onboard camera (``<robot>/onboard``) is inset at a quarter of the frame, or None.
    """

    def __init__(self, env: Any, width: int, height: int, camera: str, pip: str | None) -> None:
        check_frame_size(width, height)
        if camera not in CAMERAS:
            raise ConfigError(f"unknown camera {camera!r}; accepted: {', '.join(CAMERAS)}")
        self.env, self.width, self.height, self.camera, self.pip = env, width, height, camera, pip

    def _view(self, camera: str, width: int) -> np.ndarray:
        return self.env.physics.render(self.height, width, camera_id=camera)

    def frame(self, caption: Sequence[str]) -> np.ndarray:
        """Render the views now and draw `caption` in the top-left corner; (height, width, 3) uint8."""
        if self.camera == "both":
            half = self.width // 2
            frame = np.concatenate([self._view("overhead", half), self._view("tracking", self.width - half)], 1)
        else:
            frame = self._view(self.camera, self.width)
        if self.pip is not None:
            ih, iw = self.height // 4 // 2 * 2, self.width // 4 // 2 * 2
            frame = picture_in_picture(frame, self.env.physics.render(ih, iw, camera_id=f"{self.pip}/onboard"))
        return overlay_text(np.ascontiguousarray(frame), caption)


class PushEpisode(NamedTuple):
    """What :class:`MujocoPush` set up: the joint action, its state and the frame schedule.

    Attributes:
        state: The discrete world state at the start.
        actions: The pushing location of each robot (world order).
        robot_names: Robot names in world order.
        control_steps: Control steps the episode runs (unless the box reaches the goal first).
        frame_every: A frame after every this many control steps.
        frames: Frames the episode yields when it runs to the end.
        control_dt: Control timestep [s].
    """

    state: int
    actions: tuple[int, ...]
    robot_names: tuple[str, ...]
    control_steps: int
    frame_every: int
    frames: int
    control_dt: float


class MujocoPush:
    """A scripted push in the MuJoCo world, rendered offscreen.

    Args:
        seed: Seed of the environment (layout, noise).
        seconds: Simulated duration [s], 0 < seconds <= 120.
        fps: Frames per second of the video; a frame is captured every max(1, round(1 / (fps · dt))) control
            steps of dt [s], so the video plays in real time when fps <= 1/dt.
        width, height: Frame size [px] (even); with camera "both" each view is width/2 wide.
        camera: "overhead", "tracking" or "both".
        pip: A robot name whose onboard camera is inset (a quarter of the frame), or None.
        qtables: A ``qtables.npz`` (or a run directory holding one) whose greedy choice gives the joint action.
        actions: The joint action instead of `qtables` (world robot order).
        preset: Sensor-noise preset of the environment.

    Raises:
        ConfigError: Bad sizes, duration, fps, camera or robot name, neither or both of `qtables` and
            `actions`, or a joint action the world does not accept.
    """

    def __init__(self, *, seed: int = 0, seconds: float = 4.0, fps: int = 10, width: int = 640, height: int = 480,
                 camera: str = "tracking", pip: str | None = None, qtables: str | Path | None = None,
                 actions: Sequence[int] | None = None, preset: str = "realistic") -> None:
        check_frame_size(width, height)
        if not (isinstance(seconds, (int, float)) and math.isfinite(seconds) and 0 < seconds <= 120):
            raise ConfigError(f"seconds must lie in (0, 120], got {seconds!r}")
        if not (isinstance(fps, int) and 1 <= fps <= 60):
            raise ConfigError(f"fps must be an integer in 1..60, got {fps!r}")
        if camera not in CAMERAS:
            raise ConfigError(f"unknown camera {camera!r}; accepted: {', '.join(CAMERAS)}")
        if (qtables is None) == (actions is None):
            raise ConfigError("give exactly one of qtables (a run's tables) and actions (a joint action)")
        from tasks.box_task import BoxPushingTask
        from tasks.mujoco import make_env

        spec = BoxPushingTask().spec  # the default task, which make_env builds: check before any physics
        names = tuple(spec.robot_names)
        if pip is not None and pip not in names:
            raise ConfigError(f"unknown robot {pip!r} for the inset; accepted: {', '.join(names)}")
        if actions is not None:
            self._choose(spec, 0, None, actions)
        self.env = make_env(preset=preset, seed=seed)
        self.env.reset()
        task, physics = self.env.task, self.env.physics
        spec = task.config.definition.spec
        box = task.box_pose(physics)
        obstacles = [(x, y, r) for _, x, y, r in task.episode_parameters["obstacles"]]
        state = int(task.config.definition.encoding.encode_world(box, task.goal, obstacles))  # the task's own
        chosen = self._choose(spec, state, qtables, actions)
        task.place(physics, robots=[task.pushing_pose(box, i, a) for i, a in enumerate(chosen)])
        physics.forward()
        dt = float(task.config.control_timestep)
        steps = max(1, int(round(seconds / dt)))
        every = max(1, int(round(1.0 / (fps * dt))))
        self.episode = PushEpisode(state, chosen, names, steps, every, math.ceil(steps / every), dt)
        self.views = CameraViews(self.env, width, height, camera, pip)
        self.faces = tuple(loc.face for loc in task.config.definition.pushing_locations)
        # Wheel speed for 0.4 m/s with each robot's own wheel radius, within its actuator range [rad/s].
        self._speeds = [np.full(2, min(0.4 / float(np.mean(rb.wheel_radii)), rb.max_wheel_speed))
                        for rb in task.robots]

    @staticmethod
    def _choose(spec: Any, state: int, qtables: str | Path | None, actions: Sequence[int] | None) -> tuple[int, ...]:
        if actions is not None:
            return check_joint_action(spec, actions)
        from sqkf import GreedyPolicy

        path = Path(qtables) / "qtables.npz" if Path(qtables).is_dir() else Path(qtables)
        if not path.is_file():
            raise ConfigError(f"no Q-table file at {str(path)!r}; pass a run directory or a qtables.npz file")
        return tuple(int(a) for a in GreedyPolicy.from_file(str(path), spec).act(state).actions)

    def frames(self) -> Iterator[np.ndarray]:
        """Run the episode and yield a frame after every ``frame_every`` control steps (from step 0 on)."""
        ep = self.episode
        actions = ", ".join(f"{n} {a} {self.faces[a]}" for n, a in zip(ep.robot_names, ep.actions, strict=True))
        total = last = 0.0
        for k in range(ep.control_steps):
            if k % ep.frame_every == 0:
                yield self.views.frame([f"t = {k * ep.control_dt:.1f} s   decision 1 (scripted push), state {ep.state}",
                                        actions, f"reward: last step {last:+.3f}, total {total:+.3f}"])
            ts = self.env.step(self._speeds)
            last = float(np.ravel(ts.reward)[0]) if ts.reward is not None else 0.0  # the team's reward
            total += last
            if ts.last():
                return


# ------------------------------------------------------------------------------- MuJoCo decision round

def frame_schedule(fps: int, speedup: float, control_dt: float) -> int:
    """Control steps between frames so that the video plays `speedup` times faster than simulation at `fps`.

    Raises:
        ConfigError: fps outside 1..60 or speedup not a finite number in [1, 1000].
    """
    if not (isinstance(fps, int) and 1 <= fps <= 60):
        raise ConfigError(f"fps must be an integer in 1..60, got {fps!r}")
    if not (isinstance(speedup, (int, float)) and math.isfinite(speedup) and 1 <= speedup <= 1000):
        raise ConfigError(f"speedup must be a number in [1, 1000], got {speedup!r}")
    return max(1, int(round(speedup / (fps * control_dt))))


def attach_control_step_hook(world: Any, hook: Any) -> None:
    """Call ``hook(timestep)`` after every control step of a ``MujocoDecisionWorld``'s decision steps.

    Uses the world's public ``on_control_step`` attribute when it has one; otherwise wraps the world
    instance's ``_on_control_step`` (the method its ``step`` calls after each control step), leaving the
    class and other instances alone.

    Raises:
        ConfigError: The world offers neither.
    """
    if hasattr(world, "on_control_step"):
        world.on_control_step = hook
        return
    inner = getattr(world, "_on_control_step", None)
    if inner is None:
        raise ConfigError(f"{type(world).__name__} has no control-step hook; accepted: a MujocoDecisionWorld")

    def wrapped(timestep: Any, *args: Any, **kwargs: Any) -> None:
        inner(timestep, *args, **kwargs)
        hook(timestep)

    world._on_control_step = wrapped


class MujocoRound:
    """A decision-level round of a ``MujocoDecisionWorld``, rendered offscreen while the drive controllers
    approach, synchronize and push.

    A frame is captured at the reset and after every `frame_every` control steps (counted over the whole
    round; :func:`frame_schedule`), so a round of C control steps yields 1 + C // frame_every frames.

    Args:
        world: A ``tasks.mujoco.decision_world.MujocoDecisionWorld``.
        player: Chooses the joint action: ``act(state) -> Decision`` (a ``GreedyPolicy``), or a fixed joint
            action (a sequence of ints, world robot order) taken at every decision.
        rng: The round's generator (layout, physics randomization, noise).
        max_decisions: Stop after this many decision steps even if the round goes on (>= 1).
        fps, speedup: Video frame rate and how much faster than simulated time it plays.
        width, height, camera, pip: As :class:`CameraViews`.

    Raises:
        ConfigError: Bad sizes, camera, robot name, fps, speedup or decision cap (before any physics).
    """

    def __init__(self, world: Any, player: Any, rng: np.random.Generator, *, max_decisions: int = 5, fps: int = 10,
                 speedup: float = 10.0, width: int = 640, height: int = 480, camera: str = "tracking",
                 pip: str | None = None) -> None:
        names = tuple(world.spec.robot_names)
        if pip is not None and pip not in names:
            raise ConfigError(f"unknown robot {pip!r} for the inset; accepted: {', '.join(names)}")
        if not (isinstance(max_decisions, int) and max_decisions >= 1):
            raise ConfigError(f"max_decisions must be an integer >= 1, got {max_decisions!r}")
        self.views = CameraViews(world.env, width, height, camera, pip)
        self.dt = float(world.env.task.config.control_timestep)
        self.frame_every = frame_schedule(fps, speedup, self.dt)
        self.world, self.player, self.rng, self.max_decisions, self.names = world, player, rng, max_decisions, names
        self.faces = tuple(loc.face for loc in world.task.pushing_locations)
        self.control_steps = 0
        self.results: list[Any] = []
        self._caption: list[str] = []

    def _act(self, state: int) -> tuple[int, ...]:
        if hasattr(self.player, "act"):
            return tuple(int(a) for a in self.player.act(state).actions)
        return tuple(int(a) for a in self.player)

    def _on_control_step(self, _timestep: Any) -> None:
        self.control_steps += 1
        if self.control_steps % self.frame_every == 0:
            t = self.control_steps * self.dt
            self._pending.append(self.views.frame([f"t = {t:.1f} s  {self._caption[0]}", *self._caption[1:]]))

    def frames(self) -> Iterator[np.ndarray]:
        """Play the round; yield its frames (those of a decision step once that step has ended)."""
        state = self.world.reset(self.rng)
        attach_control_step_hook(self.world, self._on_control_step)
        self._pending: list[np.ndarray] = []
        yield self.views.frame([f"t = 0.0 s  start, state {state}"])
        last_g = None
        for k in range(self.max_decisions):
            actions = self._act(state)
            chosen = ", ".join(f"{n} {a} {self.faces[a]}" for n, a in zip(self.names, actions, strict=True))
            reward = "g of the last step: " + ("n/a" if last_g is None else f"{last_g:+.3f}")
            self._caption = [f"decision {k + 1}, state {state}", chosen, reward]
            result = self.world.step(actions)
            self.results.append(result)
            yield from self._pending
            self._pending = []
            state, last_g = result.state, float(result.reward)
            if result.terminated or result.truncated:
                return
