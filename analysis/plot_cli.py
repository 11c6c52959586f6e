"""`sqkf plot ...`: the paper's figures from run directories, compare folders and recordings.

=====================  ====================================  ==============================================
subcommand             input                                 figure
=====================  ====================================  ==============================================
``run RUN_DIR``        a training run directory              learning curve and filter trace (as before)
``curves DIR``         a ``sqkf compare`` out folder          every learner, mean and 95% interval over seeds
``trajectory REC``     a round's MCAP recording              the box's path and each decision (Fig. 3)
``actions REC``        a round's MCAP recording              each robot's pushing location per step (Fig. 4)
``filter SOURCE``      a recording (or a run directory)      r_i against d_i, and μ_b, σ_w² over time
``table-size``         nothing                               Q-table entries against robots, closed form and
                                                             measured
=====================  ====================================  ==============================================

``sqkf plot RUN_DIR`` (no subcommand) still means ``sqkf plot run RUN_DIR``: see :func:`legacy_argv`.
Bad input raises a :class:`~sqkf.errors.ConfigError`, which ``sqkf`` prints in one line before exiting with 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from sqkf.errors import ConfigError

SUBCOMMANDS = ("run", "curves", "trajectory", "actions", "filter", "table-size")


def legacy_argv(argv: list[str]) -> list[str]:
    """``["plot", RUN_DIR, ...]`` → ``["plot", "run", RUN_DIR, ...]``; any other argv unchanged.

    Keeps the older ``sqkf plot RUN_DIR`` working next to the subcommands.
    """
    if len(argv) >= 2 and argv[0] == "plot" and argv[1] not in SUBCOMMANDS and not argv[1].startswith("-"):
        return [argv[0], "run", *argv[1:]]
    return list(argv)


def parse_size(text: str) -> tuple[int, int]:
    """``"800x600"`` → (800, 600) [px]; both between 64 and 4096."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid size {text!r} (accepted: WIDTHxHEIGHT, e.g. 800x600)") from None
    if not (64 <= w <= 4096 and 64 <= h <= 4096):
        raise argparse.ArgumentTypeError(f"size {text!r} out of range (accepted: 64..4096 pixels each way)")
    return w, h


def _out(args: argparse.Namespace, default: Path) -> Path:
    out = Path(args.out) if args.out else default
    if out.suffix.lower() != ".png":
        raise ConfigError(f"--out must be a .png file, got {str(out)!r}")
    return out


def _ready(out: Path) -> Path:
    """Create `out`'s folder once the input has been read (bad input leaves nothing behind)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    return out


def _recording(path: str) -> Path:
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"no recording at {path!r}; pass an .mcap file written by a --record run")
    return p


def cmd_run(args: argparse.Namespace) -> int:
    """The run directory's learning curve and filter trace (``learning_curve.png``, ``filter_trace.png``)."""
    import numpy as np

    from analysis.compare import read_metrics
    from analysis.train import load_run_config, run_figures

    run = Path(args.run_dir)
    config = load_run_config(run, action="plot")
    if not (run / "metrics.csv").is_file() or not (run / "trace.npz").is_file():
        raise ConfigError(f"{str(run)!r} holds no metrics.csv and trace.npz: is the run complete?")
    out = Path(args.out) if args.out else run
    out.mkdir(parents=True, exist_ok=True)
    with np.load(run / "trace.npz", allow_pickle=False) as f:
        trace = {k: f[k] for k in f.files}
    summary = run / "summary.json"
    names = json.loads(summary.read_text()).get("robot_names", ()) if summary.is_file() else ()
    run_figures(out, config, read_metrics(run), trace, names)
    print(f"wrote {out / 'learning_curve.png'} and {out / 'filter_trace.png'}")
    return 0


def cmd_curves(args: argparse.Namespace) -> int:
    """Learning curves of every learner of a compare folder (``learning_curves.png`` in it)."""
    from analysis.figures import compare_curves
    from analysis.figures_learning import METRIC_KEYS, load_compare

    out = _out(args, Path(args.compare_dir) / "learning_curves.png")
    if args.window < 1:
        raise ConfigError(f"--window must be >= 1 round, got {args.window}")
    curves = load_compare(args.compare_dir)
    compare_curves(curves, _ready(out), window=args.window, keys=METRIC_KEYS)
    print(f"wrote {out}")
    return 0


def cmd_trajectory(args: argparse.Namespace) -> int:
    """The paper's Fig. 3 from a recording (``REC.trajectory.png`` beside it)."""
    from analysis.figures_round import load_round, trajectory

    rec = _recording(args.recording)
    if args.every < 1:
        raise ConfigError(f"--every must be >= 1, got {args.every}")
    out = _out(args, rec.with_suffix(".trajectory.png"))
    rnd = load_round(rec)
    trajectory(rnd, _ready(out), title=args.title, size_px=args.size, every=args.every)
    print(f"wrote {out} ({len(rnd.actions)} decisions)")
    return 0


def cmd_actions(args: argparse.Namespace) -> int:
    """The paper's Fig. 4 from a recording (``REC.actions.png`` beside it)."""
    from analysis.figures_round import action_history, load_round

    rec = _recording(args.recording)
    out = _out(args, rec.with_suffix(".actions.png"))
    rnd = load_round(rec)
    action_history(rnd, _ready(out), title=args.title, size_px=args.size)
    print(f"wrote {out} ({len(rnd.actions)} decisions, {len(rnd.robot_names)} robots)")
    return 0


def cmd_filter(args: argparse.Namespace) -> int:
    """r_i against d_i and the noise estimates from a recording, or r_i against d_i from a run's trace."""
    source = Path(args.source)
    if source.is_dir():
        import numpy as np

        from analysis.figures import filter_trace

        if not (source / "trace.npz").is_file():
            raise ConfigError(f"{str(source)!r} holds no trace.npz; pass a complete run directory or a recording")
        with np.load(source / "trace.npz", allow_pickle=False) as f:
            trace = {k: f[k] for k in f.files}
        summary = source / "summary.json"
        names = json.loads(summary.read_text()).get("robot_names", ()) if summary.is_file() else ()
        out = _out(args, source / "filter_trace.png")
        filter_trace(trace, _ready(out), names, title=args.title or str(source.name))
    else:
        from analysis.figures_filter import filter_estimates, load_filter

        rec = load_filter(_recording(args.source))
        out = _out(args, source.with_suffix(".filter.png"))
        filter_estimates(rec, _ready(out), title=args.title, size_px=args.size)
    print(f"wrote {out}")
    return 0


def cmd_table_size(args: argparse.Namespace) -> int:
    """Q-table entries against the number of robots (``runs/figures/table_size.png`` by default)."""
    from analysis.figures_table_size import table_size_figure, table_sizes

    if args.states is None:
        from tasks.box_task import BoxPushingTask

        args.states = BoxPushingTask().spec.n_states
    sizes = table_sizes(args.max_robots, args.measure_up_to, args.states, args.actions)
    out = _out(args, Path("runs") / "figures" / "table_size.png")
    table_size_figure(sizes, _ready(out), args.states, args.actions, size_px=args.size)
    for name, values in sizes.measured.items():
        closed = sizes.closed_form[name][:values.size]
        agree = "equal to" if (values == closed).all() else "DIFFERENT from"
        print(f"{name:>12}: measured {', '.join(f'{v:,}' for v in values)} entries for n = 1..{values.size}, "
              f"{agree} the closed form")
    print(f"wrote {out}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``plot`` with its subcommands to the ``sqkf`` parser's subparsers."""
    p = subparsers.add_parser("plot", help="figures from runs, compare folders and recordings",
                              description="Draw the paper's figures (PNG, headless). `sqkf plot RUN_DIR` "
                              "is short for `sqkf plot run RUN_DIR`.")
    sub = p.add_subparsers(dest="plot_command", required=True, parser_class=type(p))

    def common(q: argparse.ArgumentParser, size: str) -> None:
        q.add_argument("--out", "-o", default=None, help="the PNG to write")
        q.add_argument("--size", type=parse_size, default=parse_size(size), metavar="WxH",
                       help=f"PNG size in pixels (default: {size})")
        q.add_argument("--title", default="", help="figure title")

    q = sub.add_parser("run", help="a run directory's learning curve and filter trace")
    q.add_argument("run_dir", help="a completed run directory")
    q.add_argument("--out", default=None, help="folder for the PNGs (default: the run directory)")
    q.set_defaults(func=cmd_run)

    q = sub.add_parser("curves", help="learning curves of every learner, 95%% interval over seeds")
    q.add_argument("compare_dir", help="the --out folder of `sqkf compare` (condition none), or OUT/<condition>")
    q.add_argument("--out", "-o", default=None, help="the PNG (default: COMPARE_DIR/learning_curves.png)")
    q.add_argument("--window", type=int, default=200, help="trailing mean over this many rounds (default: 200)")
    q.set_defaults(func=cmd_curves)

    q = sub.add_parser("trajectory", help="the box's path with obstacles, goal and each decision (Fig. 3)")
    q.add_argument("recording", help="an .mcap recording of one round")
    common(q, "840x840")
    q.add_argument("--every", type=int, default=1, help="draw every N-th decision (default: 1)")
    q.set_defaults(func=cmd_trajectory)

    q = sub.add_parser("actions", help="each robot's pushing location per decision step (Fig. 4)")
    q.add_argument("recording", help="an .mcap recording of one round")
    common(q, "1080x600")
    q.set_defaults(func=cmd_actions)

    q = sub.add_parser("filter", help="filter estimate against difference reward; online noise estimates")
    q.add_argument("source", help="an .mcap recording of a learning round, or a run directory (trace.npz)")
    common(q, "1200x1080")
    q.set_defaults(func=cmd_filter)

    q = sub.add_parser("table-size", help="Q-table entries against robots, sequential vs team")
    common(q, "900x600")
    q.add_argument("--max-robots", type=int, default=6, help="closed form for 1..N robots (default: 6)")
    q.add_argument("--measure-up-to", type=int, default=4,
                   help="build the learners and count their entries for 1..N robots (default: 4, at most 5)")
    q.add_argument("--states", type=int, default=None, help="|S| (default: the default task's state encoding)")
    q.add_argument("--actions", type=int, default=6, help="pushing locations m (default: 6)")
    q.set_defaults(func=cmd_table_size)
    return p


def main(argv: list[str] | None = None) -> int:
    """``python -m analysis.plot_cli ...``: the same as ``sqkf plot ...``."""
    from analysis.subcommand import run_standalone

    return run_standalone("plot", register, argv, rewrite=legacy_argv)


if __name__ == "__main__":
    sys.exit(main())
