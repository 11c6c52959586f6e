"""Periodic evaluation during training: greedy and threshold-keep play on a fixed set of unseen layouts.

Every `every` rounds the training loop hands its learner to :class:`PeriodicEvaluation`, which plays the
learner's current Q-tables, without exploration and without learning, on the same `layouts` rounds each
time: the first layouts of the evaluation stream ``LayoutStream(task, eval_seed, "evaluation")``, which no
training stream draws from, so no evaluation layout ever occurs in training. It plays each layout twice,
with the greedy policy and with the paper's threshold-keep policy (:class:`sqkf.ThresholdKeepPolicy`).

It leaves the run untouched: it plays in a world of its own (the run's task and planar settings, difference
rewards off since nothing reads them), draws the world's noise from a generator of its own that restarts
at every evaluation (so two evaluation points differ only by the tables), and copies the tables. A run
with evaluation therefore learns exactly what the same run without it learns (tested).

The curve (:class:`EvaluationCurve`) is written as ``evaluation.csv`` in the run directory, one row per
evaluation point; :func:`curves_over_seeds` reduces the curves of several seeds to a mean with a 95%
t-interval, the data of the evaluation panel of the comparison's figure.
"""

from __future__ import annotations

import csv
import dataclasses
import io
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from sqkf.errors import ConfigError

#: Evaluation seed shared by every run, so all learners and seeds are evaluated on the same layouts (the
#: default of ``sqkf evaluate`` too).
EVAL_SEED = 10_000
#: Columns of ``evaluation.csv``.
COLUMNS = ("round", "greedy_success", "greedy_steps", "keep_success", "keep_steps")
_NOISE_KEY = 0xE7A1  # spawn key of the evaluation world's noise generator


class EvaluationPoint(NamedTuple):
    """One evaluation of the tables after `round` training rounds.

    Attributes:
        round: Training rounds completed before the evaluation.
        greedy_success: Success rate of the greedy policy over the evaluation layouts, in [0, 1].
        greedy_steps: Mean decision steps per round of the greedy policy.
        keep_success: Success rate of the threshold-keep policy, in [0, 1].
        keep_steps: Mean decision steps per round of the threshold-keep policy.
    """

    round: int
    greedy_success: float
    greedy_steps: float
    keep_success: float
    keep_steps: float


class EvaluationCurve(NamedTuple):
    """The evaluation points of one run, as arrays of shape (n_points,), columns as :data:`COLUMNS`."""

    round: np.ndarray
    greedy_success: np.ndarray
    greedy_steps: np.ndarray
    keep_success: np.ndarray
    keep_steps: np.ndarray


def table_kind(learner_name: str) -> str:
    """The :class:`sqkf.GreedyPolicy` table kind of a learner name.

    Every sequential learner (with or without a filter, ``sqkf``, ``sqkf_credit``) keeps tables of the same
    layout and the greedy choice reads only the tables, so they all play as ``sequential_q``.
    """
    from sqkf import LEARNERS
    from sqkf.sequential import SequentialQLearner

    cls = LEARNERS.get(learner_name)
    return "sequential_q" if cls is not None and issubclass(cls, SequentialQLearner) else learner_name


def greedy_policy_of(learner: Any) -> Any:
    """A :class:`sqkf.GreedyPolicy` on copies of `learner`'s current tables (learner left as it was)."""
    from sqkf import GreedyPolicy

    order = getattr(learner, "sequence", None)
    tables = [np.array(t, dtype=float, copy=True) for t in learner.q_tables()]
    return GreedyPolicy(learner.spec, tables, table_kind(learner.name), order)


def greedy_policy_from_file(path: str | Path, spec: Any) -> Any:
    """A :class:`sqkf.GreedyPolicy` on a Q-table file's tables, checked against `spec`."""
    from sqkf import GreedyPolicy, load_q_tables

    f = load_q_tables(path, expected=spec)
    return GreedyPolicy(spec, f.tables, table_kind(f.header["learner"]), f.header["robot_order"])


class PeriodicEvaluation:
    """Evaluates a training run's tables every `every` rounds on a fixed set of evaluation layouts.

    The training loop calls it after each round (``evaluation(learner, completed_rounds)``); it evaluates
    when `completed_rounds` is a multiple of `every`.

    Args:
        config: The run's :class:`~analysis.config.TrainConfig` (its world, task and planar settings).
        every: Rounds between evaluations, >= 1.
        layouts: Number of evaluation layouts (rounds per policy per evaluation), >= 1.
        threshold: Reward below which the threshold-keep policy chooses anew.
        eval_seed: Seed of the evaluation layout stream and of the evaluation world's noise, >= 0.

    Raises:
        ConfigError: `every`, `layouts` or `eval_seed` out of range.
    """

    def __init__(self, config: Any, every: int, layouts: int = 100, threshold: float = 0.0,
                 eval_seed: int = EVAL_SEED) -> None:
        for name, value, low in (("every", every, 1), ("layouts", layouts, 1), ("eval_seed", eval_seed, 0)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
                raise ConfigError(f"{name} must be an integer >= {low}, got {value!r}")
        if not np.isfinite(threshold):
            raise ConfigError(f"threshold must be a finite number, got {threshold!r}")
        from analysis.factory import build_world
        from tasks.layout import LayoutStream

        self.every = int(every)
        self.threshold = float(threshold)
        self.eval_seed = int(eval_seed)
        quiet = dataclasses.replace(config, planar=dataclasses.replace(config.planar, difference_rewards=False))
        self.world = build_world(quiet)
        self.layouts = LayoutStream(config.task, self.eval_seed, "evaluation").take(int(layouts))
        self.points: list[EvaluationPoint] = []

    def due(self, completed_rounds: int) -> bool:
        """Whether an evaluation falls after `completed_rounds` rounds."""
        return completed_rounds > 0 and completed_rounds % self.every == 0

    def __call__(self, learner: Any, completed_rounds: int) -> EvaluationPoint | None:
        """Evaluate and record a point when one is due; None otherwise."""
        if not self.due(completed_rounds):
            return None
        point = self.evaluate(learner, completed_rounds)
        self.points.append(point)
        return point

    def evaluate(self, learner: Any, completed_rounds: int) -> EvaluationPoint:
        """Greedy and threshold-keep success and steps of `learner`'s current tables (not recorded)."""
        return self.evaluate_policy(greedy_policy_of(learner), completed_rounds)

    def evaluate_policy(self, greedy: Any, completed_rounds: int) -> EvaluationPoint:
        """Greedy and threshold-keep success and steps of a :class:`sqkf.GreedyPolicy` (not recorded)."""
        from sqkf import ThresholdKeepPolicy

        out = []
        memo = _Memo(greedy)  # one evaluation plays fixed tables: each state's greedy choice is computed once
        for policy in (memo, ThresholdKeepPolicy(memo, self.threshold)):
            rng = np.random.default_rng([self.eval_seed, _NOISE_KEY])
            rounds = [_play(self.world, policy, rng, layout) for layout in self.layouts]
            out += [float(np.mean([success for success, _ in rounds])), float(np.mean([n for _, n in rounds]))]
        return EvaluationPoint(int(completed_rounds), *out)

    @property
    def curve(self) -> EvaluationCurve:
        """The points recorded so far."""
        return curve_of(self.points)

    def state(self) -> dict[str, np.ndarray]:
        """The recorded points as arrays, for a checkpoint."""
        return dict(self.curve._asdict())

    def load(self, state: dict[str, Any]) -> None:
        """Restore the points of :meth:`state` (on resume)."""
        columns = [np.asarray(state[c]) for c in COLUMNS]
        self.points = [EvaluationPoint(int(r), *(float(v) for v in rest)) for r, *rest in zip(*columns)]

    def write_csv(self, path: str | Path) -> None:
        """Write the curve as ``evaluation.csv`` (atomically)."""
        from sqkf.atomic import atomic_write_text

        buf = io.StringIO()
        writer = csv.writer(buf)
        writer.writerow(COLUMNS)
        for p in self.points:
            writer.writerow(tuple(p))
        atomic_write_text(Path(path), buf.getvalue())


class _Memo:
    """A deterministic policy's choices, remembered per state (the tables do not change within an evaluation)."""

    def __init__(self, policy: Any) -> None:
        self.policy = policy
        self._choice: dict[int, Any] = {}

    def act(self, state: int) -> Any:
        decision = self._choice.get(state)
        if decision is None:
            decision = self._choice[state] = self.policy.act(state)
        return decision


def _play(world: Any, policy: Any, rng: np.random.Generator, layout: Any) -> tuple[bool, int]:
    """(success, decision steps) of one round, played as :func:`analysis.evaluate.play_round` plays it (the
    same choices, steps and draws) without keeping its poses and actions."""
    state = world.reset(rng, layout)
    keep = hasattr(policy, "threshold")
    if hasattr(policy, "reset"):
        policy.reset()
    last = None
    steps = 0
    while True:
        decision = policy.act(state, last) if keep else policy.act(state)
        result = world.step(decision.actions)
        steps += 1
        last = result.reward
        state = result.state
        if result.terminated or result.truncated:
            return bool(result.info["success"]), steps


def curve_of(points: list[EvaluationPoint]) -> EvaluationCurve:
    """The arrays of a list of points."""
    cols = list(zip(*points)) if points else [() for _ in COLUMNS]
    return EvaluationCurve(np.array(cols[0], dtype=np.int64), *(np.array(c, dtype=float) for c in cols[1:]))


def read_curve(path: str | Path) -> EvaluationCurve:
    """An ``evaluation.csv`` back as an :class:`EvaluationCurve`.

    Raises:
        ConfigError: the file is missing or lacks a column.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"no evaluation curve at {str(path)!r}; train with periodic evaluation on")
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    missing = [c for c in COLUMNS if rows and c not in rows[0]]
    if missing:
        raise ConfigError(f"{str(path)!r} lacks the columns {missing}; expected {list(COLUMNS)}")
    return curve_of([EvaluationPoint(int(r["round"]), *(float(r[c]) for c in COLUMNS[1:])) for r in rows])


def curves_over_seeds(curves: list[EvaluationCurve], column: str = "greedy_success") -> dict[str, np.ndarray]:
    """Mean and 95% t-interval half-width over seeds of one column, at each evaluation round.

    Args:
        curves: One curve per seed, all evaluated at the same rounds.
        column: One of :data:`COLUMNS` other than ``round``.

    Returns:
        ``{"round": (n_points,), "mean": (n_points,), "half": (n_points,), "values": (n_seeds, n_points)}``.

    Raises:
        ConfigError: no curves, an unknown column, or curves evaluated at different rounds.
    """
    from scipy import stats

    if not curves:
        raise ConfigError("curves_over_seeds needs at least one curve")
    if column not in COLUMNS[1:]:
        raise ConfigError(f"unknown column {column!r}; accepted: {', '.join(COLUMNS[1:])}")
    rounds = curves[0].round
    if any(not np.array_equal(c.round, rounds) for c in curves):
        raise ConfigError("the curves were evaluated at different rounds; use the same eval_every and rounds")
    values = np.stack([getattr(c, column) for c in curves])  # (n_seeds, n_points)
    n = values.shape[0]
    half = (stats.t.ppf(0.975, n - 1) * values.std(axis=0, ddof=1) / np.sqrt(n) if n > 1
            else np.zeros(values.shape[1]))
    return {"round": rounds, "mean": values.mean(axis=0), "half": half, "values": values}
