"""The `sqkf` command: train, compare, evaluate, plot, bench and demo.

Every input error is printed as one line, ``sqkf <command>: error: <what was wrong; what is accepted>``,
and the command exits with status 2 without leaving half-written files.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from sqkf.errors import SQKFError


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors."""

    def error(self, message: str) -> None:  # type: ignore[override]
        print(f"{self.prog}: error: {message}; see --help", file=sys.stderr)
        sys.exit(2)


def _parse_bool(text: str) -> bool:
    lowered = text.strip().lower()
    if lowered in ("true", "1", "yes"):
        return True
    if lowered in ("false", "0", "no"):
        return False
    raise argparse.ArgumentTypeError(f"invalid bool value {text!r} (accepted: true, false)")


def _flag_type(default: Any):
    """The argparse type of a flag whose field defaults to `default`; lists are comma-separated."""
    if isinstance(default, bool):
        return _parse_bool
    if isinstance(default, tuple):
        element = _flag_type(default[0]) if default else str

        def parse_list(text: str) -> tuple:
            return tuple(element(v.strip()) for v in text.split(",") if v.strip())

        parse_list.__name__ = f"comma-separated {getattr(element, '__name__', 'str')}"
        return parse_list
    return type(default)


def _dest(name: str) -> str:
    return "config__" + name.replace(".", "__")


def _add_config_flags(parser: argparse.ArgumentParser, exclude: tuple[str, ...] = ()) -> None:
    from analysis.config import leaves

    group = parser.add_argument_group(
        "run configuration (TrainConfig; nested fields have dotted names, and TOML tables [task], "
        "[task.reward_weights], [planar]; flags override --config)")
    for leaf in leaves():
        if leaf.name in exclude:
            continue
        default = leaf.default
        shown = ",".join(str(v) for v in default) if isinstance(default, tuple) else default
        metavar = "LIST" if isinstance(default, tuple) else type(default).__name__.upper()
        group.add_argument(f"--{leaf.name.replace('_', '-')}", dest=_dest(leaf.name), type=_flag_type(default),
                           default=None, metavar=metavar, help=f"{leaf.doc} (default: {shown})")
    group.add_argument("--config", type=str, default=None, metavar="FILE",
                       help="TOML or JSON file of TrainConfig fields; unknown keys are an error.")


def _config_values(args: argparse.Namespace, exclude: tuple[str, ...] = ()) -> dict[str, Any]:
    from analysis.config import leaves

    return {leaf.name: getattr(args, _dest(leaf.name)) for leaf in leaves()
            if leaf.name not in exclude and getattr(args, _dest(leaf.name), None) is not None}


def _cmd_train(args: argparse.Namespace) -> int:
    from analysis.config import load_config_file, make_config, merge
    from analysis.train import default_run_dir, load_run_config, train

    flags = _config_values(args)
    if args.resume:
        saved = load_run_config(args.resume)
        file_values = load_config_file(args.config) if args.config else {}
        config = make_config(merge(saved.to_dict(), file_values), **flags)
        run_dir = Path(args.resume)
    else:
        config = make_config(load_config_file(args.config) if args.config else {}, **flags)
        run_dir = Path(args.run_dir) if args.run_dir else default_run_dir(config, args.out)
    result = train(config, run_dir, resume=bool(args.resume), progress=not args.no_progress, record=args.record,
                   record_round=args.record_round)
    last = result.metrics["success"][-min(1000, config.rounds):]
    print(f"run directory: {result.run_dir}")
    if args.record is not None:
        print(f"recording: {args.record}")
    print(f"{result.decision_steps} decision steps in {result.wall_time:.1f} s; "
          f"success rate over the last {last.size} rounds: {last.mean():.3f}")
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from analysis.compare import VARIANTS, compare
    from analysis.config import load_config_file, make_config
    from sqkf.errors import ConfigError

    exclude = ("learner", "key_mode", "seed")
    if args.seeds < 1:
        raise ConfigError(f"--seeds must be >= 1, got {args.seeds}")
    unknown = [v for v in (args.variants or []) if v not in VARIANTS]
    if unknown:
        raise ConfigError(f"unknown variant(s) {', '.join(unknown)}; accepted: {', '.join(VARIANTS)}")
    base = make_config(load_config_file(args.config) if args.config else {}, **_config_values(args, exclude))
    result = compare(base, args.seeds, args.out, jobs=args.jobs, variants=args.variants,
                     progress=not args.no_progress, conditions=args.conditions, eval_layouts=base.eval_layouts,
                     threshold=args.threshold)
    print(result["table"])
    print(f"figure: {Path(args.out) / 'curves.png'}  table: {Path(args.out) / 'table.md'}  "
          f"conditions: {Path(args.out) / 'conditions.md'}")
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from analysis.evaluate import evaluate
    from analysis.train import load_run_config
    from sqkf.errors import ConfigError

    if args.world == "mujoco":
        return _evaluate_mujoco(args)

    run = Path(args.qtables)
    if args.record is not None:
        from analysis.io.recording import check_new_recording

        if not (run.is_dir() and (run / "config.json").is_file()):
            raise ConfigError(f"--record needs a run directory (config.json, qtables.npz), got {str(run)!r}")
        check_new_recording(args.record)
    config = load_run_config(run) if run.is_dir() and (run / "config.json").is_file() else None
    result = evaluate(args.qtables, rounds=args.rounds, seed=args.seed, threshold=args.threshold, config=config)
    if args.record is not None:
        from analysis.io.planar_recording import record_run_round

        print(f"recorded one greedy round: {record_run_round(run, Path(args.record), args.seed)}")
    for name, r in result.items():
        print(f"{name:>15}: success rate {r['success_rate']:.3f}, {r['mean_steps']:.1f} steps per round, "
              f"{r['action_changes_per_round']:.1f} formation changes per round")
    return 0


def _evaluate_mujoco(args: argparse.Namespace) -> int:
    from datetime import UTC, datetime

    from analysis.evaluate import evaluate_mujoco

    out = args.out or f"runs/evaluate__mujoco__{args.seed}__{datetime.now(UTC).strftime('%Y%m%dT%H%M%S')}"
    s = evaluate_mujoco(args.qtables, out, trials=args.trials, policy=args.policy, state=args.state,
                        preset=args.preset, seed=args.seed, threshold=args.threshold,
                        wheel_friction=args.wheel_friction, max_steps=args.max_steps, progress=not args.no_progress,
                        record=args.record, record_trial=args.record_trial)
    c, t = s["approach_collisions"], s["completion_time_s"]
    span = f"{t['min']:.0f}-{t['max']:.0f} s (simulated)" if s["successes"] else "none"
    print(f"{s['successes']} of {s['trials']} trials reached the goal; completion time of the successes "
          f"{span}; {s['decisions']} decisions, {s['action_switches']} "
          f"action switches; approach collisions: robot-robot {c['robot_robot']}, robot-box {c['robot_box']}, "
          f"robot-obstacle {c['robot_obstacle']}; box collisions {s['box_collisions']}; mean final localization "
          f"error {s['mean_localization_error_m']:.3f} m; wall time {s['wall_time_s']:.0f} s")
    print(f"tables: {Path(out) / 'trials.csv'}, {Path(out) / 'decisions.csv'}, {Path(out) / 'box_path.csv'}")
    if args.record is not None:
        print(f"recording of trial {args.record_trial}: {args.record}")
    return 0


def _cmd_transfer(args: argparse.Namespace) -> int:
    from analysis.transfer import transfer

    result = transfer(args.run_dir, args.out, trials=args.trials, max_steps=args.max_steps,
                      finetune_rounds=args.finetune_rounds, gap_steps=args.gap_steps, seed=args.seed,
                      progress=not args.no_progress)
    print((Path(args.out) / "transfer.md").read_text())
    print((Path(args.out) / "reward_gap.md").read_text())
    print(f"figure: {Path(args.out) / 'transfer.png'}; {len(result['cells'])} cells")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from analysis import bench

    return bench.main(args.which, quick=args.quick)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="sqkf", description="Sequential Q-learning with Kalman-filtered rewards: "
                     "multirobot box pushing in a planar and a MuJoCo world.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("train", help="train one learner in the planar or the MuJoCo world",
                       description="Train one learner; writes a run directory with metrics, Q-tables, "
                       "checkpoints and figures.")
    _add_config_flags(p)
    p.add_argument("--out", default="runs", help="parent folder of new run directories (default: runs)")
    p.add_argument("--run-dir", default=None, help="exact run directory (default: "
                   "OUT/{world}__{variant}__{seed}__{time}, variant e.g. sqkf[state])")
    p.add_argument("--resume", default=None, metavar="RUN_DIR", help="continue a killed run from its checkpoint")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--record", default=None, metavar="FILE.mcap",
                   help="--world mujoco: record one round, as it is played, to this new MCAP file")
    p.add_argument("--record-round", type=int, default=None, metavar="N",
                   help="the round --record receives, 0-based (default: the last)")
    p.set_defaults(func=_cmd_train)

    p = sub.add_parser("compare", help="every learner on the same seeds, in parallel",
                       description="Train every learner variant on seeds 0..N-1; write curves.png, "
                       "table.md and table.csv.")
    _add_config_flags(p, exclude=("learner", "key_mode", "seed"))
    p.add_argument("--seeds", type=int, default=10, help="number of seeds (default: 10)")
    p.add_argument("--jobs", type=int, default=None, help="parallel runs (default: all cores)")
    p.add_argument("--variants", nargs="+", default=None,
                   help="variants to run (default: every learner at its defaults, SQKF with the state key; "
                        "others: sqkf[state_action], sqkf[index])")
    from analysis.compare import CONDITIONS

    p.add_argument("--conditions", nargs="+", default=["none"], choices=CONDITIONS,
                   help="noise conditions, each run on the same paired seeds (default: none)")
    p.add_argument("--threshold", type=float, default=0.0,
                   help="threshold-keep rule of the evaluation: choose anew below this reward (default: 0)")
    p.add_argument("--out", default="runs/compare", help="output folder (default: runs/compare)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_compare)

    p = sub.add_parser("evaluate", help="play trained Q-tables greedily (and with the threshold-keep rule)")
    p.add_argument("qtables", help="a run directory or a qtables.npz file")
    p.add_argument("--rounds", type=int, default=200, help="rounds to play (default: 200)")
    p.add_argument("--seed", type=int, default=10_000,
                   help="seed of the evaluation layout stream, disjoint from every training stream (default: 10000)")
    p.add_argument("--threshold", type=float, default=0.0,
                   help="threshold-keep rule: choose anew when the last reward fell below this (default: 0)")
    p.add_argument("--record", default=None, metavar="FILE.mcap",
                   help="also record a round to this new MCAP file: planar, one greedy round of the run's tables; "
                   "mujoco, the trial --record-trial as it is played")
    p.add_argument("--world", default="planar", choices=("planar", "mujoco"),
                   help="planar: greedy and threshold-keep success rates; mujoco: the paper's experiment, the "
                   "robots' controllers carry out the decisions in physics (default: planar)")
    m = p.add_argument_group("--world mujoco (the paper's experiment: one obstacle on the box's path)")
    m.add_argument("--trials", type=int, default=15, help="trials (default: 15, as in the paper)")
    m.add_argument("--policy", default="threshold", help="threshold (keep unless the last reward fell below "
                   "--threshold; the paper's) or greedy (default: threshold)")
    m.add_argument("--state", default="sensed", help="world-state source: sensed (laser, dead reckoning; the "
                   "obstacle is unknown at the start), perceived (camera blobs fused with laser) or privileged "
                   "(ground truth) (default: sensed)")
    m.add_argument("--preset", default="realistic", help="sensor noise preset: perfect, realistic or noisy")
    m.add_argument("--wheel-friction", type=float, default=0.0,
                   help="fixed wheel-floor friction; 0 keeps the randomized range (default: 0)")
    m.add_argument("--max-steps", type=int, default=0,
                   help="cap on decisions per trial below the task's own (0: the task's, 100)")
    m.add_argument("--record-trial", type=int, default=0, metavar="K",
                   help="the trial --record receives, 0-based (default: 0, the first)")
    m.add_argument("--out", default=None, help="output directory (default: runs/evaluate__mujoco__SEED__TIME)")
    m.add_argument("--no-progress", action="store_true", help="no per-trial lines on stderr")
    p.set_defaults(func=_cmd_evaluate)

    p = sub.add_parser("transfer", help="sim-to-real study: planar tables in MuJoCo, fine-tuned tables, reward gap",
                       description="Evaluate a planar run's tables in the MuJoCo world under two presets, two "
                       "wheel frictions and two state sources, against tables fine-tuned in physics, and measure "
                       "the reward gap; writes transfer.csv/.md, reward_gap.csv/.md and transfer.png. Run it "
                       "again with the same arguments on a killed study's --out to resume it: the fine-tuning "
                       "run continues from its checkpoint, finished cells are reused, an unfinished cell reruns, "
                       "the reward gap continues from its last finished episode.")
    p.add_argument("run_dir", help="a finished planar run directory of `sqkf train`")
    p.add_argument("--out", default="runs/transfer",
                   help="output directory: new, empty, or a study of the same arguments to resume "
                   "(default: runs/transfer)")
    p.add_argument("--trials", type=int, default=1, help="trials per cell (default: 1; full study: 15)")
    p.add_argument("--max-steps", type=int, default=1, help="decisions per trial (default: 1; 0: the task's cap)")
    p.add_argument("--finetune-rounds", type=int, default=1, help="fine-tuning rounds in MuJoCo (default: 1)")
    p.add_argument("--gap-steps", type=int, default=6, help="decision steps of the reward gap (default: 6)")
    p.add_argument("--seed", type=int, default=10_000, help="evaluation layout seed (default: 10000)")
    p.add_argument("--no-progress", action="store_true", help="no per-cell lines")
    p.set_defaults(func=_cmd_transfer)

    p = sub.add_parser("bench", help="benchmarks, printed side by side with their baselines")
    p.add_argument("which", nargs="?", default="default",
                   choices=("default", "planar", "train", "kalman", "physics", "mujoco", "sweep", "all"),
                   help="default: planar + train + kalman (the planar world's goals)")
    p.add_argument("--quick", action="store_true", help="shorter runs (for smoke tests; numbers are noisier)")
    p.set_defaults(func=_cmd_bench)

    from analysis import demo, plot_cli, recording_cli, sweep_cli, video_cli

    demo.register(sub)
    plot_cli.register(sub)
    recording_cli.register(sub)
    sweep_cli.register(sub)
    video_cli.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    from analysis.plot_cli import legacy_argv  # `sqkf plot RUN` still redraws a run's own figures

    parser = build_parser()
    args = parser.parse_args(legacy_argv(sys.argv[1:] if argv is None else list(argv)))
    try:
        return int(args.func(args) or 0)
    except SQKFError as exc:
        print(f"sqkf {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"sqkf {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
