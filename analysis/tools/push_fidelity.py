"""Pushes in the MuJoCo world against the planar world's: do the robots keep their places on their faces?

    python -m analysis.tools.push_fidelity --layouts 20 --steps 3 --seed 301 [--guard]

Each layout starts a round of ``MujocoDecisionWorld`` (``realistic`` preset, ``privileged`` state, so the
robots drive on exact poses) from layout k of the seed's evaluation stream, the one planar seed k gives, and
runs ``--steps`` decision steps of random distinct joint actions drawn from the seed (or fewer, where the
round ends). For each robot that pushed it records, from the simulator's true poses, where it stood relative
to its pushing pose (``BoxPushingTask.pushing_pose`` of the box's true pose) when its push began and when the
step ended: its *slide* along the face (to its location's left [m]), its distance along the face's normal,
and its *yaw* relative to the face's inward normal; whether its push ended early and why
(``PushController.lost``), and whether it kept its location and yet moved (a re-approach). For each step it
records the box's displacement and rotation, and the planar world's for the same start and joint action
(``PlanarWorld.reset_to``, as ``analysis.transfer``'s reward gap; steps whose start the planar world rejects,
the box touching an obstacle or a wall, have no planar columns). ``--guard`` runs the pushes with
``ExecutorConfig.push_guard`` (a robot that loses its face stops).

It prints the distributions and writes one CSV row per push with ``--out``.
"""

from __future__ import annotations

import csv
import io
import math
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from analysis.subcommand import OneLineParser
from sqkf.atomic import atomic_write_text
from sqkf.errors import ConfigError

__all__ = ["PushRecord", "measure_pushes", "summary_lines", "main"]


@dataclass
class PushRecord:
    """One robot's push in one decision step. Lengths [m], angles [rad]."""

    layout: int
    step: int
    robot: int
    location: int
    kept: bool
    moved: bool
    lost: str
    start_slide: float
    start_yaw: float
    end_slide: float
    end_normal: float
    end_yaw: float
    box_dx: float
    box_dy: float
    box_rotation: float
    planar_dx: float
    planar_dy: float
    planar_rotation: float


def _relative(task, box, robot: int, location: int, pose) -> tuple[float, float, float]:
    """(slide to the location's left [m], offset along the push direction [m], yaw to the face normal [rad])
    of true pose ``pose`` against the pushing pose for box pose ``box``."""
    tx, ty, tyaw = task.pushing_pose(box, robot, location)
    c, s = math.cos(tyaw), math.sin(tyaw)
    dx, dy = float(pose[0]) - tx, float(pose[1]) - ty
    return -s * dx + c * dy, c * dx + s * dy, math.remainder(float(pose[2]) - tyaw, 2 * math.pi)


def _planar_motion(planar, start, actions, box0) -> tuple[float, float, float]:
    """The planar world's box displacement (dx, dy [m]) and rotation [rad] from ``start``; NaN where the planar
    world rejects the start."""
    try:
        planar.reset_to(start, np.random.default_rng(0))
    except ConfigError:  # the box touches an obstacle or a wall: no planar start from here
        return math.nan, math.nan, math.nan
    planar.step(actions)
    end = planar.box_pose
    return end[0] - box0[0], end[1] - box0[1], math.remainder(end[2] - box0[2], 2 * math.pi)


def _one_step(world, planar, layout, rng, k: int, j: int, previous) -> tuple[list[PushRecord], bool, list]:
    """Run decision step j of layout k with a random joint action; its push records, whether the round ended,
    and where the robots pushed."""
    from tasks.layout import Layout

    env = world.env
    task = env.task
    actions = tuple(int(a) for a in rng.choice(6, size=world.spec.n_robots, replace=False))
    box0 = np.array(world.box_pose)
    at_start: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def on_step(_timestep) -> None:
        started = world.executor.sync.started
        if any(started[i] and i not in at_start for i in range(len(started))):
            poses, box = task.true_poses(env.physics), task.box_pose(env.physics)
            for i in np.flatnonzero(started):
                at_start.setdefault(int(i), (poses[i].copy(), box.copy()))

    world.on_control_step = on_step
    try:
        result = world.step(actions)
    finally:
        world.on_control_step = None
    box1 = np.array(world.box_pose)
    poses = task.true_poses(env.physics)
    planar_motion = _planar_motion(planar, Layout(tuple(box0), layout.goal, layout.obstacles), actions, box0)
    info = result.info
    records = []
    for i in sorted(at_start):
        loc = int(info["pushed_at"][i])
        start = _relative(task, at_start[i][1], i, loc, at_start[i][0])
        end = _relative(task, box1, i, loc, poses[i])
        lost = world.executor.pushes[i].lost if world.executor.pushes else None
        records.append(PushRecord(
            layout=k, step=j, robot=i, location=loc, kept=previous is not None and actions[i] == int(previous[i]),
            moved=bool(info["moved"][i]), lost=lost or "", start_slide=start[0], start_yaw=start[2],
            end_slide=end[0], end_normal=end[1], end_yaw=end[2], box_dx=float(box1[0] - box0[0]),
            box_dy=float(box1[1] - box0[1]), box_rotation=math.remainder(float(box1[2] - box0[2]), 2 * math.pi),
            planar_dx=planar_motion[0], planar_dy=planar_motion[1], planar_rotation=planar_motion[2]))
    return records, bool(result.terminated or result.truncated), list(info["pushed_at"])


def measure_pushes(layouts: int, steps: int, seed: int, progress: bool = False,
                   guard: bool = False) -> list[PushRecord]:
    """Run ``steps`` random decision steps from each of ``layouts`` layouts of seed ``seed`` (with the push
    guard where ``guard``); every push's record (see the module's docs).

    Raises:
        ConfigError: ``layouts`` or ``steps`` below 1, or ``seed`` below 0.
    """
    for name, value, least in (("--layouts", layouts, 1), ("--steps", steps, 1), ("--seed", seed, 0)):
        if not (isinstance(value, (int, np.integer)) and value >= least):
            raise ConfigError(f"{name} must be an integer >= {least}, got {value!r}")
    from tasks.box_task import BoxPushingTask
    from tasks.layout import LayoutStream
    from tasks.mujoco.control.executor import ExecutorConfig
    from tasks.mujoco.decision_world import KEEP_TOLERANCE, MujocoDecisionWorld
    from tasks.planar import PlanarWorld

    task = BoxPushingTask()
    executor = ExecutorConfig(keep_tolerance=KEEP_TOLERANCE, push_guard=bool(guard))
    world = MujocoDecisionWorld(task=task, preset="realistic", state="privileged", executor=executor)
    planar = PlanarWorld(task=task)
    rng = np.random.default_rng(seed)
    stream = LayoutStream(task, seed, "evaluation")
    records: list[PushRecord] = []
    for k in range(layouts):
        layout = stream.next()
        world.reset(rng, layout)
        previous = world.env.task.episode_parameters.get("pushing_locations")
        for j in range(steps):
            new, ended, previous = _one_step(world, planar, layout, rng, k, j, previous)
            records.extend(new)
            if progress:
                print(f"layout {k} step {j}: " + ", ".join(
                    f"robot {r.robot} at {r.location} slide {r.end_slide:+.2f} m yaw {math.degrees(r.end_yaw):+.0f}°"
                    + (f" ({r.lost})" if r.lost else "") for r in new), file=sys.stderr, flush=True)
            if ended:
                break
    return records


def _quantiles(values, unit: str, scale: float = 1.0) -> str:
    v = np.abs(np.asarray(values, dtype=float)) * scale
    if not len(v):
        return "none"
    q = np.quantile(v, [0.5, 0.75, 0.9])
    return f"median {q[0]:.3f}, 75 % {q[1]:.3f}, 90 % {q[2]:.3f}, max {v.max():.3f} {unit}"


def summary_lines(records: list[PushRecord]) -> list[str]:
    """The distributions over ``records``: slide and yaw at the push's end, early ends, re-approaches, and the
    box's motion against the planar world's."""
    slide = np.array([r.end_slide for r in records])
    yaw = np.degrees([r.end_yaw for r in records])
    steps = {(r.layout, r.step): r for r in records}
    reapproaches = sum(1 for r in records if r.kept and r.moved)
    lost = {}
    for r in records:
        if r.lost:
            lost[r.lost] = lost.get(r.lost, 0) + 1
    both = [r for r in steps.values() if math.isfinite(r.planar_dx)]
    m_d = np.array([math.hypot(r.box_dx, r.box_dy) for r in both])
    p_d = np.array([math.hypot(r.planar_dx, r.planar_dy) for r in both])
    m_r = np.degrees([r.box_rotation for r in both])
    p_r = np.degrees([r.planar_rotation for r in both])
    ok = np.mean((np.abs(slide) <= 0.1) & (np.abs(yaw) <= 10.0)) if len(records) else math.nan
    lines = [
        f"{len(steps)} decision steps, {len(records)} pushes",
        "|slide| along the face at the end: " + _quantiles(slide, "m"),
        "|yaw| to the face normal at the end: " + _quantiles(yaw, "deg"),
        f"within 0.1 m and 10 deg: {ok:.1%}; |yaw| > 10 deg: {int(np.sum(np.abs(yaw) > 10.0))}",
        "pushes ended early: " + (", ".join(f"{k} {v}" for k, v in sorted(lost.items())) or "none"),
        "pushes to the end, |slide|: " + _quantiles([r.end_slide for r in records if not r.lost], "m"),
        "pushes to the end, |yaw|: " + _quantiles(np.degrees([r.end_yaw for r in records if not r.lost]), "deg"),
        f"re-approaches (kept its location, moved): {reapproaches} ({reapproaches / max(len(steps), 1):.3f} "
        "per step)",
    ]
    if len(both) > 1:
        corr = np.corrcoef(m_d, p_d)[0, 1] if np.ptp(m_d) > 0 and np.ptp(p_d) > 0 else math.nan
        corr_r = np.corrcoef(m_r, p_r)[0, 1] if np.ptp(m_r) > 0 and np.ptp(p_r) > 0 else math.nan
        lines += [f"box displacement MuJoCo / planar: median {np.median(m_d):.3f} / {np.median(p_d):.3f} m, "
                  f"correlation {corr:.2f} ({len(both)} steps)",
                  f"box |rotation| MuJoCo / planar: median {np.median(np.abs(m_r)):.2f} / "
                  f"{np.median(np.abs(p_r)):.2f} deg, correlation {corr_r:.2f}"]
    return lines


def _check_out(out: str | None) -> None:
    """Refuse an ``--out`` that cannot be written, before any physics runs (ConfigError)."""
    if out is None:
        return
    path = Path(out)
    if path.suffix != ".csv" or path.is_dir() or not path.parent.is_dir():
        raise ConfigError(f"--out must name a .csv file in an existing folder, got {out!r}")


def _write_csv(out: str, records: list[PushRecord]) -> None:
    """The per-push rows as one CSV file, written atomically."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(PushRecord.__dataclass_fields__))
    writer.writeheader()
    writer.writerows(asdict(r) for r in records)
    atomic_write_text(Path(out), buf.getvalue())


def main(argv=None) -> int:
    """Command line entry: prints the summary; returns 0, or 2 after one error line for bad input."""
    parser = OneLineParser(prog="python -m analysis.tools.push_fidelity", description=__doc__.split("\n\n")[0])
    parser.add_argument("--layouts", type=int, default=20, help="number of layouts (rounds)")
    parser.add_argument("--steps", type=int, default=3, help="decision steps per layout")
    parser.add_argument("--seed", type=int, default=301, help="seed of the layouts and joint actions")
    parser.add_argument("--out", default=None, help="CSV file with one row per push")
    parser.add_argument("--guard", action="store_true", help="stop a robot that loses its face (push_guard)")
    parser.add_argument("--progress", action="store_true", help="one line per decision step on stderr")
    args = parser.parse_args(argv)
    try:
        _check_out(args.out)
        records = measure_pushes(args.layouts, args.steps, args.seed, progress=args.progress, guard=args.guard)
    except ConfigError as e:
        print(f"push_fidelity: {e}", file=sys.stderr)
        return 2
    print("\n".join(summary_lines(records)))
    if args.out:
        _write_csv(args.out, records)
    return 0


if __name__ == "__main__":
    sys.exit(main())
