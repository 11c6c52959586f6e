"""`sqkf compare`: learner variants on the same paired seeds, under one or more noise conditions.

For each condition, each named variant (default: every learner once, :data:`DEFAULT_VARIANTS`) trains on seeds
0..seeds−1 with the base config's other settings. Seeds are paired: a run's layouts come from their own stream
(`tasks.layout.LayoutStream`), so the runs of all variants with seed k meet the same layouts in the same
order, and differences between variants at one seed are differences between learners only. After training,
each run's final tables play, greedily and with the threshold-keep rule, the same `eval_layouts` layouts of
the evaluation stream (never seen in training; :mod:`analysis.periodic_evaluation`).

**Conditions** (:data:`CONDITIONS`; the paper's premise is that g is the robots' reward plus a random walk):

==================  ==============================================================================
name                overrides
==================  ==============================================================================
``none``            none: the deterministic planar world
``random_walk``     b_t of paper eq. (4) with σ_w² = 0.1 per step (the filter's own start value)
``heavy_walk``      b_t with σ_w² = 1.0 per step
``action_noise``    each robot's chosen location is redrawn from the free ones with probability 0.1
                    (the draw may return it: it changes with probability 0.075, on 21% of steps for
                    some robot); learners learn from the executed locations
==================  ==============================================================================

**Outputs.** The condition ``none`` writes into `out_dir` itself (``runs/``, ``curves.png``, ``table.md``,
``table.csv``; the layout older compare folders have); any other condition into ``out_dir/<condition>/``.
``conditions.md`` and ``conditions.csv`` hold, for every condition, each variant's greedy success on the
evaluation layouts with a 95% t-interval over seeds, and the paired differences of the reference variant
(SQKF, ``sqkf[state]``) minus each other variant: the mean difference over seeds with its 95% t-interval,
the two-sided paired t-test's p-value and the count of seeds won, tied and lost. Completed runs are kept,
so an interrupted compare resumes where it stopped.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import os
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from analysis.config import TrainConfig, differences
from analysis.train import METRICS, load_run_config, train
from sqkf.atomic import atomic_write_text
from sqkf.errors import ConfigError

VARIANTS: dict[str, dict[str, Any]] = {
    "sqkf[state]": {"learner": "sqkf", "key_mode": "state"},
    "sqkf[state_action]": {"learner": "sqkf", "key_mode": "state_action"},
    "sqkf[index]": {"learner": "sqkf", "key_mode": "index"},
    "sqkf_credit": {"learner": "sqkf_credit"},
    "sequential_q": {"learner": "sequential_q"},
    "independent_q": {"learner": "independent_q"},
    "independent_q_chang": {"learner": "independent_q_chang"},
    "team_q": {"learner": "team_q"},
}
"""The compared variants: SQKF with the paper's two filter keys and the Q-table index key (``index``, beyond the
paper), the credit filter (beyond the paper), and the paper's baselines and ablations."""

DEFAULT_VARIANTS: tuple[str, ...] = ("sqkf[state]", "sqkf_credit", "sequential_q", "independent_q",
                                     "independent_q_chang", "team_q")
"""What ``compare`` runs when no variants are named: every learner at its defaults (SQKF with the paper's
``state`` key). The other SQKF keys run when named: the exact ``state_action`` filter costs about 9x the
``state`` key's time per run (its covariance grows with the keys seen)."""

CONDITIONS: dict[str, dict[str, Any]] = {
    "none": {},
    "random_walk": {"planar.reward_noise_std": math.sqrt(0.1)},
    "heavy_walk": {"planar.reward_noise_std": 1.0},
    "action_noise": {"planar.action_noise_probability": 0.1},
}
"""Noise conditions by name: dotted config overrides (see the module docstring)."""

#: The variant whose paired differences the tables report (the paper's SQKF).
REFERENCE = "sqkf[state]"
#: Name of each run's final evaluation file.
FINAL_EVALUATION = "final_evaluation.json"


def _has_key_window(variant: dict[str, Any]) -> bool:
    """Whether a :data:`VARIANTS` entry has the exact Kalman filter that ``kalman_keys`` (the key window)
    bounds."""
    return variant["learner"] == "sqkf" and variant.get("key_mode") in ("state", "state_action")


class PairedDifference(NamedTuple):
    """Paired difference a − b over seeds.

    Attributes:
        mean: Mean of a_k − b_k.
        half: Half-width of its 95% t-interval (0 with one seed).
        p_value: Two-sided paired t-test p-value (1.0 when every difference is 0, 0.0 when every difference is
            the same nonzero amount; nan with one seed).
        wins: Seeds with a_k > b_k.
        ties: Seeds with a_k == b_k.
        losses: Seeds with a_k < b_k.
    """

    mean: float
    half: float
    p_value: float
    wins: int
    ties: int
    losses: int


def paired_difference(a: Any, b: Any) -> PairedDifference:
    """The paired difference of two per-seed arrays of equal length (same seed at the same index).

    Raises:
        ConfigError: the arrays differ in length or are empty.
    """
    from scipy import stats

    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape or a.ndim != 1 or a.size == 0:
        raise ConfigError(f"paired samples must be two non-empty 1-D arrays of one length, got {a.shape} and {b.shape}")
    d = a - b
    wins, ties, losses = int((d > 0).sum()), int((d == 0).sum()), int((d < 0).sum())
    if d.size < 2:
        return PairedDifference(float(d.mean()), 0.0, math.nan, wins, ties, losses)
    sd = d.std(ddof=1)
    half = float(stats.t.ppf(0.975, d.size - 1) * sd / math.sqrt(d.size))
    if sd == 0.0:  # every seed differs by the same amount: t is 0 (no difference) or infinite
        p = 1.0 if d[0] == 0.0 else 0.0
    else:
        p = float(stats.ttest_rel(a, b).pvalue)
    return PairedDifference(float(d.mean()), half, p, wins, ties, losses)


def mean_ci(values: Any) -> tuple[float, float]:
    """Mean and the half-width of its 95% t-interval over seeds (0 with one value)."""
    from scipy import stats

    values = np.asarray(values, float)
    if values.size < 2:
        return float(values.mean()), 0.0
    half = stats.t.ppf(0.975, values.size - 1) * values.std(ddof=1) / np.sqrt(values.size)
    return float(values.mean()), float(half)


_mean_ci = mean_ci  # the name older callers use


def read_metrics(run_dir: Path) -> dict[str, np.ndarray]:
    with open(run_dir / "metrics.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return {m: np.array([float(r[m]) for r in rows]) for m in METRICS}


def final_evaluation(config: TrainConfig, run_dir: Path, layouts: int, threshold: float) -> dict[str, Any]:
    """Greedy and threshold-keep play of a finished run's tables on the evaluation layouts (cached in the run)."""
    from analysis.periodic_evaluation import EVAL_SEED, PeriodicEvaluation, greedy_policy_from_file

    path = run_dir / FINAL_EVALUATION
    key = {"layouts": layouts, "threshold": threshold, "eval_seed": EVAL_SEED}
    if path.is_file():
        saved = json.loads(path.read_text())
        if saved.get("key") == key:
            return saved
    evaluation = PeriodicEvaluation(config, every=1, layouts=layouts, threshold=threshold)
    greedy = greedy_policy_from_file(run_dir / "qtables.npz", evaluation.world.spec)
    point = evaluation.evaluate_policy(greedy, config.rounds)
    out = {"key": key, **point._asdict()}
    atomic_write_text(path, json.dumps(out, indent=2) + "\n")
    return out


def run_and_evaluate(config: TrainConfig, run_dir: Path, layouts: int, threshold: float) -> dict[str, Any]:
    """Train (or resume, or reuse) one run and evaluate its final tables: summary, metrics and evaluation."""
    summary_path = run_dir / "summary.json"
    if not (summary_path.is_file() and json.loads(summary_path.read_text()).get("complete")):
        resume = (run_dir / "config.json").is_file()
        train(config, run_dir, resume=resume, progress=False, write_figures=False)
    summary = json.loads(summary_path.read_text())
    evaluation = final_evaluation(config, run_dir, layouts, threshold)
    return {"summary": summary, "metrics": read_metrics(run_dir), "evaluation": evaluation, "run_dir": run_dir}


def condition_config(base: TrainConfig, condition: str) -> TrainConfig:
    """`base` with the overrides of a named condition.

    Raises:
        ConfigError: unknown condition.
    """
    from analysis.sweep import with_overrides

    if condition not in CONDITIONS:
        raise ConfigError(f"unknown condition {condition!r}; accepted: {', '.join(CONDITIONS)}")
    return with_overrides(base, CONDITIONS[condition])


def condition_dir(out_dir: Path, condition: str) -> Path:
    """Where a condition's runs, figure and table go: `out_dir` for ``none``, else ``out_dir/<condition>``."""
    return out_dir if condition == "none" else out_dir / condition


def compare(base: TrainConfig, seeds: int, out_dir: str | Path, *, jobs: int | None = None,
            variants: list[str] | None = None, progress: bool = True, conditions: list[str] | None = None,
            eval_layouts: int = 100, threshold: float = 0.0, reference: str = REFERENCE) -> dict[str, Any]:
    """Train every variant on seeds 0..seeds−1 under every condition; evaluate, tabulate and plot.

    Args:
        base: Settings shared by every run (its learner, key mode and seed are replaced).
        seeds: Number of paired seeds, >= 1.
        out_dir: Output folder (see the module docstring).
        jobs: Parallel runs (default: all cores).
        variants: Names of :data:`VARIANTS` (default: :data:`DEFAULT_VARIANTS`).
        progress: Show a progress bar.
        conditions: Names of :data:`CONDITIONS` (default: ``["none"]``).
        eval_layouts: Evaluation layouts each run's final tables play, >= 1.
        threshold: Reward below which the threshold-keep policy chooses anew.
        reference: The variant whose paired differences are reported (default SQKF, ``sqkf[state]``).

    Returns:
        ``{"rows": {condition: rows}, "paired": {condition: {baseline: {metric: PairedDifference}}},
        "table": the conditions table (markdown), "out_dir": out_dir}``.

    Raises:
        ConfigError: bad arguments, before anything runs; or a run directory made with another config.
    """
    from joblib import Parallel, delayed

    out_dir = Path(out_dir)
    names = list(variants or DEFAULT_VARIANTS)
    conditions = list(conditions or ["none"])
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise ConfigError(f"seeds must be an integer >= 1, got {seeds!r}")
    unknown = [v for v in names if v not in VARIANTS]
    if unknown:
        raise ConfigError(f"unknown variant(s) {', '.join(unknown)}; accepted: {', '.join(VARIANTS)}")
    if isinstance(eval_layouts, bool) or not isinstance(eval_layouts, int) or eval_layouts < 1:
        raise ConfigError(f"eval_layouts must be an integer >= 1, got {eval_layouts!r}")
    bases = {c: condition_config(base, c) for c in conditions}  # validates the condition names
    tasks = []
    for condition in conditions:
        for name in names:
            for seed in range(seeds):
                fields = dict(VARIANTS[name])
                if not _has_key_window(fields):  # the key window is sqkf's exact filter's
                    fields["kalman_keys"] = 0
                config = dataclasses.replace(bases[condition], seed=seed, **fields)
                run_dir = condition_dir(out_dir, condition) / "runs" / f"{base.world}__{name}__{seed}"
                tasks.append((condition, name, seed, config, run_dir))
    for *_, cfg, rd in tasks:
        if (rd / "config.json").is_file():
            saved = load_run_config(rd, action="compare into")
            if saved != cfg:
                raise ConfigError(f"{str(rd)!r} was made with another config (differs in "
                                  f"{differences(saved, cfg)}); compare into another --out")
    for condition in conditions:
        (condition_dir(out_dir, condition) / "runs").mkdir(parents=True, exist_ok=True)
    jobs = jobs or os.cpu_count() or 1
    parallel = Parallel(n_jobs=jobs, return_as="generator")
    results_iter = parallel(delayed(run_and_evaluate)(cfg, rd, eval_layouts, threshold) for *_, cfg, rd in tasks)
    if progress:
        from tqdm import tqdm

        results_iter = tqdm(results_iter, total=len(tasks), desc=f"compare ({jobs} jobs)", unit="run")
    results = list(results_iter)

    grouped: dict[str, dict[str, list[dict[str, Any]]]] = {c: {n: [] for n in names} for c in conditions}
    for (condition, name, *_), res in zip(tasks, results):
        grouped[condition][name].append(res)
    all_rows, all_paired = {}, {}
    for condition, by_variant in grouped.items():
        folder = condition_dir(out_dir, condition)
        _write_condition(folder, by_variant, base.rounds)
        all_rows[condition] = [_row(name, rs) for name, rs in by_variant.items()]
        all_paired[condition] = _paired(by_variant, reference)
    table = format_conditions(all_rows, all_paired, reference, seeds, eval_layouts, base.rounds)
    atomic_write_text(out_dir / "conditions.md", table)
    atomic_write_text(out_dir / "conditions.csv", _conditions_csv(all_rows, all_paired, reference))
    return {"rows": all_rows, "paired": all_paired, "table": table, "out_dir": out_dir}


def _per_seed(rs: list[dict[str, Any]], metric: str) -> np.ndarray:
    """One value per seed (seed order): an evaluation metric or a summary field."""
    if metric in ("greedy_success", "keep_success", "greedy_steps", "keep_steps"):
        return np.array([r["evaluation"][metric] for r in rs], float)
    return np.array([r["summary"][metric] for r in rs], float)


def _row(name: str, rs: list[dict[str, Any]]) -> dict[str, Any]:
    entries = rs[0]["summary"]["q_table_entries"]
    return {"variant": name, "seeds": len(rs),
            "greedy_success": mean_ci(_per_seed(rs, "greedy_success")),
            "keep_success": mean_ci(_per_seed(rs, "keep_success")),
            "greedy_steps": mean_ci(_per_seed(rs, "greedy_steps")),
            "success_last1000": mean_ci(_per_seed(rs, "last1000_success_rate")),
            "steps_last1000": mean_ci(_per_seed(rs, "last1000_mean_steps")),
            "filter_error_last1000": mean_ci(_per_seed(rs, "last1000_mean_filter_error")),
            "wall_time_s": mean_ci(_per_seed(rs, "wall_time_s")),
            "q_entries_per_robot": entries, "q_entries_total": int(sum(entries))}


def _paired(by_variant: dict[str, list[dict[str, Any]]], reference: str) -> dict[str, dict[str, PairedDifference]]:
    if reference not in by_variant:
        return {}
    ref = by_variant[reference]
    return {name: {m: paired_difference(_per_seed(ref, m), _per_seed(rs, m))
                   for m in ("greedy_success", "keep_success", "last1000_success_rate")}
            for name, rs in by_variant.items() if name != reference}


def _write_condition(folder: Path, by_variant: dict[str, list[dict[str, Any]]], rounds: int) -> None:
    """The figure, table.md and table.csv of one condition (the layout of older compare folders)."""
    from analysis import figures

    curves = {n: np.stack([np.stack([r["metrics"][k] for r in rs]) for k in ("steps", "success", "filter_error")])
              for n, rs in by_variant.items()}
    figures.compare_curves(curves, folder / "curves.png", keys=("steps", "success", "filter_error"))
    _evaluation_figure(folder, by_variant)
    rows = [_row(n, rs) for n, rs in by_variant.items()]
    atomic_write_text(folder / "table.md", format_table(rows, rounds))
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(("variant", "steps_mean", "steps_ci95", "success_mean", "success_ci95", "filter_error_mean",
                "filter_error_ci95", "greedy_success_mean", "greedy_success_ci95", "keep_success_mean",
                "keep_success_ci95", "q_entries_per_robot", "q_entries_total", "wall_time_s_mean", "seeds"))
    for r in rows:
        w.writerow((r["variant"], *r["steps_last1000"], *r["success_last1000"], *r["filter_error_last1000"],
                    *r["greedy_success"], *r["keep_success"], " ".join(map(str, r["q_entries_per_robot"])),
                    r["q_entries_total"], r["wall_time_s"][0], r["seeds"]))
    atomic_write_text(folder / "table.csv", buf.getvalue())


def _evaluation_figure(folder: Path, by_variant: dict[str, list[dict[str, Any]]]) -> None:
    """``evaluation.png``: training success and periodic evaluation success, when every run has a curve."""
    from analysis.periodic_evaluation import curves_over_seeds, read_curve

    paths = {n: [Path(r["run_dir"]) for r in rs] for n, rs in by_variant.items()}
    if not all((p / "evaluation.csv").is_file() for ps in paths.values() for p in ps):
        return
    import matplotlib.pyplot as plt

    from analysis.figures import _save, rolling_mean

    fig, axes = plt.subplots(1, 2, figsize=(13, 4.2), sharey=True)
    for name, rs in by_variant.items():
        train_success = rolling_mean(np.stack([r["metrics"]["success"] for r in rs]), 200).mean(axis=0)
        (line,) = axes[0].plot(np.arange(1, train_success.size + 1), train_success, lw=1.2, label=name)
        ev = curves_over_seeds([read_curve(p / "evaluation.csv") for p in paths[name]])
        axes[1].errorbar(ev["round"], ev["mean"], yerr=ev["half"], color=line.get_color(), lw=1.2, capsize=2)
    axes[0].set_title("training success (trailing mean over 200 rounds)")
    axes[1].set_title("greedy success on the evaluation layouts (95% interval)")
    for ax in axes:
        ax.set_xlabel("round")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("success rate")
    axes[0].legend(fontsize=8)
    _save(fig, folder / "evaluation.png")


def format_table(rows: list[dict[str, Any]], rounds: int) -> str:
    window = min(1000, rounds)
    head = (f"| variant | greedy success (eval) | keep success (eval) | training success (last {window}) | "
            f"steps per round (last {window}) | mean abs(r_i - d_i) (last {window}) | Q entries per robot | "
            "Q entries total | wall time per run [s] |\n|---|---|---|---|---|---|---|---|---|\n")
    lines = []
    for r in rows:
        per_robot = " / ".join(f"{e:,}" for e in r["q_entries_per_robot"])
        lines.append(f"| {r['variant']} | {_pm(r['greedy_success'])} | {_pm(r['keep_success'])} | "
                     f"{_pm(r['success_last1000'])} | {_pm(r['steps_last1000'], 1)} | "
                     f"{_pm(r['filter_error_last1000'])} | {per_robot} | {r['q_entries_total']:,} | "
                     f"{r['wall_time_s'][0]:.1f} |")
    return head + "\n".join(lines) + f"\n\n± is the 95% t-interval over {rows[0]['seeds']} seeds.\n"


def _pm(value: tuple[float, float], digits: int = 3) -> str:
    return f"{value[0]:.{digits}f} ± {value[1]:.{digits}f}"


def format_conditions(rows: dict[str, list[dict[str, Any]]], paired: dict[str, dict[str, dict[str, PairedDifference]]],
                      reference: str, seeds: int, eval_layouts: int, rounds: int) -> str:
    """The per-condition table: greedy success with intervals, and the reference's paired differences."""
    out = [f"Greedy success on {eval_layouts} evaluation layouts after {rounds:,} rounds, mean ± 95% t-interval "
           f"over {seeds} paired seeds; keep = threshold-keep policy.\n"]
    window = min(1000, rounds)
    for condition, condition_rows in rows.items():
        out.append(f"\n### condition: {condition} {_describe(condition)}\n\n"
                   f"| variant | greedy success | keep success | training success (last {window}) |\n|---|---|---|---|")
        out += [f"| {r['variant']} | {_pm(r['greedy_success'])} | {_pm(r['keep_success'])} | "
                f"{_pm(r['success_last1000'])} |" for r in condition_rows]
        if paired.get(condition):
            out.append(f"\n| {reference} minus | Δ greedy success | p (paired t) | wins / ties / losses | "
                       "Δ keep success | p |\n|---|---|---|---|---|---|")
            for name, diffs in paired[condition].items():
                g, k = diffs["greedy_success"], diffs["keep_success"]
                out.append(f"| {name} | {g.mean:+.3f} ± {g.half:.3f} | {_p(g.p_value)} | "
                           f"{g.wins} / {g.ties} / {g.losses} | {k.mean:+.3f} ± {k.half:.3f} | {_p(k.p_value)} |")
    return "\n".join(out) + "\n"


def _describe(condition: str) -> str:
    overrides = CONDITIONS[condition]
    return "(" + ", ".join(f"{k} = {v:.4g}" for k, v in overrides.items()) + ")" if overrides else "(no noise)"


def _p(p: float) -> str:
    return "n/a" if math.isnan(p) else f"{p:.3g}"


def _conditions_csv(rows: dict[str, list[dict[str, Any]]], paired: dict[str, dict[str, dict[str, PairedDifference]]],
                    reference: str) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(("condition", "variant", "greedy_success_mean", "greedy_success_ci95", "keep_success_mean",
                "keep_success_ci95", "training_success_mean", "training_success_ci95", f"diff_{reference}_minus",
                "diff_ci95", "p_paired_t", "wins", "ties", "losses", "seeds"))
    for condition, condition_rows in rows.items():
        for r in condition_rows:
            d = paired.get(condition, {}).get(r["variant"], {}).get("greedy_success")
            diff = (d.mean, d.half, d.p_value, d.wins, d.ties, d.losses) if d else ("", "", "", "", "", "")
            w.writerow((condition, r["variant"], *r["greedy_success"], *r["keep_success"], *r["success_last1000"],
                        *diff, r["seeds"]))
    return buf.getvalue()
