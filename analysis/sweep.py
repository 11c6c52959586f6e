"""Sweeps: learners × seeds × conditions, each cell one training run, locally or on a Dask cluster.

A *condition* is a set of config overrides (reward noise, action noise, friction, ...), named by dotted
:class:`~analysis.config.TrainConfig` field names; a short name that ends exactly one dotted name
(``reward_noise_std`` for ``planar.reward_noise_std``) is accepted too. The conditions of a sweep are the
product of its grid axes. A *cell* is one (learner, condition, seed): a :class:`TrainConfig` and nothing
else, so its result is a pure function of its config (the planar world is bit-for-bit deterministic under a
seed), wherever it runs.

The out directory holds::

    cells/<cell>/run/          the cell's run directory (config.json, metrics.csv, qtables.npz, ...)
    cells/<cell>/result.json   its result row and its whole config, written atomically when it finished
    results.csv                one row per cell, in grid order (condition, learner, seed)
    success.png                success rate per learner per condition, mean with a 95% t-interval over seeds

Resuming: a cell whose ``result.json`` exists (and whose saved config equals the cell's) is skipped, so
running the same sweep again after a kill finishes only the missing cells; a cell killed halfway resumes
from its run's last checkpoint (:func:`analysis.train.train` with ``resume=True``).

Backends, one code path: the cells go through ``joblib.Parallel`` (results in completion order); locally
on a loky process pool of `workers` processes (1 runs in this process), or, with `scheduler`, on a Dask
distributed cluster after connecting a ``distributed.Client`` and selecting
``joblib.parallel_config(backend="dask")``. The results are gathered by this process, which writes every
``result.json``, ``results.csv`` and the figure; the workers write the run directories under the same path,
so on a cluster that path should be on a shared file system for the run directories to be kept (the
results table does not depend on it). Workers must have this project installed. Scripts that start a local
pool must guard their entry point with ``if __name__ == "__main__":``.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import io
import itertools
import json
import math
import os
import re
import shutil
import time
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import Any

import numpy as np

from analysis.config import TrainConfig
from sqkf.atomic import atomic_write_text
from sqkf.errors import ConfigError

RESULT = "result.json"
TABLE = "results.csv"
FIGURE = "success.png"

AXES = ("learner", "seed")
"""Fields that are axes of every sweep, so a condition may not set them."""

METRIC_COLUMNS = ("success_rate", "mean_return", "mean_reward_per_step", "mean_steps", "filter_error",
                  "decision_steps", "wall_time_s", "cpu_time_s")
"""The result columns of a cell, from its run's metrics over the last `last` rounds (decision_steps and the
times over the whole run): success rate, mean return per round, mean global reward per decision step, mean
decision steps per round, mean |r_i - d_i| (see :data:`analysis.train.METRICS`), total decision steps, wall
time [s] and CPU time of the thread that ran it [s] (less than the wall time when other work shares the
cores). Everything but the two times is a pure function of the cell's config."""

TIMES = ("wall_time_s", "cpu_time_s")
"""The columns that depend on where and when a cell ran."""


class SchedulerError(ConfigError):
    """The Dask scheduler address is malformed or the scheduler cannot be reached."""


# --------------------------------------------------------------------------------------------- the grid


def _leaf_defaults(cls: type = TrainConfig, prefix: str = "") -> dict[str, Any]:
    """Every leaf field of the (possibly nested) config dataclass by dotted name, with its default."""
    out: dict[str, Any] = {}
    for f in fields(cls):
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc]
        if is_dataclass(default):
            out.update(_leaf_defaults(type(default), f"{prefix}{f.name}."))
        else:
            out[prefix + f.name] = default
    return out


def resolve_key(key: str) -> str:
    """The dotted TrainConfig field that `key` names: itself, or the one dotted name it ends.

    Raises:
        ConfigError: `key` names no field, names more than one, or is a sweep axis (learner, seed).
    """
    leaves = _leaf_defaults()
    key = key.strip()
    if key in AXES:
        raise ConfigError(f"{key!r} is an axis of the sweep, not a condition; use --learners / --seeds")
    if key in leaves:
        return key
    matches = [name for name in leaves if name.endswith("." + key)]
    if len(matches) == 1:
        return matches[0]
    if len(matches) > 1:
        raise ConfigError(f"override key {key!r} is ambiguous; accepted: one of {', '.join(matches)}")
    raise ConfigError(f"unknown override key {key!r}; accepted: a dotted TrainConfig field such as rounds, "
                      "learning_rate or planar.reward_noise_std, or a short name ending one (see `sqkf train --help`)")


def parse_value(key: str, value: Any) -> Any:
    """`value` (a command-line string or a TOML value) as the type of the dotted field `key`.

    Raises:
        ConfigError: The value cannot be read as the field's type (bool, int, float, str or a list).
    """
    default = _leaf_defaults()[key]
    kind = type(default)
    if isinstance(default, tuple):
        items = value.split(",") if isinstance(value, str) else value
        if not isinstance(items, (list, tuple)):
            raise ConfigError(f"{key} takes a list, got {value!r}")
        return tuple(_scalar(key, type(default[0]), v) if default else v for v in items)
    return _scalar(key, kind, value)


def _scalar(key: str, kind: type, value: Any) -> Any:
    if isinstance(value, str) and kind is not str:
        text = value.strip()
        if kind is bool:
            if text.lower() in ("true", "1", "yes"):
                return True
            if text.lower() in ("false", "0", "no"):
                return False
            raise ConfigError(f"bad value {value!r} for {key}; accepted: true or false")
        try:
            number = kind(text)
        except ValueError:
            raise ConfigError(f"bad value {value!r} for {key}; accepted: a number of type {kind.__name__}") from None
        if kind is float and not math.isfinite(number):
            raise ConfigError(f"bad value {value!r} for {key}; accepted: a finite number")
        return number
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if not isinstance(value, kind) or (kind in (int, float) and isinstance(value, bool)):
        raise ConfigError(f"bad value {value!r} for {key}; accepted: a value of type {kind.__name__}")
    return value


def parse_seeds(text: str | int | Sequence[int]) -> tuple[int, ...]:
    """Seeds from ``"0-4"`` (inclusive), ``"0,3,7"``, ``"0-2,9"``, a single int or a list of ints.

    Raises:
        ConfigError: A malformed or descending range, a negative seed, or a repeated seed.
    """
    if isinstance(text, bool):
        raise ConfigError(f"bad seeds {text!r}; accepted: e.g. 0-4, 0,3,7 or a list of integers >= 0")
    if isinstance(text, int):
        items: list[int] = [text]
    elif isinstance(text, str):
        items = []
        for part in text.split(","):
            m = re.fullmatch(r"\s*(\d+)\s*(?:-\s*(\d+)\s*)?", part)
            if not m:
                raise ConfigError(f"bad seed range {text!r}; accepted: e.g. 0-4, 0,3,7 or 0-2,9 (integers >= 0)")
            lo, hi = int(m[1]), int(m[2]) if m[2] is not None else int(m[1])
            if hi < lo:
                raise ConfigError(f"bad seed range {part.strip()!r}: {hi} < {lo}; accepted: LOW-HIGH with LOW <= HIGH")
            items.extend(range(lo, hi + 1))
    elif isinstance(text, (list, tuple)) and all(isinstance(s, int) and not isinstance(s, bool) for s in text):
        items = list(text)
    else:
        raise ConfigError(f"bad seeds {text!r}; accepted: e.g. 0-4, 0,3,7 or a list of integers >= 0")
    if not items or min(items) < 0:
        raise ConfigError(f"bad seeds {text!r}; accepted: one or more integers >= 0")
    if len(set(items)) != len(items):
        raise ConfigError(f"seeds {text!r} repeat a seed; accepted: distinct seeds")
    return tuple(items)


def parse_learner(name: str) -> dict[str, Any]:
    """The config fields of a learner name: ``sqkf``, ``team_q``, ... or ``sqkf[state_action]`` (with its key).

    Raises:
        ConfigError: An unknown learner or key mode.
    """
    from sqkf import LEARNERS

    m = re.fullmatch(r"([a-z_]+)(?:\[([a-z_]+)\])?", name.strip())
    if not m or m[1] not in LEARNERS:
        raise ConfigError(f"unknown learner {name!r}; accepted: {', '.join(sorted(LEARNERS))} "
                          "(sqkf also as sqkf[state], sqkf[state_action] or sqkf[index])")
    if m[2] is None:
        return {"learner": m[1]}
    if m[1] != "sqkf":
        raise ConfigError(f"learner {name!r}: only sqkf takes a filter key, as sqkf[state], sqkf[state_action] "
                          "or sqkf[index]")
    return {"learner": "sqkf", "key_mode": m[2]}


def with_overrides(config: TrainConfig, overrides: Mapping[str, Any]) -> TrainConfig:
    """`config` with dotted-name `overrides` put in; every dataclass on the way re-validates itself."""
    top: dict[str, Any] = {}
    nested: dict[str, dict[str, Any]] = {}
    for name, value in overrides.items():
        head, _, rest = name.partition(".")
        if rest:
            nested.setdefault(head, {})[rest] = value
        else:
            top[head] = value
    for head, inner in nested.items():
        top[head] = with_overrides(getattr(config, head), inner)
    return dataclasses.replace(config, **top) if top else config


@dataclass(frozen=True)
class Condition:
    """One condition of a sweep: dotted-name overrides, e.g. ``{"planar.reward_noise_std": 0.1}``.

    Attributes:
        overrides: Dotted field name → value, in grid-axis order.
    """

    overrides: tuple[tuple[str, Any], ...] = ()

    @property
    def name(self) -> str:
        """``key=value`` pairs joined by ``,`` (``reward_noise_std=0.1``); ``base`` if there are none.

        Keys are shown by their last part unless two of them share it.
        """
        if not self.overrides:
            return "base"
        short = [k.rsplit(".", 1)[-1] for k, _ in self.overrides]
        keys = short if len(set(short)) == len(short) else [k for k, _ in self.overrides]
        return ",".join(f"{k}={_show(v)}" for k, (_, v) in zip(keys, self.overrides))


def _show(value: Any) -> str:
    if isinstance(value, tuple):
        return "+".join(map(_show, value))
    return str(value).lower() if isinstance(value, bool) else str(value)


@dataclass(frozen=True)
class Cell:
    """One sweep cell: a learner on a condition with a seed, and the config that alone defines its run.

    Attributes:
        learner: Learner label as given (``sqkf``, ``sqkf[state_action]``, ``team_q``, ...).
        condition: Its condition.
        seed: Its run seed.
        config: The whole validated run config.
    """

    learner: str
    condition: Condition
    seed: int
    config: TrainConfig

    @property
    def cell_id(self) -> str:
        """A file-name-safe, unique name: ``{learner}__{condition}__seed{seed}`` plus a short hash of the three."""
        identity = json.dumps([self.learner, [[k, _show(v)] for k, v in self.condition.overrides], self.seed])
        digest = hashlib.sha256(identity.encode()).hexdigest()[:8]
        slug = re.sub(r"[^A-Za-z0-9._=+-]+", "-", f"{self.learner}__{self.condition.name}")[:80]
        return f"{slug}__seed{self.seed}__{digest}"


@dataclass(frozen=True)
class SweepSpec:
    """What a sweep runs: learners × conditions × seeds on one base config.

    Attributes:
        learners: Learner labels (see :func:`parse_learner`).
        seeds: Run seeds.
        grid: Condition axes: dotted field name → its values; the conditions are their product.
        base: Dotted-name overrides applied to every cell (``rounds`` among them).
        last: Rounds at the end of each run over which the result columns are averaged (at most `rounds`).
    """

    learners: tuple[str, ...]
    seeds: tuple[int, ...]
    grid: tuple[tuple[str, tuple[Any, ...]], ...] = ()
    base: tuple[tuple[str, Any], ...] = ()
    last: int = 1000
    _cells: tuple[Cell, ...] = field(default=(), init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self.learners:
            raise ConfigError("a sweep needs at least one learner; accepted: e.g. --learners sqkf,team_q")
        if len(set(self.learners)) != len(self.learners):
            raise ConfigError(f"learners {', '.join(self.learners)} repeat a learner; accepted: distinct learners")
        if not self.seeds:
            raise ConfigError("a sweep needs at least one seed; accepted: e.g. --seeds 0-4")
        if isinstance(self.last, bool) or not isinstance(self.last, int) or self.last < 1:
            raise ConfigError(f"last must be an integer >= 1, got {self.last!r}")
        keys = [k for k, _ in self.grid]
        if len(set(keys)) != len(keys):
            raise ConfigError(f"grid axes {', '.join(keys)} repeat a key; accepted: each key once")
        for key, values in self.grid:
            if not values:
                raise ConfigError(f"grid axis {key} has no values; accepted: one or more values")
            if len(set(map(_show, values))) != len(values):
                raise ConfigError(f"grid axis {key} repeats a value; accepted: distinct values")
        overlap = set(keys) & {k for k, _ in self.base}
        if overlap:
            raise ConfigError(f"{', '.join(sorted(overlap))} is both a grid axis and a base override; accepted: one")
        object.__setattr__(self, "_cells", self._expand())

    def _expand(self) -> tuple[Cell, ...]:
        for key, _ in (*self.grid, *self.base):
            if key != resolve_key(key):
                raise ConfigError(f"internal: override key {key!r} is not a dotted field name")
        base = with_overrides(TrainConfig(), dict(self.base))
        learners = {name: parse_learner(name) for name in self.learners}
        cells = []
        for values in itertools.product(*(v for _, v in self.grid)):
            condition = Condition(tuple(zip((k for k, _ in self.grid), values)))
            try:
                with_condition = with_overrides(base, dict(condition.overrides))
            except ConfigError as exc:
                raise ConfigError(f"condition {condition.name}: {exc}") from None
            for name in self.learners:
                for seed in self.seeds:
                    config = dataclasses.replace(with_condition, seed=seed, **learners[name])
                    cells.append(Cell(name, condition, seed, config))
        if self.last > base.rounds:
            raise ConfigError(f"last must be <= rounds ({base.rounds}), got {self.last}")
        return tuple(cells)

    @property
    def cells(self) -> tuple[Cell, ...]:
        """Every cell, in grid order: condition, then learner, then seed."""
        return self._cells

    @property
    def conditions(self) -> list[Condition]:
        """The conditions, in grid order."""
        return list(dict.fromkeys(c.condition for c in self._cells))


def make_spec(learners: Iterable[str], seeds: Any, grid: Mapping[str, Iterable[Any]] | None = None,
              base: Mapping[str, Any] | None = None, last: int | None = None) -> SweepSpec:
    """A validated :class:`SweepSpec` from user input: keys are resolved, values parsed to their fields' types.

    Args:
        learners: Learner labels.
        seeds: See :func:`parse_seeds`.
        grid: Key → values (strings from the command line, or TOML values).
        base: Key → value for every cell (``rounds`` etc.).
        last: Averaging window [rounds]; default min(1000, rounds).

    Raises:
        ConfigError: Any bad learner, seed range, key or value, before anything runs.
    """
    resolved_grid: dict[str, tuple[Any, ...]] = {}
    for key, values in (grid or {}).items():
        name = resolve_key(key)
        if name in resolved_grid:
            raise ConfigError(f"grid key {key!r} names {name} twice; accepted: each key once")
        if isinstance(values, (str, int, float, bool)):
            values = [values]
        resolved_grid[name] = tuple(parse_value(name, v) for v in values)
    resolved_base = {}
    for key, value in (base or {}).items():
        name = resolve_key(key)
        resolved_base[name] = parse_value(name, value)
    rounds = with_overrides(TrainConfig(), resolved_base).rounds  # also checks the base first
    return SweepSpec(tuple(s.strip() for s in learners), parse_seeds(seeds), tuple(resolved_grid.items()),
                     tuple(resolved_base.items()), min(1000, rounds) if last is None else last)


# ---------------------------------------------------------------------------------------- one cell


def run_cell(config: TrainConfig, run_dir: str | Path, last: int) -> dict[str, Any]:
    """Train one cell in `run_dir` and return its metric columns (:data:`METRIC_COLUMNS`).

    A pure function of `config` and `last` apart from the times (:data:`TIMES`). A run directory left by a killed
    cell is resumed from its last checkpoint, which gives the same result as an uninterrupted run.

    Args:
        config: The cell's whole config.
        run_dir: Its run directory (created).
        last: Rounds at the end over which the columns are averaged, 1 <= last <= config.rounds.
    """
    from analysis.train import CONFIG, train

    run_dir = Path(run_dir)
    if run_dir.is_dir() and not (run_dir / CONFIG).is_file():
        shutil.rmtree(run_dir)  # no config.json: nothing of the run was written yet
    resume = (run_dir / CONFIG).is_file()
    t0, cpu0 = time.perf_counter(), time.thread_time()
    result = train(config, run_dir, resume=resume, progress=False, write_figures=False)
    wall, cpu = time.perf_counter() - t0, time.thread_time() - cpu0
    m = result.metrics
    tail = slice(config.rounds - last, config.rounds)
    steps, returns = m["steps"][tail], m["return"][tail]
    return {
        "success_rate": float(m["success"][tail].mean()),
        "mean_return": float(returns.mean()),
        "mean_reward_per_step": float(returns.sum() / steps.sum()),
        "mean_steps": float(steps.mean()),
        "filter_error": float(m["filter_error"][tail].mean()),
        "decision_steps": int(result.decision_steps),
        "wall_time_s": wall,
        "cpu_time_s": cpu,
    }


def _run_indexed(index: int, config: TrainConfig, run_dir: str, last: int) -> tuple[int, dict[str, Any]]:
    return index, run_cell(config, run_dir, last)


# -------------------------------------------------------------------------------------------- backends


def cpu_count() -> int:
    """The CPUs this process may run on (its affinity mask where the OS has one, else the CPU count)."""
    try:
        return len(os.sched_getaffinity(0)) or 1
    except AttributeError:  # not on every OS
        return os.cpu_count() or 1


def check_scheduler_address(address: str) -> str:
    """`address` if it reads ``tcp://HOST:PORT`` (or tls://, ucx://, inproc://); else SchedulerError."""
    host = r"(\[[0-9A-Fa-f:.]+\]|[^\s:/\[\]]+)"  # a name, an IPv4 address or a bracketed IPv6 address
    if not isinstance(address, str) or not re.fullmatch(rf"(tcp|tls|ucx)://{host}:\d{{1,5}}|inproc://\S+", address):
        raise SchedulerError(f"bad scheduler address {address!r}; accepted: tcp://HOST:PORT")
    return address


def connect(address: str, timeout: float = 10.0) -> Any:
    """A ``distributed.Client`` connected to the scheduler at `address`.

    Raises:
        SchedulerError: A malformed address, or no scheduler answered within `timeout` [s].
    """
    check_scheduler_address(address)
    try:
        from distributed import Client
    except ImportError:
        raise SchedulerError("--scheduler needs dask.distributed; accepted: pip install 'dask[distributed]'") from None
    try:
        return Client(address, timeout=timeout)
    except (OSError, TimeoutError) as exc:
        raise SchedulerError(f"cannot reach the Dask scheduler at {address} within {timeout:g} s "
                             f"({type(exc).__name__}); accepted: the address of a running scheduler") from None


def _execute(jobs: list[tuple[int, TrainConfig, str, int]], workers: int, client: Any | None) -> Iterator[
        tuple[int, dict[str, Any]]]:
    """Run the jobs through joblib; yield (index, columns) as each cell finishes.

    Locally: loky with `workers` processes (1: in this process). With `client`: the Dask backend on the
    cluster the client is connected to, one task per cell.
    """
    from joblib import Parallel, delayed, parallel_config

    calls = [delayed(_run_indexed)(*job) for job in jobs]
    if client is None:
        with parallel_config(backend="loky", n_jobs=workers):
            yield from Parallel(return_as="generator_unordered", batch_size=1)(calls)
        return
    with parallel_config(backend="dask", n_jobs=-1, wait_for_workers_timeout=60):
        yield from Parallel(return_as="generator_unordered", batch_size=1, pre_dispatch="all")(calls)


# ---------------------------------------------------------------------------------------- the sweep


@dataclass
class SweepReport:
    """What a sweep did.

    Attributes:
        out_dir: Its out directory.
        rows: One result row per cell, in grid order.
        ran: Ids of the cells run this time, in the order they finished.
        skipped: Ids of the cells whose results were already there.
        wall_time_s: Wall time of this call [s].
    """

    out_dir: Path
    rows: list[dict[str, Any]]
    ran: list[str]
    skipped: list[str]
    wall_time_s: float


def _config_json(config: TrainConfig) -> Any:
    return json.loads(json.dumps(dataclasses.asdict(config)))


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError):
        raise ConfigError(f"{str(path)!r} is not valid JSON; accepted: an out directory of this sweep") from None


def _read_done(cell: Cell, cell_dir: Path) -> dict[str, Any] | None:
    """The saved row of a finished cell, None if it has not finished; ConfigError if its config differs."""
    path = cell_dir / RESULT
    if not path.is_file():
        run_config = cell_dir / "run" / "config.json"  # a cell killed halfway resumes only with its own config
        if run_config.is_file() and _read_json(run_config) != _config_json(cell.config):
            raise ConfigError(f"{str(cell_dir)!r} was made with another config; accepted: the same sweep, "
                              "or another --out")
        return None
    saved = _read_json(path)
    try:
        row, config = saved["row"], saved["config"]
    except (KeyError, TypeError):
        raise ConfigError(f"{str(path)!r} is not a sweep result; accepted: an out directory of this sweep") from None
    if config != _config_json(cell.config):
        raise ConfigError(f"{str(cell_dir)!r} was made with another config; accepted: the same sweep, "
                          "or another --out")
    return row


def _row(cell: Cell, spec: SweepSpec, columns: Mapping[str, Any]) -> dict[str, Any]:
    row: dict[str, Any] = {"cell": cell.cell_id, "learner": cell.learner, "condition": cell.condition.name,
                           "seed": cell.seed}
    row.update({key: _show(value) for key, value in cell.condition.overrides})
    row.update({"rounds": cell.config.rounds, "last": spec.last})
    row.update({key: columns[key] for key in METRIC_COLUMNS})
    return row


def run_sweep(spec: SweepSpec, out_dir: str | Path, *, workers: int | None = None, scheduler: str | None = None,
              connect_timeout: float = 10.0, progress: bool = True, figure: bool = True) -> SweepReport:
    """Run every missing cell of `spec` into `out_dir`; write the results table and the figure.

    Every check (saved results that disagree with the spec, the scheduler) happens before anything is
    written.

    Args:
        spec: The sweep.
        out_dir: Out directory (created).
        workers: Local worker processes (default: :func:`cpu_count`); ignored with `scheduler`.
        scheduler: Address of a Dask scheduler, ``tcp://HOST:PORT``; None runs locally.
        connect_timeout: How long to wait for the scheduler to answer [s].
        progress: Show a progress bar on stderr.
        figure: Write ``success.png``.

    Raises:
        ConfigError: Bad `workers`, saved results from another config, an unreachable scheduler.
    """
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    if workers is None:
        workers = cpu_count()
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError(f"workers must be an integer >= 1, got {workers!r}")
    if not (isinstance(connect_timeout, (int, float)) and math.isfinite(connect_timeout) and connect_timeout > 0):
        raise ConfigError(f"connect_timeout must be a finite number > 0 [s], got {connect_timeout!r}")
    if out_dir.exists() and not out_dir.is_dir():
        raise ConfigError(f"out {str(out_dir)!r} exists and is not a directory; accepted: a directory")
    cells = spec.cells
    cell_dirs = [out_dir / "cells" / c.cell_id for c in cells]
    rows: list[dict[str, Any] | None] = []
    skipped = []
    for cell, cell_dir in zip(cells, cell_dirs):
        columns = _read_done(cell, cell_dir)
        rows.append(None if columns is None else _row(cell, spec, columns))
        if columns is not None:
            skipped.append(cell.cell_id)
    todo = [i for i, r in enumerate(rows) if r is None]
    client = connect(scheduler, connect_timeout) if scheduler is not None and todo else None
    if scheduler is not None and not todo:
        check_scheduler_address(scheduler)
    ran: list[str] = []
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        # Absolute, so that workers with another working directory write where this process reads.
        jobs = [(i, cells[i].config, str((cell_dirs[i] / "run").resolve()), spec.last) for i in todo]
        where = scheduler if client is not None else f"{min(workers, max(len(todo), 1))} workers"
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=len(cells), initial=len(cells) - len(todo), desc=f"sweep ({where})", unit="cell",
                       dynamic_ncols=True)
        for index, columns in _execute(jobs, min(workers, max(len(todo), 1)), client):
            cell = cells[index]
            atomic_write_text(cell_dirs[index] / RESULT, json.dumps(
                {"row": columns, "config": _config_json(cell.config)}, indent=2) + "\n")
            rows[index] = _row(cell, spec, columns)
            ran.append(cell.cell_id)
            if bar is not None:
                bar.update(1)
        if bar is not None:
            bar.close()
    finally:
        if client is not None:
            client.close()
    done = [r for r in rows if r is not None]
    write_table(done, out_dir / TABLE)
    if figure:
        success_figure(done, out_dir / FIGURE)
    return SweepReport(out_dir, done, ran, skipped, time.perf_counter() - t0)


# --------------------------------------------------------------------------------- table and figure


def write_table(rows: Sequence[Mapping[str, Any]], path: str | Path) -> None:
    """Write the result rows as one CSV (atomically); columns are the union of the rows' keys, in order."""
    columns = list(dict.fromkeys(k for r in rows for k in r))
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, restval="", lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: repr(v) if isinstance(v, float) else v for k, v in r.items()})
    atomic_write_text(path, buf.getvalue())


def read_table(path: str | Path) -> list[dict[str, str]]:
    """The rows of a results table, as strings."""
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def mean_ci95(values: Sequence[float]) -> tuple[float, float]:
    """Mean and half-width of the 95% t-interval of `values` (half-width 0 for a single value)."""
    from scipy import stats

    x = np.asarray(values, float)
    if x.size < 2:
        return float(x.mean()), 0.0
    return float(x.mean()), float(stats.t.ppf(0.975, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size))


def summarize(rows: Sequence[Mapping[str, Any]], metric: str = "success_rate") -> dict[tuple[str, str], tuple[
        float, float, int]]:
    """(condition, learner) → (mean, 95% half-width, number of seeds) of `metric`, in table order."""
    groups: dict[tuple[str, str], list[float]] = {}
    for r in rows:
        groups.setdefault((str(r["condition"]), str(r["learner"])), []).append(float(r[metric]))
    return {k: (*mean_ci95(v), len(v)) for k, v in groups.items()}


def success_figure(rows: Sequence[Mapping[str, Any]], path: str | Path) -> None:
    """Bars of the success rate per learner, grouped by condition, with 95% t-intervals over seeds (cut to [0, 1])."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    stats = summarize(rows)
    conditions = list(dict.fromkeys(c for c, _ in stats))
    learners = list(dict.fromkeys(learner for _, learner in stats))
    width = 0.8 / max(len(learners), 1)
    fig, ax = plt.subplots(figsize=(max(5.0, 1.2 + 0.9 * len(conditions) * max(1, len(learners)) * 0.5), 3.6))
    for j, learner in enumerate(learners):
        xs, means, below, above = [], [], [], []
        for i, condition in enumerate(conditions):
            if (condition, learner) in stats:
                mean, half, _ = stats[(condition, learner)]
                xs.append(i - 0.4 + width * (j + 0.5))
                means.append(mean)
                below.append(min(half, mean))  # a rate's interval is cut to [0, 1]
                above.append(min(half, 1.0 - mean))
        ax.bar(xs, means, width=width * 0.92, yerr=[below, above], capsize=3, label=learner)
    seeds = max((n for _, _, n in stats.values()), default=0)
    last = rows[0]["last"] if rows else ""
    ax.set_xticks(range(len(conditions)), conditions, rotation=15 if len(conditions) > 3 else 0, fontsize=8)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel(f"success rate (last {last} rounds)")
    ax.set_title(f"sweep: mean and 95% interval over {seeds} seeds", fontsize=10)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    from sqkf.atomic import atomic_open

    with atomic_open(path, "wb") as f:
        f.write(buf.getvalue())
