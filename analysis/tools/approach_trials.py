"""Randomized approach manoeuvres in the MuJoCo world: do the robots reach their faces without touching?

    python -m analysis.tools.approach_trials --trials 200 --seed 0

Each trial resets the world (``realistic`` preset, so the robots dead-reckon: random box pose, random
obstacles, the robots docked at random distinct pushing locations), draws new random distinct target
locations and a random decision order, and runs the approach of ``DecisionStepExecutor`` (no push). The
robots get the true box pose and the obstacles' discs (what a perfect perception would give them); they
plan and drive on their own pose estimates. A robot *reached* its target if its true pose ends within
5 cm and 5° of the pushing pose for the box's true pose; one that pushed elsewhere (its target had no
room, ``control.substitution``, or no way led there and it went back) did not, and is counted apart. Every
robot whose target differs from its start location is a manoeuvre, also where the substitution left it
where it stood.
Contacts are read from ``physics.data.contact`` after every physics step, for this analysis only.

It prints the counts, then one line per miss: a robot that pushed elsewhere, one that did not dock (timed out
or gave up, and its last phase), one that docked off its pose (by how much), and each robot's first touch of
the box, a peer, an obstacle or a wall (when, and in which phase of its approach). ``--only 17,88`` runs
single trials of a series (the others are drawn, not run: the same layouts and targets).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from sqkf.errors import ConfigError

__all__ = ["ContactMonitor", "TrialSummary", "run_trials", "main"]

_POSITION_TOLERANCE = 0.05  # [m]
_HEADING_TOLERANCE = math.radians(5.0)


@dataclass
class TrialSummary:
    """Counts over all trials (per robot manoeuvre where it says so)."""

    trials: int = 0
    manoeuvres: int = 0
    reached: int = 0
    fell_back: int = 0
    touched_box: int = 0
    touched_peer: int = 0
    touched_obstacle: int = 0
    touched_wall: int = 0
    approach_times: list = field(default_factory=list)
    path_lengths: list = field(default_factory=list)
    position_errors: list = field(default_factory=list)
    heading_errors: list = field(default_factory=list)
    misses: list = field(default_factory=list)
    wall_time: float = 0.0

    def lines(self) -> list[str]:
        m = max(self.manoeuvres, 1)
        t, p = np.array(self.approach_times or [0.0]), np.array(self.path_lengths or [0.0])
        e, h = np.array(self.position_errors or [0.0]), np.degrees(np.array(self.heading_errors or [0.0]))
        return [
            f"trials: {self.trials} ({self.manoeuvres} robot manoeuvres)",
            f"reached within 5 cm and 5 deg: {self.reached} ({100.0 * self.reached / m:.1f} %)",
            f"pushed elsewhere (the chosen location had no room or no way led there): {self.fell_back}",
            f"touched the box before pushing: {self.touched_box}",
            f"touched a peer: {self.touched_peer}",
            f"touched an obstacle: {self.touched_obstacle}",
            f"touched a wall: {self.touched_wall}",
            f"approach time [s]: mean {t.mean():.1f}, max {t.max():.1f}",
            f"path length [m]: mean {p.mean():.2f}, max {p.max():.2f}",
            f"final position error [m]: mean {e.mean():.3f}, max {e.max():.3f}",
            f"final heading error [deg]: mean {h.mean():.2f}, max {h.max():.2f}",
            f"wall time [s]: {self.wall_time:.1f}",
        ] + [f"miss: {m}" for m in self.misses]


class ContactMonitor:
    """Which robots touched what, from the contacts after every physics step."""

    def __init__(self, env):
        task, physics = env.task, env.physics
        m = physics.model.ptr
        self.n = len(task.robots)
        self.owner = np.full(m.ngeom, -1, dtype=int)  # robot index per geom
        for i, rb in enumerate(task.robots):
            ids = np.atleast_1d(physics.bind(rb.mjcf_model.find_all("geom")).element_id)
            self.owner[ids] = i
        self.is_box = np.zeros(m.ngeom, dtype=bool)
        self.is_box[np.atleast_1d(physics.bind(task.box.mjcf_model.find_all("geom")).element_id)] = True
        self.is_obstacle = np.zeros(m.ngeom, dtype=bool)
        for o in task.obstacles:
            self.is_obstacle[np.atleast_1d(physics.bind(o.mjcf_model.find_all("geom")).element_id)] = True
        floor = np.atleast_1d(physics.bind(task.arena.mjcf_model.find_all("geom")).element_id)
        self.is_arena = np.zeros(m.ngeom, dtype=bool)
        self.is_arena[floor] = True
        self.floor = int(physics.bind(task.arena.floor).element_id) if hasattr(task.arena, "floor") else -1
        self.reset()
        env.add_extra_hook("after_substep", self)

    def reset(self) -> None:
        self.box = np.zeros(self.n, dtype=bool)
        self.peer = np.zeros(self.n, dtype=bool)
        self.obstacle = np.zeros(self.n, dtype=bool)
        self.wall = np.zeros(self.n, dtype=bool)

    def __call__(self, physics, random_state) -> None:
        del random_state
        d = physics.data.ptr
        n = d.ncon
        if n == 0:
            return
        g1, g2 = d.contact.geom1[:n], d.contact.geom2[:n]
        o1, o2 = self.owner[g1], self.owner[g2]
        involved = ((o1 >= 0) | (o2 >= 0)) & (g1 != self.floor) & (g2 != self.floor)
        if not involved.any():
            return
        for a, b, i, j in zip(g1[involved], g2[involved], o1[involved], o2[involved]):
            if i >= 0 and j >= 0:
                if i != j:
                    self.peer[i] = self.peer[j] = True
                continue
            robot, other = (i, b) if i >= 0 else (j, a)
            if self.is_box[other]:
                self.box[robot] = True
            elif self.is_obstacle[other]:
                self.obstacle[robot] = True
            elif self.is_arena[other] and other != self.floor:
                self.wall[robot] = True


def _parse_only(text: str | None) -> list[int] | None:
    if text is None:
        return None
    try:
        out = sorted({int(x) for x in text.split(",") if x.strip()})
    except ValueError:
        out = []
    if not out or out[0] < 0:
        raise ConfigError(f"--only must be a comma-separated list of trial indices >= 0, got {text!r}")
    return out


class _Touches:
    """The first touch of each kind per robot during one approach: when, and in which phase of its approach."""

    def __init__(self, monitor: ContactMonitor, executor, physics):
        self.monitor, self.executor, self.physics = monitor, executor, physics
        self.t0 = float(physics.data.time)
        self.first: dict = {}
        #: Each robot's last phase before it docked or failed.
        self.last_phase: dict = {}

    def __call__(self, timestep) -> None:
        del timestep
        for i in range(self.monitor.n):
            phase = self.executor.approach.phase(i)
            if phase not in ("docked", "failed"):
                self.last_phase[i] = phase
        m = self.monitor
        for kind, flags in (("box", m.box), ("peer", m.peer), ("obstacle", m.obstacle), ("wall", m.wall)):
            for i in np.flatnonzero(flags):
                if (int(i), kind) not in self.first:
                    self.first[int(i), kind] = (float(self.physics.data.time) - self.t0,
                                                self.executor.approach.phase(int(i)))


def _room(executor, i: int, pose, obstacles, went_back: bool) -> str:
    """Why robot i pushed elsewhere, with the room its chosen pushing pose ``pose`` leaves: the clearance [m]
    of its footprint there, and 0.2 m back out, from the walls and the obstacles."""
    from tasks.mujoco.control.geometry import Scene, rectangle

    scene = Scene(executor.arena_half, obstacles[obstacles[:, 2] > 0] if len(obstacles) else (), [])
    x, y, yaw = (float(v) for v in pose)
    back = (x - 0.2 * math.cos(yaw), y - 0.2 * math.sin(yaw), yaw)
    fp = executor.footprints[i]
    room = [scene.rectangle_clearance(rectangle(p, fp)) * 100 for p in (pose, back)]
    why = "no way led there, went back" if went_back else "no room there"
    return f"{why}; footprint clearance from walls and obstacles {room[0]:.1f} cm there, {room[1]:.1f} cm 0.2 m back"


def _miss(k: int, i: int, target: int, report, err: float, yaw: float, fell_back: bool, phase: str,
          timeout: float, offset=(0.0, 0.0), room: str = "") -> str | None:
    """One line on why robot i's manoeuvre in trial k missed, or None where it reached its pose; ``offset``:
    the robot's (forward, left) offset from its pushing pose, in the pose's frame [m]; ``room``: why it pushed
    elsewhere (``_room``)."""
    docked = bool(report.docked[i])
    if docked and not fell_back and err <= _POSITION_TOLERANCE and yaw <= _HEADING_TOLERANCE:
        return None
    where = f"trial {k} robot {i} to location {target}"
    if fell_back:
        return f"{where}: pushed from location {report.locations[i]} instead ({room})"
    if not docked:
        why = "timeout" if report.approach_time[i] >= timeout - 1e-6 else "gave up"
        return f"{where}: not docked ({why} at {report.approach_time[i]:.1f} s, last phase {phase})"
    return (f"{where}: docked {err * 100:.1f} cm and {math.degrees(yaw):.1f} deg off ({offset[0] * 100:+.1f} cm "
            f"toward the face, {offset[1] * 100:+.1f} cm to its left)")


def run_trials(trials: int, seed: int, preset: str = "realistic", progress: bool = False,
               first: int = 0, only=None) -> TrialSummary:
    """Run ``trials`` randomized approach manoeuvres and count what happened.

    Args:
        trials: Number of trials (>= 1).
        seed: Seed of the environment and of the target draws.
        preset: Sensor noise preset.
        progress: Print one line per trial to stderr.
        first: Index of the first trial run; the earlier ones are drawn (layout and targets) but not run, so
            that one trial of a long series can be looked at alone.
        only: Indices of the trials to run (each < ``trials``), the others drawn but not run; None: all from
            ``first`` on.
    """
    if not (isinstance(trials, int) and trials >= 1):
        raise ConfigError(f"--trials must be an integer >= 1, got {trials!r}")
    if not (isinstance(first, int) and 0 <= first < trials):
        raise ConfigError(f"--first must be an integer in [0, trials), got {first!r}")
    if only is not None and not all(isinstance(k, int) and 0 <= k < trials for k in only):
        raise ConfigError(f"--only must list trial indices in [0, trials = {trials}), got {list(only)!r}")
    from tasks.mujoco import make_env
    from tasks.mujoco.control.executor import DecisionStepExecutor

    start = time.perf_counter()
    rng = np.random.default_rng(seed)
    # No episode time limit: a manoeuvre ends when the approach docks or gives up (its own timeout).
    env = make_env(preset=preset, seed=int(seed), time_limit=1e6)
    monitor = ContactMonitor(env)
    summary = TrialSummary()
    n_locations = len(env.task.config.definition.pushing_locations)
    run = set(range(first, trials)) if only is None else set(only)
    for k in range(max(run) + 1):
        timestep = env.reset()
        task, physics = env.task, env.physics
        executor = DecisionStepExecutor(env, timestep=timestep)
        current = list(executor.locations)
        targets = [int(x) for x in rng.choice(n_locations, size=len(current), replace=False)]
        order = [int(x) for x in rng.permutation(len(current))]
        if k not in run:
            continue
        box = task.box_pose(physics)
        obstacles = np.array([(x, y, r) for _, x, y, r in task.episode_parameters.get("obstacles", [])])
        monitor.reset()
        touches = _Touches(monitor, executor, physics)
        report = executor.approach_step(targets, box, obstacles.reshape(-1, 3), order, on_step=touches)
        true_box = task.box_pose(physics)
        poses = task.true_poses(physics)
        summary.trials += 1
        errors = []
        for i, moved in enumerate(report.moved):
            # A manoeuvre: the robot's target differs from where it stands, or it drove (off its pose); one whose
            # target was swapped for where it stands (no room there) counts too, as pushed elsewhere.
            if not (moved or targets[i] != current[i]):
                continue
            target = np.array(task.pushing_pose(true_box, i, targets[i]))
            delta = poses[i, :2] - target[:2]
            err = float(np.hypot(*delta))
            c, s = math.cos(target[2]), math.sin(target[2])
            offset = (float(c * delta[0] + s * delta[1]), float(-s * delta[0] + c * delta[1]))
            yaw = abs(math.remainder(poses[i, 2] - target[2], 2 * math.pi))
            errors.append((i, round(err, 3), round(math.degrees(yaw), 1)))
            summary.manoeuvres += 1
            fell_back = bool(report.fell_back[i]) if report.fell_back else False
            summary.fell_back += int(fell_back)
            miss = _miss(k, i, targets[i], report, err, yaw, fell_back, touches.last_phase.get(i, "undock"),
                         executor.config.approach.timeout, offset,
                         _room(executor, i, target, obstacles.reshape(-1, 3), i in executor.approach.fell_back)
                         if fell_back else "")
            summary.reached += int(miss is None)
            if miss is not None:
                summary.misses.append(miss)
            summary.position_errors.append(err)
            summary.heading_errors.append(yaw)
            summary.approach_times.append(report.approach_time[i])
            summary.path_lengths.append(report.path_length[i])
        for (i, kind), (t, phase) in sorted(touches.first.items()):
            summary.misses.append(f"trial {k} robot {i} touched the {kind} at {t:.1f} s while in phase {phase}")
        summary.touched_box += int(monitor.box.sum())
        summary.touched_peer += int(monitor.peer.sum())
        summary.touched_obstacle += int(monitor.obstacle.sum())
        summary.touched_wall += int(monitor.wall.sum())
        if progress:
            print(f"trial {k}: from {current} to {targets} order {order}: docked {report.docked} "
                  f"fell back {report.fell_back} "
                  f"times {[round(x, 1) for x in report.approach_time]} launches {report.launches} "
                  f"box {monitor.box.tolist()} peer {monitor.peer.tolist()} obstacle {monitor.obstacle.tolist()} "
                  f"errors (robot, m, deg) {errors}",
                  file=sys.stderr, flush=True)
    summary.wall_time = time.perf_counter() - start
    return summary


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=200, help="number of randomized manoeuvres")
    parser.add_argument("--seed", type=int, default=0, help="seed of the layouts and targets")
    parser.add_argument("--preset", default="realistic", help="sensor noise preset")
    parser.add_argument("--progress", action="store_true", help="one line per trial on stderr")
    parser.add_argument("--first", type=int, default=0,
                        help="index of the first trial run (earlier ones are drawn, not run)")
    parser.add_argument("--only", default=None,
                        help="comma-separated trial indices to run, e.g. 17,88 (the others are drawn, not run)")
    args = parser.parse_args(argv)
    try:
        summary = run_trials(args.trials, args.seed, args.preset, args.progress, args.first,
                             _parse_only(args.only))
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print("\n".join(summary.lines()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
