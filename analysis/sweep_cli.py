"""`sqkf sweep`: learners × seeds × conditions, locally on a process pool or on a Dask cluster.

Examples::

    sqkf sweep --learners sqkf,team_q --seeds 0-4 --set reward_noise_std=0,0.1 --rounds 2000 --out runs/noise
    sqkf sweep --file sweep.toml --scheduler tcp://10.0.0.5:8786
    sqkf sweep --file sweep.toml --seeds 0-9     # flags override the file; finished cells are kept

Each ``--set KEY=V1,V2,...`` adds one grid axis; the conditions are the product of the axes. ``--base
KEY=VALUE`` sets a field for every cell. KEY is a dotted TrainConfig field (``planar.action_noise_probability``)
or a short name that ends exactly one of them (``action_noise_probability``). A sweep file holds the same::

    learners = ["sqkf", "sqkf[state_action]", "team_q"]
    seeds = "0-4"                 # or [0, 1, 2, 3, 4]
    last = 500                    # rounds averaged for the result columns (default: min(1000, rounds))
    [base]
    rounds = 2000
    [grid]
    reward_noise_std = [0.0, 0.1]
    [grid.planar]                 # nested tables give dotted names: planar.action_noise_probability
    action_noise_probability = [0.0, 0.2]

Bad input (an unknown learner, a bad seed range, an unknown key, a bad value, an unreachable scheduler)
prints one line and exits with status 2 before anything is written.
"""

from __future__ import annotations

import argparse
import sys
import tomllib
from pathlib import Path
from typing import Any

from sqkf.errors import ConfigError

FILE_KEYS = ("learners", "seeds", "last", "base", "grid")
"""Top-level keys of a sweep file."""


def _flatten(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested TOML tables as dotted keys: ``{"planar": {"box_mass": [..]}}`` → ``{"planar.box_mass": [..]}``."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        if isinstance(value, dict):
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[prefix + key] = value
    return out


def load_sweep_file(path: str | Path) -> dict[str, Any]:
    """A sweep file's values (see the module docstring), with its keys checked.

    Raises:
        ConfigError: A missing or invalid file, or an unknown top-level key.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"sweep file {str(path)!r} does not exist")
    try:
        data = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"sweep file {str(path)!r} is not valid TOML: {exc}") from None
    unknown = sorted(set(data) - set(FILE_KEYS))
    if unknown:
        raise ConfigError(f"unknown key(s) {', '.join(unknown)} in sweep file {str(path)!r}; accepted: "
                          f"{', '.join(FILE_KEYS)}")
    for table in ("base", "grid"):
        if not isinstance(data.get(table, {}), dict):
            raise ConfigError(f"{table} in sweep file {str(path)!r} must be a table")
    learners = data.get("learners", [])
    if not isinstance(learners, list) or not all(isinstance(x, str) for x in learners):
        raise ConfigError(f"learners in sweep file {str(path)!r} must be a list of names")
    return {**data, "base": _flatten(data.get("base", {})), "grid": _flatten(data.get("grid", {}))}


def _pairs(items: list[str] | None, flag: str) -> dict[str, str]:
    out: dict[str, str] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise ConfigError(f"bad {flag} {item!r}; accepted: {flag} KEY=VALUE" + (",VALUE..." if flag == "--set"
                                                                                     else ""))
        out[key.strip()] = value.strip()
    return out


def spec_from_args(args: argparse.Namespace) -> Any:
    """The validated :class:`~analysis.sweep.SweepSpec` of the command line (file values, then flags)."""
    from analysis.sweep import make_spec, resolve_key

    data = load_sweep_file(args.file) if args.file else {"base": {}, "grid": {}}
    learners = args.learners.split(",") if args.learners is not None else data.get("learners", ["sqkf"])
    seeds = args.seeds if args.seeds is not None else data.get("seeds", "0")
    grid = {resolve_key(k): v for k, v in data["grid"].items()}
    grid.update({resolve_key(k): v.split(",") for k, v in _pairs(args.set, "--set").items()})
    base = {resolve_key(k): v for k, v in data["base"].items()}
    base.update({resolve_key(k): v for k, v in _pairs(args.base, "--base").items()})
    if args.rounds is not None:
        base["rounds"] = args.rounds
    last = args.last if args.last is not None else data.get("last")
    return make_spec(learners, seeds, grid, base, last)


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run the sweep; print one line per (condition, learner) and where the table and figure went."""
    from analysis.sweep import FIGURE, TABLE, run_sweep, summarize

    spec = spec_from_args(args)
    report = run_sweep(spec, args.out, workers=args.workers, scheduler=args.scheduler,
                       connect_timeout=args.connect_timeout, progress=not args.no_progress,
                       figure=not args.no_figure)
    print(f"{len(spec.cells)} cells: {len(report.ran)} run, {len(report.skipped)} already done; "
          f"{report.wall_time_s:.1f} s")
    for (condition, learner), (mean, half, n) in summarize(report.rows).items():
        print(f"  {condition:>32}  {learner:>20}: success {mean:.3f} ± {half:.3f} ({n} seeds, last {spec.last} rounds)")
    out = Path(args.out)
    print(f"table: {out / TABLE}" + ("" if args.no_figure else f"  figure: {out / FIGURE}"))
    return 0


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``sweep`` to the ``sqkf`` parser's subparsers."""
    p = subparsers.add_parser(
        "sweep", help="learners x seeds x conditions, locally or on a Dask cluster",
        description="Run learners x seeds x conditions, each cell a training run in its own run directory; "
        "write results.csv and success.png. Finished cells are skipped, so re-running after a kill finishes "
        "only the missing ones.", epilog="KEY: a dotted TrainConfig field (planar.reward_noise_std) or a "
        "short name ending exactly one (reward_noise_std); see `sqkf train --help`. List-valued fields "
        "(task.obstacle_count_range) take one value with --base A,B; sweep them in a file: [[1, 2], [3, 4]].")
    p.add_argument("--file", default=None, metavar="SWEEP.toml", help="sweep file (learners, seeds, last, "
                   "[base], [grid]); flags override it")
    p.add_argument("--learners", default=None, metavar="L1,L2",
                   help="comma-separated learners, sqkf[state_action] for SQKF's other filter key (default: sqkf)")
    p.add_argument("--seeds", default=None, metavar="RANGE", help="seeds, e.g. 0-4 or 0,3,7 (default: 0)")
    p.add_argument("--set", action="append", default=None, metavar="KEY=V1,V2",
                   help="a grid axis: the values of one config field (repeatable; conditions are the product)")
    p.add_argument("--base", action="append", default=None, metavar="KEY=VALUE",
                   help="a config field set in every cell (repeatable)")
    p.add_argument("--rounds", default=None, metavar="N", help="rounds per cell (default: the config's 10000)")
    p.add_argument("--last", type=int, default=None, metavar="N",
                   help="rounds at the end averaged for the results (default: min(1000, rounds))")
    p.add_argument("--out", default="runs/sweep", help="out directory (default: runs/sweep)")
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default: the CPU count)")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                   help="run on the Dask distributed scheduler at this address instead of locally")
    p.add_argument("--connect-timeout", type=float, default=10.0, metavar="S",
                   help="seconds to wait for the scheduler (default: 10)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-figure", action="store_true", help="no success.png")
    p.set_defaults(func=cmd_sweep)
    return p


def main(argv: list[str] | None = None) -> int:
    """``python -m analysis.sweep_cli ...``: the same as ``sqkf sweep ...``."""
    from analysis.subcommand import run_standalone

    return run_standalone("sweep", register, argv)


if __name__ == "__main__":
    sys.exit(main())
