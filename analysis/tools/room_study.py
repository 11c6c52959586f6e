"""Robot room in the planar world: what the learner gives up when robots need room to push.

    python -m analysis.tools.room_study --out runs/room_study [--seeds 7 8 9] [--rounds 10000]

For each seed it trains sequential Q (the learner of the README's experiment) in three planar worlds:

- ``paper-like``: the default world, whose robots are points on the box's faces;
- ``robot room``: ``--planar.robot-room true``, a robot pushes only where its body fits, else from another
  location by the MuJoCo executor's rule (``tasks.planar.robot_room``);
- ``robot room + walls``: the same with ``--task.state-encoding goal8_obstacle8_near1_walls``, whose state sees
  the arena's walls.

Each run's tables then play ``--eval-rounds`` unseen layouts in the world they were trained in, greedy and
threshold-keep (the paper's rule at threshold 0): the evaluation stream of ``sqkf evaluate`` (seed 10000), once
with the task's layouts and once with the paper's experiment's (one obstacle on the box's path, as
``sqkf evaluate --world mujoco`` plays them). Runs already in ``--out`` are reused, so an interrupted study
resumes; the table is printed and written as ``room_study.md`` and ``room_study.json``.
"""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

from analysis.subcommand import OneLineParser
from sqkf.atomic import atomic_write_text
from sqkf.errors import ConfigError, QTableFileError

__all__ = ["CONFIGURATIONS", "study", "table_lines", "main"]

#: The study's planar worlds: name -> (planar config changes, task config changes).
CONFIGURATIONS = {
    "paper-like": ({}, {}),
    "robot room": ({"robot_room": True}, {}),
    "robot room + walls": ({"robot_room": True}, {"state_encoding": "goal8_obstacle8_near1_walls"}),
}

_COLUMNS = ("greedy", "threshold_keep", "experiment_greedy", "experiment_threshold_keep")


def _run_dir(out: Path, name: str, seed: int) -> Path:
    return out / f"{name.replace(' + ', '_and_').replace(' ', '_')}__{seed}"


def _train(out: Path, name: str, seed: int, rounds: int, progress: bool) -> Path:
    """The run directory of configuration `name` and `seed`, trained unless it holds its tables already."""
    from analysis.config import TrainConfig
    from analysis.train import train

    run = _run_dir(out, name, seed)
    planar, task = CONFIGURATIONS[name]
    base = TrainConfig()
    config = dataclasses.replace(base, learner="sequential_q", rounds=rounds, seed=seed,
                                 planar=dataclasses.replace(base.planar, **planar),
                                 task=dataclasses.replace(base.task, **task))
    if (run / "qtables.npz").is_file():
        from sqkf import load_q_tables

        saved = load_q_tables(run / "qtables.npz").header.get("metadata", {}).get("config")
        if saved != json.loads(json.dumps(config.to_dict())):
            rounds_then = saved.get("rounds") if isinstance(saved, dict) else None
            raise ConfigError(f"{str(run)!r} holds tables of another configuration (trained {rounds_then} rounds, "
                              f"--rounds {rounds}); resume with the study's own arguments or use a new --out")
        return run
    if run.exists():  # a run killed before its tables: start it again
        import shutil

        shutil.rmtree(run)
    train(config, run, progress=progress, write_figures=False)
    return run


def _success(run: Path, rounds: int) -> dict[str, float]:
    """Greedy and threshold-keep success of `run`'s tables on the task's and the experiment's layouts."""
    from analysis.config import config_from_dict
    from analysis.evaluate import evaluate, experiment_task
    from sqkf import load_q_tables

    path = run / "qtables.npz"
    config = config_from_dict(load_q_tables(path).header["metadata"]["config"], source=str(path))
    standard = evaluate(path, rounds=rounds, config=config)
    experiment = evaluate(path, rounds=rounds, config=dataclasses.replace(config, task=experiment_task(config.task)))
    return {"greedy": standard["greedy"]["success_rate"],
            "threshold_keep": standard["threshold_keep"]["success_rate"],
            "experiment_greedy": experiment["greedy"]["success_rate"],
            "experiment_threshold_keep": experiment["threshold_keep"]["success_rate"]}


def study(out: str | Path, seeds=(7, 8, 9), rounds: int = 10_000, eval_rounds: int = 200,
          progress: bool = False) -> list[dict]:
    """Train (or reuse) and evaluate every configuration × seed; one row each (see the module docstring)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for name in CONFIGURATIONS:
        for seed in seeds:
            run = _train(out, name, int(seed), rounds, progress)
            rows.append({"configuration": name, "seed": int(seed), "run": str(run), **_success(run, eval_rounds)})
            if progress:
                print(f"{name} seed {seed}: " + ", ".join(f"{k} {rows[-1][k]:.3f}" for k in _COLUMNS),
                      file=sys.stderr)
    return rows


def table_lines(rows: list[dict]) -> list[str]:
    """A markdown table: per configuration the mean over seeds and the per-seed values of each column."""
    lines = ["| planar world | seeds | greedy | threshold-keep | experiment layouts: greedy | threshold-keep |",
             "|---|---|---|---|---|---|"]
    for name in CONFIGURATIONS:
        mine = [r for r in rows if r["configuration"] == name]
        if not mine:
            continue
        cells = []
        for column in _COLUMNS:
            values = [r[column] for r in mine]
            cells.append(f"**{np.mean(values):.2f}** ({' / '.join(f'{v:.2f}' for v in values)})")
        lines.append(f"| {name} | {', '.join(str(r['seed']) for r in mine)} | " + " | ".join(cells) + " |")
    return lines


def _check(args) -> None:
    if not args.seeds or any(s < 0 for s in args.seeds):
        raise ConfigError(f"--seeds must be integers >= 0, got {args.seeds}")
    if args.rounds < 1 or args.eval_rounds < 1:
        raise ConfigError(f"--rounds and --eval-rounds must be >= 1, got {args.rounds} and {args.eval_rounds}")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out must be a directory (new, or a study's to resume), got the file {str(out)!r}")
    if not out.parent.is_dir():
        raise ConfigError(f"--out's folder {str(out.parent)!r} does not exist")


def main(argv=None) -> int:
    """Command line entry: prints the table; returns 0, or 2 after one error line for bad input."""
    parser = OneLineParser(prog="python -m analysis.tools.room_study", description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", required=True, help="directory of the study's runs and tables (reused to resume)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[7, 8, 9], help="training seeds (default: 7 8 9)")
    parser.add_argument("--rounds", type=int, default=10_000, help="training rounds per run (default: 10000)")
    parser.add_argument("--eval-rounds", type=int, default=200, help="evaluation layouts per set (default: 200)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars or per-run lines")
    args = parser.parse_args(argv)
    try:
        _check(args)
        rows = study(args.out, args.seeds, args.rounds, args.eval_rounds, progress=not args.no_progress)
    except (ConfigError, QTableFileError) as e:
        print(f"room_study: {e}", file=sys.stderr)
        return 2
    lines = table_lines(rows)
    print("\n".join(lines))
    atomic_write_text(Path(args.out) / "room_study.md", "\n".join(lines) + "\n")
    atomic_write_text(Path(args.out) / "room_study.json", json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
