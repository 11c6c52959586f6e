"""How much of the global reward's information about the robots' actions reaches a learner through its filter.

    python -m analysis.tools.filter_diagnostics --learner sqkf --condition action_noise --seeds 0 1 2
    python -m analysis.tools.filter_diagnostics --learner sqkf --condition action_noise --learn-from chosen
    python -m analysis.tools.filter_diagnostics --learner sqkf --key-mode index --condition action_noise --seeds 0

Each seed trains the learner in the planar world exactly as ``sqkf train`` does (the same config, world,
generators and layouts, and `analysis.train.play_learning_round` for every round), with the learner wrapped in
a probe that reads its reward filter just before and just after each update. With ``--learn-from chosen`` the
learner learns from the joint action it chose instead of the one the world executed (they differ only under
action noise); training always learns from the executed one.

Per seed it prints one row:

- **success first/last W**: training success over the first and the last W rounds, W = 500, or a third of
  the rounds for runs shorter than 1,500 rounds;
- **steps/round**: mean decision steps per round, all rounds;
- **noise moved a robot**: the share of decision steps, all rounds, where the executed joint action differs
  from the chosen one (action noise put some robot at another location);
- **state repeats**: the share of decision steps whose state equals the previous step's state in the same round;
- **max |Δr| on repeats** (filtered learners): the largest change of a robot's r_i = x(key) that the update
  of such a step made, |r_i − r_i,pre| with r_i,pre the filter's x(key) just before it [reward per step];
  with the paper's ``state`` key and Σ₂ = 0 it is 0 up to rounding, since the previous update made r(s) + b
  exactly known;
- **median gain, state changed** (filtered learners): the median of (r_i − r_i,pre) / ν over the other steps
  (|ν| > 1e-6), with ν = g − ĝ the innovation of robot i's filter, ĝ = Σ x(keys observed) + b + μ_b its
  prediction of g [dimensionless];
- **innovation reaching r** (filtered learners): Σ |r_i − r_i,pre| / Σ |ν| over steps and robots;
- **corr(r, g)**: the correlation of r_i with g over steps and robots (1 for learners that learn from g);
- **ends goal/stall/cap**: the shares of rounds that reached the goal, stalled, or ran to the step limit,
  all rounds;
- **choice changes on revisits**: the share of visits to a state seen before, in the last third of those
  visits, where the first robot of the sequence (robot 0 for non-sequential learners) chose another location
  than on its previous visit.

The state repeats, both gains, the innovation share and corr(r, g) are taken over the second half of the
decision steps. ``--out FILE.csv`` or ``FILE.json`` writes the rows (JSON also the config of each seed).
Each row also holds ``key_error``: the largest |x(key) − r_i| right after an update, a check that the probe
reads the keys the learner's filter updated (0 up to rounding).
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import sys
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from analysis.compare import CONDITIONS, condition_config
from analysis.config import TrainConfig, make_config
from analysis.factory import build_learner, build_world
from analysis.train import LEARN_FROM, play_learning_round
from sqkf.atomic import atomic_write_text
from sqkf.credit_filter import CreditLocalReward
from sqkf.errors import ConfigError
from sqkf.index_filter import IndexLocalReward
from sqkf.local_reward import KalmanLocalReward
from tasks.layout import LayoutStream

__all__ = ["DiagnosticRow", "Diagnosis", "diagnose", "filter_observations", "header_lines", "main", "row_line",
           "table_lines"]

#: Innovations at or below this size [reward per step] give no gain ratio.
MIN_INNOVATION = 1e-6
#: Success is taken over this many first and last rounds (a third of shorter runs).
SUCCESS_WINDOW = 500


@dataclass
class DiagnosticRow:
    """One seed's figures (see the module docstring). Shares in [0, 1]; NaN where a figure does not apply."""

    variant: str
    condition: str
    learn_from: str
    tau_min: float
    seed: int
    rounds: int
    window: int
    success_first: float
    success_last: float
    steps_per_round: float
    noise_moved: float
    state_repeats: float
    repeat_gain_max: float
    change_gain_median: float
    innovation_share: float
    corr_r_g: float
    ends_goal: float
    ends_stall: float
    ends_cap: float
    choice_changes: float
    key_error: float


@dataclass
class Diagnosis:
    """A seed's row with the per-round training metrics it came from.

    Attributes:
        row: The figures.
        config: The run's config.
        success: Per round, 1 where the box reached the goal (rounds,).
        steps: Per round, its decision steps (rounds,).
    """

    row: DiagnosticRow
    config: TrainConfig
    success: np.ndarray
    steps: np.ndarray


def filter_observations(learner: Any, spec: Any, state: int, indices: list[int]
                        ) -> list[tuple[Any, list[int], list[tuple[int, int]]]] | None:
    """What the learner's filters observe in this step: (filter, the keys its observation sums, and for each
    robot whose r_i it gives, (robot, its key)).

    Args:
        learner: A registered learner.
        spec: Its task spec (|S| and the action sets).
        state: The step's state.
        indices: Each robot's action as an index into its action set, world order.

    Returns:
        One entry per filter update of the step, or None for a learner that learns from g.

    Raises:
        ConfigError: a reward model whose keys this tool does not know.
    """
    model = getattr(learner, "reward_model", None)
    if model is None or not hasattr(model, "filters"):
        return None
    n, m = spec.n_robots, [len(a) for a in spec.action_sets]
    if isinstance(model, KalmanLocalReward) and model.key_mode == "state":
        return [(model.filters[0], [state], [(i, state) for i in range(n)])]
    if isinstance(model, KalmanLocalReward) or (isinstance(model, CreditLocalReward) and model.mode == "per_robot"):
        keys = [state * m[i] + indices[i] for i in range(n)]
        return [(model.filters[i], [keys[i]], [(i, keys[i])]) for i in range(n)]
    if isinstance(model, CreditLocalReward):  # joint: one filter, keys (i, s, a_i) in blocks of |S|·m_i
        offsets = np.concatenate(([0], np.cumsum([spec.n_states * k for k in m])))
        keys = [int(offsets[i]) + state * m[i] + indices[i] for i in range(n)]
        return [(model.filters[0], keys, list(enumerate(keys)))]
    if isinstance(model, IndexLocalReward):
        out, key = [], state
        for pos, robot in enumerate(learner.sequence):
            key = key * m[robot] + indices[robot]
            out.append((model.position_filters[pos], [key], [(robot, key)]))
        return out
    raise ConfigError(f"filter_diagnostics does not know the keys of reward model {type(model).__name__}")


class _World:
    """The world as `play_learning_round` sees it, recording whether each step executed the chosen actions."""

    def __init__(self, world: Any) -> None:
        self.world = world
        self.moved: list[bool] = []

    def reset(self, rng: np.random.Generator, layout: Any) -> Any:
        return self.world.reset(rng, layout)

    def step(self, actions: tuple[int, ...]) -> Any:
        result = self.world.step(actions)
        self.moved.append(tuple(result.info.get("actions", actions)) != tuple(actions))
        return result


class _Probe:
    """The learner as `play_learning_round` sees it, recording what its filter did at each step."""

    def __init__(self, learner: Any, spec: Any) -> None:
        self.learner, self.spec = learner, spec
        self.index = [{a: k for k, a in enumerate(s)} for s in spec.action_sets]
        self.round = 0
        self.states: list[int] = []
        self.rounds: list[int] = []
        self.g: list[float] = []
        self.r: list[np.ndarray] = []
        self.dr: list[np.ndarray] = []
        self.nu: list[np.ndarray] = []
        self.key_error = 0.0
        self.filtered = filter_observations(learner, spec, 0, [0] * spec.n_robots) is not None
        self._last_choice: dict[int, int] = {}
        self.choice_changed: list[bool] = []

    def act(self, state: int) -> Any:
        decision = self.learner.act(state)
        first = self.learner.sequence[0] if hasattr(self.learner, "sequence") else 0
        choice = decision.actions[first]
        previous = self._last_choice.get(state)
        if previous is not None:
            self.choice_changed.append(previous != choice)
        self._last_choice[state] = choice
        return decision

    def learn(self, state: int, actions: tuple[int, ...], reward: float, next_state: int, terminal: bool) -> Any:
        n = self.spec.n_robots
        observations = None
        if self.filtered:
            indices = [self.index[i][a] for i, a in enumerate(actions)]
            observations = filter_observations(self.learner, self.spec, state, indices)
            pre, nu = np.zeros(n), np.zeros(n)
            for f, keys, robot_keys in observations:
                innovation = float(reward) - (sum(f.reward(k) for k in keys) + f.b + f.mu_b)
                for robot, key in robot_keys:
                    pre[robot], nu[robot] = f.reward(key), innovation
        info = self.learner.learn(state, actions, reward, next_state, terminal)
        r = np.array(info.local_rewards, dtype=float)
        if observations is not None:
            for f, _, robot_keys in observations:
                for robot, key in robot_keys:
                    self.key_error = max(self.key_error, abs(f.reward(key) - r[robot]))
            self.dr.append(r - pre)
            self.nu.append(nu)
        self.states.append(state)
        self.rounds.append(self.round)
        self.g.append(float(reward))
        self.r.append(r)
        return info


def _corr(a: np.ndarray, b: np.ndarray) -> float:
    """Pearson correlation; NaN where either side is constant or empty."""
    if a.size < 2 or a.std() == 0.0 or b.std() == 0.0:
        return math.nan
    return float(np.corrcoef(a, b)[0, 1])


def _filter_figures(probe: _Probe, same: np.ndarray, late: np.ndarray) -> dict[str, float]:
    """The gains and the innovation share over the second half of the steps (NaN for unfiltered learners)."""
    nan = {"repeat_gain_max": math.nan, "change_gain_median": math.nan, "innovation_share": math.nan}
    if not probe.filtered or not late.any():
        return nan
    dr, nu = np.array(probe.dr), np.array(probe.nu)
    repeats = np.abs(dr[same & late])
    changed = ~same & late
    big = np.abs(nu[changed]) > MIN_INNOVATION
    ratios = dr[changed][big] / nu[changed][big]
    total = np.abs(nu[late]).sum()
    return {"repeat_gain_max": float(repeats.max()) if repeats.size else math.nan,
            "change_gain_median": float(np.median(ratios)) if ratios.size else math.nan,
            "innovation_share": float(np.abs(dr[late]).sum() / total) if total > 0 else math.nan}


def _row(config: TrainConfig, condition: str, learn_from: str, probe: _Probe, world: _World,
         success: np.ndarray, steps: np.ndarray, ends: np.ndarray) -> DiagnosticRow:
    """The figures of one finished run."""
    rounds = config.rounds
    window = SUCCESS_WINDOW if rounds >= 3 * SUCCESS_WINDOW else max(1, rounds // 3)
    states, rnd = np.array(probe.states), np.array(probe.rounds)
    same = np.zeros(states.size, dtype=bool)
    same[1:] = (states[1:] == states[:-1]) & (rnd[1:] == rnd[:-1])
    late = np.arange(states.size) >= states.size // 2
    r = np.array(probe.r)
    g = np.repeat(np.array(probe.g)[:, None], r.shape[1], axis=1)
    switches = np.array(probe.choice_changed, dtype=float)
    last_third = switches[switches.size - math.ceil(switches.size / 3):]
    return DiagnosticRow(
        variant=config.variant, condition=condition, learn_from=learn_from, tau_min=config.tau_min,
        seed=config.seed, rounds=rounds, window=window, success_first=float(success[:window].mean()),
        success_last=float(success[-window:].mean()), steps_per_round=float(steps.mean()),
        noise_moved=float(np.mean(world.moved)),
        state_repeats=float(same[late].mean()) if late.any() else math.nan,
        **_filter_figures(probe, same, late), corr_r_g=_corr(r[late].ravel(), g[late].ravel()),
        ends_goal=float((ends == 0).mean()), ends_stall=float((ends == 1).mean()),
        ends_cap=float((ends == 2).mean()),
        choice_changes=float(last_third.mean()) if last_third.size else math.nan,
        key_error=probe.key_error if probe.filtered else math.nan)


def diagnose(config: TrainConfig, condition: str = "none", learn_from: str = "executed") -> Diagnosis:
    """Train `config` in the planar world as ``sqkf train`` does and measure what its filter passes on.

    Args:
        config: The run, its condition's overrides already in (`analysis.compare.condition_config`).
        condition: The condition's name, for the row.
        learn_from: ``executed`` (as training) or ``chosen`` (see `analysis.train.play_learning_round`).

    Raises:
        ConfigError: a world other than planar, or a bad `learn_from`.
    """
    if config.world != "planar":
        raise ConfigError(f"filter_diagnostics trains in the planar world only, got world {config.world!r}")
    if learn_from not in LEARN_FROM:
        raise ConfigError(f"--learn-from must be one of {', '.join(LEARN_FROM)}, got {learn_from!r}")
    world = _World(build_world(config))
    rng = np.random.default_rng(config.seed)
    layouts = LayoutStream(config.task, config.seed)
    probe = _Probe(build_learner(config, world.world.spec, rng), world.world.spec)
    success = np.zeros(config.rounds)
    steps = np.zeros(config.rounds, dtype=np.int64)
    ends = np.zeros(config.rounds, dtype=np.int64)  # 0 goal, 1 stall, 2 step limit
    for rnd in range(config.rounds):
        probe.round = rnd
        rewards, _, _, _, result = play_learning_round(world, probe, rng, layouts.next(), learn_from=learn_from)
        steps[rnd], success[rnd] = len(rewards), float(result.info["success"])
        ends[rnd] = 0 if result.terminated else (1 if result.info["stalled"] else 2)
    return Diagnosis(_row(config, condition, learn_from, probe, world, success, steps, ends), config, success,
                     steps)


def _share(x: float) -> str:
    return "—" if math.isnan(x) else f"{x:.3f}"


def _small(x: float) -> str:
    return "—" if math.isnan(x) else ("0" if x == 0.0 else f"{x:.2g}")


def header_lines(row: DiagnosticRow) -> list[str]:
    """The line naming the run of `row` and the header of the Markdown table."""
    return [f"{row.variant}, condition {row.condition}, learns from the {row.learn_from} actions, "
            f"tau_min {row.tau_min:g}, {row.rounds} rounds (filter figures: second half of the steps)",
            "",
            f"| seed | success first/last {row.window} | steps/round | noise moved a robot | state repeats | "
            "max abs(dr) on repeats | "
            "median gain, state changed | innovation reaching r | corr(r, g) | ends goal/stall/cap | "
            "choice changes on revisits, last third |",
            "|---|---|---|---|---|---|---|---|---|---|---|"]


def row_line(r: DiagnosticRow) -> str:
    """`r` as one line of the Markdown table."""
    share = "—" if math.isnan(r.innovation_share) else f"{100 * r.innovation_share:.1f} %"
    corr = "—" if math.isnan(r.corr_r_g) else f"{r.corr_r_g:.2f}"
    return (f"| {r.seed} | {r.success_first:.3f} / {r.success_last:.3f} | {r.steps_per_round:.1f} | "
            f"{r.noise_moved:.3f} | {_share(r.state_repeats)} | {_small(r.repeat_gain_max)} | "
            f"{_small(r.change_gain_median)} | "
            f"{share} | {corr} | {r.ends_goal:.3f} / {r.ends_stall:.3f} / {r.ends_cap:.3f} | "
            f"{_share(r.choice_changes)} |")


def table_lines(rows: list[DiagnosticRow]) -> list[str]:
    """A Markdown table of `rows`, under a line naming the run (taken from the first row)."""
    return [*header_lines(rows[0]), *map(row_line, rows)] if rows else []


def _write(out: Path, results: list[Diagnosis]) -> None:
    """The rows as CSV (NaN as an empty cell) or JSON (NaN as null, with each seed's config)."""
    rows = [asdict(d.row) for d in results]
    clean = [{k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()} for row in rows]
    if out.suffix == ".json":
        payload = [{**row, "config": d.config.to_dict()} for row, d in zip(clean, results)]
        atomic_write_text(out, json.dumps(payload, indent=2) + "\n")
        return
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=[f.name for f in fields(DiagnosticRow)])
    writer.writeheader()
    writer.writerows({k: ("" if v is None else v) for k, v in row.items()} for row in clean)
    atomic_write_text(out, buf.getvalue())


class _BadArguments(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, not argparse's usage block
        raise _BadArguments(message)


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="python -m analysis.tools.filter_diagnostics", description=__doc__.split("\n\n")[0])
    p.add_argument("--learner", default="sqkf", help="a registered learner (default sqkf)")
    p.add_argument("--key-mode", default=None, help="sqkf only: state (default), state_action or index")
    p.add_argument("--condition", default="none", help=f"one of {', '.join(CONDITIONS)} (default none)")
    p.add_argument("--rounds", type=int, default=1500, help="training rounds per seed (default 1500)")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="run seeds (default 0 1 2)")
    p.add_argument("--learn-from", default="executed",
                   help="executed (default, what training does) or chosen: the joint action the learner learns from")
    p.add_argument("--tau-min", type=float, default=None, help="override of the temperature floor tau_min (> 0)")
    p.add_argument("--out", default=None, help="FILE.csv or FILE.json receiving the per-seed rows")
    return p


def _configs(args: argparse.Namespace) -> list[TrainConfig]:
    """One validated config per seed, or ConfigError naming what was wrong."""
    if args.key_mode is not None and args.learner != "sqkf":
        raise ConfigError(f"--key-mode applies to --learner sqkf only, got --learner {args.learner!r}")
    if args.learn_from not in LEARN_FROM:
        raise ConfigError(f"--learn-from must be one of {', '.join(LEARN_FROM)}, got {args.learn_from!r}")
    if len(set(args.seeds)) != len(args.seeds):
        raise ConfigError(f"--seeds must be distinct, got {' '.join(map(str, args.seeds))}")
    if args.condition not in CONDITIONS:
        raise ConfigError(f"unknown --condition {args.condition!r}; accepted: {', '.join(CONDITIONS)}")
    if args.out is not None:
        out = Path(args.out)
        if out.suffix not in (".csv", ".json"):
            raise ConfigError(f"--out must name a .csv or .json file, got {args.out!r}")
        if not out.parent.is_dir() or out.is_dir():
            raise ConfigError(f"--out {args.out!r}: its folder does not exist or it is a folder")
    base = {"learner": args.learner, "rounds": args.rounds, "key_mode": args.key_mode, "tau_min": args.tau_min,
            "eval_every": 0}
    return [condition_config(make_config(**base, seed=seed), args.condition) for seed in args.seeds]


def main(argv: list[str] | None = None) -> int:
    """Command line entry: prints the table; returns 0, or 2 after one error line for bad input."""
    try:
        args = _parser().parse_args(argv)
        configs = _configs(args)
    except (_BadArguments, ConfigError) as err:
        print(f"filter_diagnostics: error: {err}", file=sys.stderr)
        return 2
    results = []
    for config in configs:
        results.append(diagnose(config, args.condition, args.learn_from))
        lines = table_lines([results[0].row]) if len(results) == 1 else [row_line(results[-1].row)]
        print("\n".join(lines), flush=True)
    if args.out is not None:
        _write(Path(args.out), results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
