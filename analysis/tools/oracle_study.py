"""The paper's experiment played by the privileged planar oracle: the policy's share of the MuJoCo gap.

    python -m analysis.tools.oracle_study --out DIR [--trials 15] [--state privileged] [--model paper-like]
        [--run RUN] [--seed 10000] [--preset realistic] [--max-steps 0] [--resume]

The layouts are exactly those of ``sqkf evaluate RUN --world mujoco``: ``experiment_task`` of the run's task
(one obstacle on the box's path), ``LayoutStream(task, seed, "evaluation")``, the world's own generator
``numpy.random.default_rng(seed)``. Instead of Q-tables, :class:`analysis.oracle.PlanarLookaheadPolicy` chooses
each joint action from the ground truth (the best one-step planar reward; ``--model robot-room`` looks ahead with
``PlanarConfig.robot_room``), and the robots carry it out in the MuJoCo world through
``analysis.evaluate.mujoco_trial`` with the ``--state`` source (the robots' own state path is not privileged
unless ``--state privileged``). ``DIR`` receives evaluate's ``trials.csv``, ``decisions.csv`` and
``box_path.csv`` after every trial, ``oracle.csv`` (per decision: the oracle's planar reward, how far it moved a
start out of contact, whether it kept its last joint action) and ``summary.json`` (evaluate's keys, plus the
oracle's counts and its success on the same layouts in the planar world of its model, played with
``analysis.evaluate.play_round``). The task and the planar physics come from ``--run`` (a planar run directory's
``config.json``; default: the default ``TrainConfig``). ``--resume`` goes on with a killed study in ``DIR``
(its ``study.json`` must hold the same arguments); the result is that of an uninterrupted run.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from analysis.subcommand import OneLineParser
from sqkf.errors import ConfigError

__all__ = ["MODELS", "ORACLE_FIELDS", "check_arguments", "study", "main"]

#: The file of a study's arguments, which ``--resume`` checks.
STUDY = "study.json"

#: The oracle's planar models: name -> ``PlanarConfig.robot_room``.
MODELS = {"paper-like": False, "robot-room": True}

ORACLE_FIELDS = ("trial", "step", "actions", "planar_reward", "nudge_m", "kept_last")
"""Columns of ``oracle.csv``: per decision the oracle's joint action, its planar one-step reward, how far the
box's start was moved out of contact for the lookahead [m] and whether no lookahead was possible (NaN reward)."""


def check_arguments(out: str | Path, trials: int, state: str, model: str, run: str | Path | None, seed: int,
                    preset: str, max_steps: int, resume: bool = False) -> Any:
    """The run's TrainConfig (the default one where `run` is None), after every argument has been checked.

    Raises:
        ConfigError: a bad argument (one line: what was wrong, what is accepted), a used `out` without `resume`,
            or with `resume` an `out` that holds no study of the same arguments; nothing is written.
    """
    from analysis.config import TrainConfig
    from analysis.evaluate import check_trial_settings
    from analysis.train import load_run_config

    check_trial_settings(trials, state, preset, seed)
    if model not in MODELS:
        raise ConfigError(f"unknown model {model!r}; accepted: {', '.join(MODELS)}")
    if isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 0:
        raise ConfigError(f"--max-steps must be an integer >= 0 (0: the task's cap), got {max_steps!r}")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {str(out)!r} is a file; choose a new or empty directory")
    if not resume and out.exists() and any(out.iterdir()):
        raise ConfigError(f"output directory {str(out)!r} already exists and is not empty; choose another --out "
                          f"or --resume it")
    if not out.parent.is_dir():
        raise ConfigError(f"--out's folder {str(out.parent)!r} does not exist")
    config = TrainConfig() if run is None else load_run_config(run, action="read the run")
    if config.world != "planar":
        raise ConfigError(f"--run must be a planar run directory, got one of world {config.world!r}")
    if resume:
        saved = out / STUDY
        if not saved.is_file():
            raise ConfigError(f"cannot resume {str(out)!r}: it holds no {STUDY}, so no oracle study started there")
        try:
            then = json.loads(saved.read_text())
        except json.JSONDecodeError as exc:
            raise ConfigError(f"cannot resume {str(out)!r}: {STUDY} is invalid ({exc})") from None
        now = _arguments(trials, state, model, run, seed, preset, max_steps, config)
        if then != now:
            changed = sorted(k for k in set(then) | set(now) if then.get(k) != now.get(k))
            raise ConfigError(f"cannot resume {str(out)!r}: it holds a study of other arguments "
                              f"({', '.join(changed)}); resume with its own arguments or use a new --out")
    return config


def _arguments(trials, state, model, run, seed, preset, max_steps, config) -> dict[str, Any]:
    """What ``study.json`` records: the arguments and the run's whole config, as JSON reads them back."""
    return json.loads(json.dumps({"trials": trials, "state": state, "model": model,
                                  "run": None if run is None else str(Path(run).resolve()), "seed": seed,
                                  "preset": preset, "max_steps": max_steps, "config": config.to_dict()}))


def _number(text: str) -> Any:
    """A CSV cell as the number it was written from (int, then float), or the text itself."""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def _completed(out: Path) -> tuple[list, list, list, list]:
    """The rows of the trials that every table of `out` holds (0..k−1, the longest run from 0): those of a
    trial whose writing a kill cut short are dropped."""
    tables = {}
    for name in ("trials.csv", "decisions.csv", "box_path.csv", "oracle.csv"):
        path = out / name
        with open(path, newline="") if path.is_file() else io.StringIO("") as f:
            tables[name] = list(csv.DictReader(f))
    done = 0
    while all(any(r["trial"] == str(done) for r in rows) for rows in tables.values()):
        done += 1

    def kept(name):
        return [r for r in tables[name] if int(r["trial"]) < done]

    rows = [{k: (v if k == "failure" else _number(v)) for k, v in r.items()} for r in kept("trials.csv")]
    paths = [(int(r["trial"]), r["time_s"], r["box_x"], r["box_y"], r["box_yaw"]) for r in kept("box_path.csv")]
    oracle = [{**r, "nudge_m": float(r["nudge_m"]), "kept_last": int(r["kept_last"])} for r in kept("oracle.csv")]
    return rows, kept("decisions.csv"), paths, oracle


def _oracle_rows(trial: int, records: list) -> list[dict]:
    return [{"trial": trial, "step": k + 1, "actions": " ".join(map(str, r.actions)), "planar_reward": r.reward,
             "nudge_m": r.nudge, "kept_last": int(r.kept_last)} for k, r in enumerate(records)]


def _write_oracle(out: Path, rows: list[dict]) -> None:
    from sqkf.atomic import atomic_write_text

    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=ORACLE_FIELDS)
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(out / "oracle.csv", buf.getvalue())


def planar_success(task: Any, config: Any, model: str, layouts: list, seed: int) -> list[bool]:
    """Per layout, whether the oracle reaches the goal in the planar world of its `model` (``play_round``)."""
    from analysis.evaluate import play_round
    from analysis.oracle import PlanarLookaheadPolicy
    from tasks.planar import PlanarWorld

    world = PlanarWorld(task=task, config=dataclasses.replace(config.planar, robot_room=MODELS[model]))
    policy = PlanarLookaheadPolicy(world, robot_room=MODELS[model], planar=config.planar)
    rng = np.random.default_rng(seed)
    return [play_round(world, policy, rng, layout).success for layout in layouts]


def study(out: str | Path, trials: int = 15, state: str = "privileged", model: str = "paper-like",
          run: str | Path | None = None, seed: int = 10_000, preset: str = "realistic", max_steps: int = 0,
          progress: bool = False, resume: bool = False) -> dict[str, Any]:
    """Play the experiment's layouts with the oracle in MuJoCo and in the planar world; returns ``summary.json``.

    `resume`: go on with the study in `out` (same arguments, checked against its ``study.json``): the trials its
    tables hold are kept, the world's generator is advanced past them by resetting the world to their layouts
    (the only draws a trial takes from it), and the remaining trials are played as a whole run would play them.

    Raises:
        ConfigError: a bad argument (see :func:`check_arguments`); nothing is written.
    """
    from analysis.evaluate import TRIAL_FIELDS, _summary, _write_tables, experiment_task, mujoco_trial
    from analysis.factory import build_mujoco_world
    from analysis.oracle import PlanarLookaheadPolicy
    from sqkf.atomic import atomic_write_text
    from tasks.layout import LayoutStream

    config = check_arguments(out, trials, state, model, run, seed, preset, max_steps, resume)
    out = Path(out)
    rows, decisions, paths, oracle = _completed(out) if resume else ([], [], [], [])
    task = experiment_task(config.task)
    if max_steps:
        task = dataclasses.replace(task, max_decision_steps=max_steps)
    layouts = LayoutStream(task, seed, "evaluation").take(trials)
    planar = planar_success(task, config, model, layouts, seed)
    settings = dataclasses.replace(config.mujoco, state=state, preset=preset, wheel_friction=0.0)
    world = build_mujoco_world(task, settings)
    policy = PlanarLookaheadPolicy(world, robot_room=MODELS[model], planar=config.planar)
    # Written once the world and the oracle are built: a setting they refuse leaves `out` as it was.
    out.mkdir(exist_ok=True)
    atomic_write_text(out / STUDY, json.dumps(_arguments(trials, state, model, run, seed, preset, max_steps,
                                                         config), indent=2) + "\n")
    rng = np.random.default_rng(seed)
    for k, layout in enumerate(layouts):
        if k < len(rows):
            world.reset(rng, layout)  # a trial of the tables: its draws from the generator, nothing played
            continue
        row, steps, box_path = mujoco_trial(world, policy, rng, layout, k, False)
        rows.append(row)
        decisions += steps
        paths += box_path
        oracle += _oracle_rows(k, policy.records)
        _write_oracle(out, oracle)
        _write_tables(out, rows, decisions, paths)  # after every trial: a killed run keeps its trials
        if progress:
            print(f"trial {k}: planar {int(planar[k])}, " + ", ".join(
                f"{n} {row[n]:.3g}" if isinstance(row[n], float) else f"{n} {row[n]}" for n in TRIAL_FIELDS[1:]),
                file=sys.stderr)
    summary = _summary(rows, "planar_lookahead", state, preset, seed, math.nan, "")
    summary.update(qtables=None, threshold=None, model=model, run=None if run is None else str(run),
                   max_steps=max_steps,
                   fell_back_decisions=sum(any(f != "0" for f in d["fell_back"].split()) for d in decisions),
                   oracle={"nudged": sum(r["nudge_m"] > 0 for r in oracle),
                           "kept_last": sum(r["kept_last"] for r in oracle)},
                   planar={"successes": int(sum(planar)), "trials": trials,
                           "success_by_trial": [int(v) for v in planar]})
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    return summary


def summary_lines(summary: dict[str, Any]) -> list[str]:
    """The printed result: MuJoCo and planar successes, decisions, collisions, fall-backs."""
    c = summary["approach_collisions"]
    return [f"oracle ({summary['model']}, state {summary['state']}): MuJoCo {summary['successes']} of "
            f"{summary['trials']}, planar {summary['planar']['successes']} of {summary['planar']['trials']} "
            f"on the same layouts",
            f"decisions {summary['decisions']}, switches {summary['action_switches']}, box collisions "
            f"{summary['box_collisions']}, approach collisions robot-robot/robot-box/robot-obstacle "
            f"{c['robot_robot']}/{c['robot_box']}/{c['robot_obstacle']}",
            f"decisions with a robot pushed elsewhere (fell_back) {summary['fell_back_decisions']}; oracle starts "
            f"moved out of contact {summary['oracle']['nudged']}, last joint action kept "
            f"{summary['oracle']['kept_last']}"]


def main(argv=None) -> int:
    """Command line entry: prints the result; returns 0, or 2 after one error line for bad input."""
    parser = OneLineParser(prog="python -m analysis.tools.oracle_study", description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", required=True, help="new (or empty) directory for the tables")
    parser.add_argument("--trials", type=int, default=15, help="layouts of the experiment (default: 15)")
    parser.add_argument("--state", default="privileged", help="the robots' state source (default: privileged)")
    parser.add_argument("--model", default="paper-like", help="the oracle's planar model: paper-like or robot-room")
    parser.add_argument("--run", default=None, help="planar run directory whose task and physics to use")
    parser.add_argument("--seed", type=int, default=10_000, help="evaluation seed (default: 10000, as evaluate)")
    parser.add_argument("--preset", default="realistic", help="sensor noise preset (default: realistic)")
    parser.add_argument("--max-steps", type=int, default=0, help="decision cap per trial (0: the task's own)")
    parser.add_argument("--resume", action="store_true", help="go on with the study in --out (same arguments)")
    parser.add_argument("--no-progress", action="store_true", help="no per-trial lines")
    args = parser.parse_args(argv)
    try:
        summary = study(args.out, args.trials, args.state, args.model, args.run, args.seed, args.preset,
                        args.max_steps, progress=not args.no_progress, resume=args.resume)
    except ConfigError as e:
        print(f"oracle_study: error: {e}", file=sys.stderr)
        return 2
    print("\n".join(summary_lines(summary)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
