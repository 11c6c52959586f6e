"""`sqkf train`: one learner, one world, many rounds, with atomic checkpoints and exact resume.

A run directory holds::

    config.json        the validated TrainConfig, whole and nested (run, task definition, planar world)
    checkpoint.npz     learner state, generator state, metrics so far (atomic; resumable)
    metrics.csv        one row per round: steps, success, return, conflicts, filter_error
    qtables.npz        the learned Q-tables with their metadata (sqkf.save_q_tables)
    trace.npz          the last decision steps: global reward, estimated and difference rewards
    learning_curve.png, filter_trace.png, summary.json

Determinism and paired seeds: the run draws its robot order, exploration and noise from
``numpy.random.default_rng(seed)``, and its layouts from their own stream,
:class:`tasks.layout.LayoutStream` ``(config.task, seed)``, so every learner with seed k meets the same
layouts in the same order. Checkpoints sit on round boundaries and hold both generators' states, so a
resumed run replays exactly what the uninterrupted run would have done.

The MuJoCo world (``--world mujoco``, a few rounds of fine-tuning: each decision step is a simulated approach
and push, up to tens of simulated seconds and seconds of CPU time, see ``analysis.benchmarks.decision_step``)
keeps no state across rounds: each ``reset`` re-seeds its wheel-level episode from the run generator, so a
round is a deterministic function of that generator's state at the round boundary, and a run killed mid-round
restarts that round from its layout exactly. ``--init-qtables RUN`` starts the learner from a finished run's
final learner state (tables, filters, temperature, robot order) after checking its tables against the
world's spec and the learner. ``--record FILE.mcap`` records one round of a MuJoCo run as it is played
(``--record-round N``, 0-based; default the last round): poses, scene, scans, decisions, rewards and the
learner's filter estimates (``analysis.io.mujoco_recording``); recording changes nothing of the run.
"""

from __future__ import annotations

import csv
import io
import json
import math
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from analysis.checkpoint import flat, load_checkpoint, save_checkpoint
from analysis.config import TrainConfig, config_from_dict, differences
from analysis.factory import build_learner, build_world
from sqkf.atomic import atomic_open, atomic_write_text
from sqkf.errors import ConfigError
from tasks.layout import LayoutStream

METRICS = ("steps", "success", "return", "conflicts", "filter_error")
"""Per-round metrics. filter_error is the mean |r_i - d_i| over the round's steps and robots, where r_i is
what robot i learned from and d_i its difference reward g(all) - g(all but i)."""

#: What `play_learning_round` hands the learner: the executed joint action (training) or the chosen one.
LEARN_FROM = ("executed", "chosen")

CHECKPOINT = "checkpoint.npz"
CONFIG = "config.json"


def default_run_dir(config: TrainConfig, root: str | Path = "runs") -> Path:
    """``{world}__{learner}__{seed}__{time}`` under `root`."""
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S")
    return Path(root) / f"{config.world}__{config.variant}__{config.seed}__{stamp}"


@dataclass
class TrainResult:
    """What `train` returns. `wall_time` [s] is the training loop's wall time over the whole run (resumes
    included); `cpu_time` [s] the CPU time this process spent in the loop (this session's rounds only, with
    `session_steps` their decision steps), which a machine shared with other work inflates less."""

    run_dir: Path
    config: TrainConfig
    metrics: dict[str, np.ndarray]
    wall_time: float
    decision_steps: int
    q_table_entries: list[int]
    cpu_time: float = math.nan
    session_steps: int = 0


def _rows(rows: list[np.ndarray], steps: int) -> np.ndarray:
    """The round's per-step vectors as one float (steps, n_robots) array (what ``np.array(rows, dtype=float)``
    gives, joined in one copy)."""
    return np.concatenate(rows).astype(float, copy=False).reshape(steps, -1)


class _Trace:
    """Ring buffer of the last `size` decision steps."""

    def __init__(self, size: int, n_robots: int) -> None:
        self.size = size
        self.global_reward = np.zeros(size)
        self.estimated = np.zeros((size, n_robots))
        self.difference = np.zeros((size, n_robots))
        self.count = 0

    def extend(self, g: np.ndarray, estimated: np.ndarray, difference: np.ndarray) -> None:
        """Append one round's steps: g (T,), estimated and difference (T, n_robots)."""
        if not self.size:
            return
        keep = min(len(g), self.size)
        start = (self.count + len(g) - keep) % self.size
        first = min(keep, self.size - start)  # up to the buffer's end, the rest from its start
        for buf, new in ((self.global_reward, g), (self.estimated, estimated), (self.difference, difference)):
            new = new[len(g) - keep:]
            buf[start:start + first] = new[:first]
            buf[:keep - first] = new[first:]
        self.count += len(g)

    def ordered(self) -> dict[str, np.ndarray]:
        n = min(self.count, self.size)
        idx = (np.arange(self.count - n, self.count) % self.size) if self.size else np.zeros(0, int)
        return {"global_reward": self.global_reward[idx], "estimated": self.estimated[idx],
                "difference": self.difference[idx], "first_step": np.array(self.count - n)}

    def state(self) -> dict[str, Any]:
        return {"global_reward": self.global_reward, "estimated": self.estimated,
                "difference": self.difference, "count": self.count}

    def load(self, state: dict[str, Any]) -> None:
        self.global_reward[:] = state["global_reward"]
        self.estimated[:] = state["estimated"]
        self.difference[:] = state["difference"]
        self.count = int(state["count"])


def _check_new_run_dir(run_dir: Path) -> None:
    if run_dir.exists() and any(run_dir.iterdir()):
        raise ConfigError(f"run directory {str(run_dir)!r} already exists and is not empty; "
                          "use --resume to continue it or choose another --run-dir")


def load_run_config(run_dir: str | Path, action: str = "resume") -> TrainConfig:
    """The config saved in a run directory (for `--resume`, or whatever `action` names in errors)."""
    run_dir = Path(run_dir)
    path = run_dir / CONFIG
    if not run_dir.is_dir():
        raise ConfigError(f"cannot {action} {str(run_dir)!r}: no such run directory")
    if not path.is_file():
        raise ConfigError(f"cannot {action} {str(run_dir)!r}: it holds no {CONFIG}, so it is not a run directory")
    try:
        return config_from_dict(json.loads(path.read_text()), source=str(path))
    except json.JSONDecodeError as exc:
        raise ConfigError(f"cannot {action} {str(run_dir)!r}: {CONFIG} is invalid ({exc})") from None
    except ConfigError as exc:
        raise ConfigError(f"cannot {action} {str(run_dir)!r}: {exc}") from None


def init_learner(learner: Any, source: str | Path, spec: Any) -> None:
    """Start `learner` from the learner state of a finished run (fine-tuning), after checking its Q-tables.

    The tables file must match `spec` (state encoding and its version, |S|, action sets, Ω) and the
    learner; the run's final ``checkpoint.npz`` supplies the whole state (tables, filters, temperature,
    robot order), so fine-tuning continues the run as it stood.

    Raises:
        ConfigError: a missing run directory, checkpoint or tables file; QTableFileError: tables of another
            state encoding, action set or learner.
    """
    from sqkf import load_q_tables

    run = Path(source)
    if not run.is_dir():
        raise ConfigError(f"--init-qtables {str(run)!r}: no such run directory")
    tables, ckpt = run / "qtables.npz", run / CHECKPOINT
    if not tables.is_file() or not ckpt.is_file():
        raise ConfigError(f"--init-qtables {str(run)!r} holds no qtables.npz and checkpoint.npz: is the run complete?")
    load_q_tables(tables, expected=spec, learner=learner.name)
    learner.load_state_dict(flat(load_checkpoint(ckpt)["learner"]))


def play_learning_round(world: Any, learner: Any, rng: np.random.Generator, layout: Any, recording: Any = None,
                        learn_from: str = "executed"
                        ) -> tuple[list[float], list[np.ndarray], list[np.ndarray], int, Any]:
    """One learning round from `layout`: (g per step, r_i per step, d_i per step, conflicts, last StepResult).

    `recording`: an ``analysis.io.mujoco_recording.MujocoRoundRecorder`` that records the round as it goes
    (decisions, rewards and the learner's filters), or None.
    `learn_from`: ``executed`` (default, what training does): the learner learns from the joint action the world
    executed (``info["actions"]``; action noise may replace a chosen location); ``chosen``: from the one it
    chose (a diagnostic, ``analysis.tools.filter_diagnostics``).

    Raises:
        ConfigError: `learn_from` is neither ``executed`` nor ``chosen``.
    """
    if learn_from not in LEARN_FROM:
        raise ConfigError(f"learn_from must be one of {', '.join(LEARN_FROM)}, got {learn_from!r}")
    chosen = learn_from == "chosen"
    state = world.reset(rng, layout)
    if recording is not None:
        recording.start(state)
    conflicts = 0
    rewards: list[float] = []
    local: list[np.ndarray] = []  # the round's r_i and d_i, reduced once per round (cheaper than per step)
    diff: list[np.ndarray] = []
    if recording is None:
        # The loop with its lookups hoisted (the planar world's per-step cost matters), and while the round goes
        # on the learning step and the next choice in one call (`sqkf.learner.Learner.learn_act`); a learner
        # without it (a probe or a stand-in) gets the two calls.
        step, learn = world.step, learner.learn
        learn_act = getattr(learner, "learn_act", None)
        if learn_act is None:
            def learn_act(s, a, g, s_next):
                return learn(s, a, g, s_next, False).local_rewards, learner.act(s_next)
        add_g, add_r, add_d = rewards.append, local.append, diff.append
        actions, moved = learner.act(state)
        while True:
            result = step(actions)
            next_state, g, terminated, truncated, info = result
            # Learn from what was executed (by default): action noise may replace a chosen location (a failed
            # approach).
            executed = actions if chosen else info.get("actions", actions)
            add_g(g)
            add_d(info["difference_rewards"])
            conflicts += moved
            if terminated or truncated:
                add_r(learn(state, executed, g, next_state, terminated).local_rewards)
                return rewards, local, diff, conflicts, result
            r, (actions, moved) = learn_act(state, executed, g, next_state)
            add_r(r)
            state = next_state
    while True:  # recorded: each decision and its result go to the recording as they are played
        decision = learner.act(state)
        recording.decision(len(rewards), state, decision, learner)
        result = world.step(decision.actions)
        executed = decision.actions if chosen else result.info.get("actions", decision.actions)
        learned = learner.learn(state, executed, result.reward, result.state, result.terminated)
        recording.result(result, learner=learner, local_rewards=learned.local_rewards)
        rewards.append(result.reward)
        local.append(learned.local_rewards)
        diff.append(result.info["difference_rewards"])
        conflicts += decision.conflicts
        state = result.state
        if result.terminated or result.truncated:
            return rewards, local, diff, conflicts, result


def _recorded_round(world: Any, learner: Any, rng: np.random.Generator, layout: Any, record: Path,
                    config: TrainConfig, rnd: int) -> tuple[list[float], list[np.ndarray], list[np.ndarray], int, Any]:
    """:func:`play_learning_round` of round `rnd`, recorded into the new MCAP file `record` as it is played."""
    from analysis.io.mujoco_recording import MujocoRoundRecorder, recording_metadata
    from analysis.io.recording import Recorder

    with Recorder(record, config=recording_metadata(world, train=config.to_dict(), round=rnd),
                  seed=config.seed) as rec:
        recording = MujocoRoundRecorder(world, rec)
        try:
            return play_learning_round(world, learner, rng, layout, recording)
        finally:
            recording.stop()


def _check_record(config: TrainConfig, record: str | Path | None, record_round: int | None) -> int | None:
    """The round `record` receives (None without `record`), after checking both (before anything runs)."""
    from analysis.io.recording import check_new_recording

    if record is None:
        return None
    if config.world != "mujoco":
        raise ConfigError("--record on sqkf train needs --world mujoco (planar rounds are recorded by "
                          "`sqkf evaluate RUN --record FILE.mcap` and `sqkf video`)")
    check_new_recording(record)
    rnd = config.rounds - 1 if record_round is None else record_round
    if isinstance(rnd, bool) or not isinstance(rnd, int) or not 0 <= rnd < config.rounds:
        raise ConfigError(f"--record-round must be an integer in 0..{config.rounds - 1} (a round of --rounds "
                          f"{config.rounds}), got {record_round!r}")
    return rnd


def train(config: TrainConfig, run_dir: str | Path, *, resume: bool = False, progress: bool = True,
          write_figures: bool = True, record: str | Path | None = None, record_round: int | None = None
          ) -> TrainResult:
    """Train `config.learner` in `config.world` for `config.rounds` rounds, writing into `run_dir`.

    Args:
        resume: Continue from `run_dir`'s checkpoint. Its saved config must equal `config` in every field.
        progress: Show a progress bar on stderr.
        write_figures: Write the PNG figures at the end (off for large sweeps that plot their own).
        record: MuJoCo world only: a new ``.mcap`` file that receives one round, recorded as it is played
            (``analysis.io.mujoco_recording``; decisions, rewards and the learner's filters on ``/filter``).
            Recording changes nothing of the run.
        record_round: The round `record` receives, 0-based (default: the last, ``rounds - 1``, whose tables
            are the most fine-tuned). A resumed run can only record a round it has still to play.

    Raises:
        ConfigError: A used `run_dir` (without `resume`), a config that differs from the resumed run's, or
            a bad `record` (not a new ``.mcap`` file in an existing folder, not the MuJoCo world) or
            `record_round`; all before any physics.
    """
    record_round = _check_record(config, record, record_round)
    record = None if record is None else Path(record)
    run_dir = Path(run_dir)
    world = build_world(config)
    rng = np.random.default_rng(config.seed)
    layouts = LayoutStream(config.task, config.seed)
    learner = build_learner(config, world.spec, rng)
    evaluation = None
    if config.eval_every and config.world == "planar":  # its own world, layouts and noise: training is unchanged
        from analysis.periodic_evaluation import PeriodicEvaluation

        evaluation = PeriodicEvaluation(config, config.eval_every, config.eval_layouts)
    n = world.spec.n_robots
    metrics = {name: np.zeros(config.rounds, dtype=np.int64 if name in ("steps", "success", "conflicts")
                              else np.float64) for name in METRICS}
    trace = _Trace(config.trace_steps, n)
    start_round, decision_steps, wall_before = 0, 0, 0.0

    if resume:
        saved = load_run_config(run_dir)
        if saved != config:
            raise ConfigError(f"cannot resume {str(run_dir)!r}: its config differs in {differences(saved, config)}")
        ckpt_path = run_dir / CHECKPOINT
        if ckpt_path.is_file():
            ckpt = load_checkpoint(ckpt_path)
            if "layout_rng" not in ckpt or "rng" not in ckpt:
                raise ConfigError(f"cannot resume {str(run_dir)!r}: its checkpoint holds no generator states "
                                  "(rng, layout_rng); start a new run")
            rng.bit_generator.state = json.loads(ckpt["rng"])
            layouts.rng.bit_generator.state = json.loads(ckpt["layout_rng"])
            learner.load_state_dict(flat(ckpt["learner"]))
            start_round = int(ckpt["round"])
            decision_steps = int(ckpt["decision_steps"])
            wall_before = float(ckpt["wall_time"])
            for name in METRICS:
                metrics[name][:start_round] = ckpt["metrics"][name][:start_round]
            trace.load(ckpt["trace"])
            if evaluation is not None and "evaluation" in ckpt:
                evaluation.load(ckpt["evaluation"])
        elif config.init_qtables:  # killed before its first checkpoint: start from the given tables again
            init_learner(learner, config.init_qtables, world.spec)
        if record_round is not None and record_round < start_round:
            raise ConfigError(f"--record-round {record_round}: {str(run_dir)!r} resumes at round {start_round}, "
                              "so that round was already played; accepted: a round still to play")
    else:
        _check_new_run_dir(run_dir)
        if config.init_qtables:
            init_learner(learner, config.init_qtables, world.spec)
        run_dir.mkdir(parents=True, exist_ok=True)
        atomic_write_text(run_dir / CONFIG, json.dumps(config.to_dict(), indent=2) + "\n")

    def checkpoint(completed: int) -> None:
        tree = {"round": completed, "decision_steps": decision_steps, "rng": json.dumps(rng.bit_generator.state),
                "layout_rng": json.dumps(layouts.rng.bit_generator.state),
                "wall_time": wall_before + time.perf_counter() - t0, "learner": learner.state_dict(),
                "metrics": {k: v[:completed] for k, v in metrics.items()}, "trace": trace.state(),
                "evaluation": evaluation.state() if evaluation is not None else {}}
        save_checkpoint(run_dir / CHECKPOINT, tree)

    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=config.rounds, initial=start_round, desc=f"train {config.variant} seed {config.seed}",
                   unit="round", mininterval=0.5, dynamic_ncols=True)
    steps_m, success_m, return_m = metrics["steps"], metrics["success"], metrics["return"]
    conflicts_m, error_m = metrics["conflicts"], metrics["filter_error"]
    steps_before = decision_steps
    t0, c0 = time.perf_counter(), time.process_time()
    for rnd in range(start_round, config.rounds):
        if record is not None and rnd == record_round:
            rewards, local, diff, conflicts, result = _recorded_round(world, learner, rng, layouts.next(), record,
                                                                      config, rnd)
        else:
            rewards, local, diff, conflicts, result = play_learning_round(world, learner, rng, layouts.next())
        steps = len(rewards)
        g, r_hat, d = np.array(rewards), _rows(local, steps), _rows(diff, steps)
        steps_m[rnd], success_m[rnd], return_m[rnd] = steps, result.info["success"], g.sum()
        conflicts_m[rnd], error_m[rnd] = conflicts, np.abs(r_hat - d).mean()
        trace.extend(g, r_hat, d)
        decision_steps += steps
        done = rnd + 1
        if evaluation is not None:
            evaluation(learner, done)
        if bar is not None:
            bar.update(1)
            if done % 100 == 0:
                lo = max(0, done - 500)
                bar.set_postfix(success=f"{success_m[lo:done].mean():.2f}", steps=f"{steps_m[lo:done].mean():.1f}")
        if config.checkpoint_every and done % config.checkpoint_every == 0 and done < config.rounds:
            checkpoint(done)
    if bar is not None:
        bar.close()
    wall = wall_before + time.perf_counter() - t0
    cpu = time.process_time() - c0
    checkpoint(config.rounds)
    if evaluation is not None:
        evaluation.write_csv(run_dir / "evaluation.csv")
    _write_outputs(run_dir, config, world, learner, metrics, trace, wall, decision_steps, write_figures)
    return TrainResult(run_dir, config, metrics, wall, decision_steps, learner.q_table_entries(), cpu,
                       decision_steps - steps_before)


def _write_outputs(run_dir: Path, config: TrainConfig, world: Any, learner: Any, metrics: dict[str, np.ndarray],
                   trace: _Trace, wall: float, decision_steps: int, write_figures: bool) -> None:
    from sqkf import save_q_tables

    save_q_tables(run_dir / "qtables.npz", learner, metadata={"world": config.world, "config": config.to_dict()})
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(("round", *METRICS))
    for r in range(config.rounds):
        writer.writerow((r, *(metrics[m][r].item() for m in METRICS)))
    atomic_write_text(run_dir / "metrics.csv", buf.getvalue())
    with atomic_open(run_dir / "trace.npz", "wb") as f:
        np.savez(f, **trace.ordered())
    last = slice(max(0, config.rounds - 1000), config.rounds)
    summary = {
        "variant": config.variant, "seed": config.seed, "rounds": config.rounds,
        "decision_steps": decision_steps, "wall_time_s": wall,
        "last1000_success_rate": float(metrics["success"][last].mean()),
        "last1000_mean_steps": float(metrics["steps"][last].mean()),
        "last1000_mean_filter_error": float(metrics["filter_error"][last].mean()),
        "q_table_entries": learner.q_table_entries(), "robot_names": list(world.spec.robot_names),
        "complete": True,
    }
    atomic_write_text(run_dir / "summary.json", json.dumps(summary, indent=2) + "\n")
    if write_figures:
        run_figures(run_dir, config, metrics, trace.ordered() if trace.count else None, world.spec.robot_names)


def run_figures(out: Path, config: TrainConfig, metrics: dict[str, np.ndarray], trace: dict[str, np.ndarray] | None,
                robot_names: tuple[str, ...] | list[str] = ()) -> None:
    """A run's ``learning_curve.png`` and, when there is a trace, ``filter_trace.png``, into `out`."""
    from analysis import figures

    title = f"{config.variant}, seed {config.seed}"
    figures.learning_curve(metrics, out / "learning_curve.png", title=title)
    if trace is not None:
        figures.filter_trace(trace, out / "filter_trace.png", robot_names=robot_names, title=title)


def steps_per_second(result: TrainResult) -> float:
    return result.decision_steps / result.wall_time if result.wall_time > 0 else math.nan
