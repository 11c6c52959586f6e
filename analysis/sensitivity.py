"""Sensitivity of the learners to their settings: each factor changed alone from a base config, paired seeds.

A *factor* is one dotted config field (``learning_rate``, ``tau_min``, ``tau_decay``,
``task.state_encoding``, ...) and the values to try. Every value of every factor is one *cell*: the base
config with that one field changed, trained on seeds 0..seeds−1 (the layouts are paired across cells by
seed, see :mod:`analysis.compare`); the base config is a cell too. Each run's final tables play the
evaluation layouts greedily and with the threshold-keep rule (:func:`analysis.compare.final_evaluation`).

The table (``sensitivity.md`` / ``sensitivity.csv`` in `out_dir`) gives, per cell, the greedy and keep success
on the evaluation layouts, the training success over the last `window` rounds, and the trend of training
success, the last window minus the window that ends at the middle of the run (negative: the success
declined during training), each as the mean with a 95% t-interval over seeds, and the paired difference of
greedy success to the base cell with a paired t-test.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import os
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from analysis.compare import VARIANTS, mean_ci, paired_difference, run_and_evaluate
from analysis.config import TrainConfig, differences
from analysis.train import load_run_config
from sqkf.atomic import atomic_write_text
from sqkf.errors import ConfigError

#: The factors of issue 12's study and of the README's table: learning rate, τ floor and τ schedule, and the
#: state encoding.
DEFAULT_FACTORS: dict[str, tuple[Any, ...]] = {
    "learning_rate": (0.05, 0.1, 0.2),
    "tau_min": (0.01, 0.1, 0.3),
    "tau_decay": (0.999, 0.9999),
    "task.state_encoding": ("goal8_obstacle8", "goal8_obstacle8_near1"),
}


class Cell(NamedTuple):
    """One cell: a variant with one factor at one value (factor ``base``: the base config)."""

    variant: str
    factor: str
    value: Any

    @property
    def label(self) -> str:
        """``base`` or ``factor=value``."""
        return "base" if self.factor == "base" else f"{self.factor}={self.value}"


def cells(base: TrainConfig, variants: list[str],
          factors: dict[str, tuple[Any, ...]]) -> list[tuple[Cell, TrainConfig]]:
    """The cells and their configs, base first; a value equal to the base's is the base cell, not repeated.

    Raises:
        ConfigError: unknown variant, unknown field or a value the field rejects.
    """
    from analysis.sweep import with_overrides

    flat = base.flat()
    out: list[tuple[Cell, TrainConfig]] = []
    for variant in variants:
        if variant not in VARIANTS:
            raise ConfigError(f"unknown variant {variant!r}; accepted: {', '.join(VARIANTS)}")
        out.append((Cell(variant, "base", None), with_overrides(base, VARIANTS[variant])))
        for factor, values in factors.items():
            if factor not in flat:
                raise ConfigError(f"unknown factor {factor!r}; it must be a dotted config field, e.g. learning_rate")
            if not values:
                raise ConfigError(f"factor {factor!r} has no values")
            for value in values:
                if value == flat[factor]:
                    continue
                try:
                    config = with_overrides(base, {factor: value, **VARIANTS[variant]})
                except ConfigError as exc:
                    raise ConfigError(f"factor {factor}={value!r}: {exc}") from None
                out.append((Cell(variant, factor, value), config))
    return out


def sensitivity(base: TrainConfig, seeds: int, out_dir: str | Path, *, variants: list[str] | None = None,
                factors: dict[str, tuple[Any, ...]] | None = None, jobs: int | None = None, eval_layouts: int = 100,
                threshold: float = 0.0, window: int = 1000, progress: bool = True) -> dict[str, Any]:
    """Train every cell on seeds 0..seeds−1 and write the sensitivity table.

    Args:
        base: The base config (its seed is replaced).
        seeds: Paired seeds per cell, >= 1.
        out_dir: Output folder: ``runs/`` and the tables.
        variants: Names of :data:`analysis.compare.VARIANTS` (default: ``["sqkf[state]"]``).
        factors: Dotted field → values (default :data:`DEFAULT_FACTORS`).
        jobs: Parallel runs (default: all cores).
        eval_layouts: Evaluation layouts per run, >= 1.
        threshold: Reward below which the threshold-keep policy chooses anew.
        window: Rounds of the training-success windows, >= 1 (cut to half the rounds).
        progress: Show a progress bar.

    Returns:
        ``{"rows": [...], "table": markdown, "out_dir": out_dir}``.

    Raises:
        ConfigError: bad arguments, before anything runs; or a run directory made with another config.
    """
    from joblib import Parallel, delayed

    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise ConfigError(f"seeds must be an integer >= 1, got {seeds!r}")
    for name, value in (("eval_layouts", eval_layouts), ("window", window)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ConfigError(f"{name} must be an integer >= 1, got {value!r}")
    out_dir = Path(out_dir)
    grid = cells(base, list(variants or ["sqkf[state]"]), dict(factors or DEFAULT_FACTORS))
    runs = []
    for cell, config in grid:
        for seed in range(seeds):
            run_dir = out_dir / "runs" / f"{cell.variant}__{cell.label}__{seed}"
            runs.append((cell, seed, dataclasses.replace(config, seed=seed), run_dir))
    for _, _, cfg, rd in runs:
        if (rd / "config.json").is_file():
            saved = load_run_config(rd, action="run the sensitivity into")
            if saved != cfg:
                raise ConfigError(f"{str(rd)!r} was made with another config (differs in "
                                  f"{differences(saved, cfg)}); use another --out")
    (out_dir / "runs").mkdir(parents=True, exist_ok=True)
    jobs = jobs or os.cpu_count() or 1
    results_iter = Parallel(n_jobs=jobs, return_as="generator")(
        delayed(run_and_evaluate)(cfg, rd, eval_layouts, threshold) for _, _, cfg, rd in runs)
    if progress:
        from tqdm import tqdm

        results_iter = tqdm(results_iter, total=len(runs), desc=f"sensitivity ({jobs} jobs)", unit="run")
    results = list(results_iter)
    by_cell: dict[Cell, list[dict[str, Any]]] = {}
    for (cell, *_), res in zip(runs, results):
        by_cell.setdefault(cell, []).append(res)
    rows = [_row(cell, rs, by_cell[Cell(cell.variant, "base", None)], window) for cell, rs in by_cell.items()]
    table = format_table(rows, seeds, eval_layouts, base.rounds, min(window, max(1, base.rounds // 2)))
    atomic_write_text(out_dir / "sensitivity.md", table)
    atomic_write_text(out_dir / "sensitivity.csv", _csv(rows))
    return {"rows": rows, "table": table, "out_dir": out_dir}


def success_windows(success: np.ndarray, window: int) -> tuple[float, float]:
    """(training success over the last `window` rounds, that minus the window ending at the middle).

    `window` is cut to half the rounds so the two windows never overlap.
    """
    success = np.asarray(success, float)
    n = success.size
    w = max(1, min(window, n // 2))
    late = float(success[n - w:].mean())
    mid_end = n // 2
    mid = float(success[max(0, mid_end - w):mid_end].mean()) if mid_end else late
    return late, late - mid


def _row(cell: Cell, rs: list[dict[str, Any]], base_rs: list[dict[str, Any]], window: int) -> dict[str, Any]:
    greedy = [r["evaluation"]["greedy_success"] for r in rs]
    windows = [success_windows(r["metrics"]["success"], window) for r in rs]
    return {"variant": cell.variant, "factor": cell.factor, "value": cell.value, "label": cell.label,
            "seeds": len(rs), "greedy_success": mean_ci(greedy),
            "keep_success": mean_ci([r["evaluation"]["keep_success"] for r in rs]),
            "training_success": mean_ci([w[0] for w in windows]), "trend": mean_ci([w[1] for w in windows]),
            "vs_base": (paired_difference(greedy, [r["evaluation"]["greedy_success"] for r in base_rs])
                        if cell.factor != "base" else None)}


def format_table(rows: list[dict[str, Any]], seeds: int, eval_layouts: int, rounds: int, window: int) -> str:
    head = (f"Each factor changed alone from the base config; {rounds:,} rounds, {seeds} paired seeds, greedy and "
            f"keep success on {eval_layouts} evaluation layouts; trend = training success over the last {window} "
            f"rounds minus over the {window} rounds before mid-run; ± is the 95% t-interval over seeds.\n\n"
            f"| variant | setting | greedy success | keep success | training success (last {window}) | trend | "
            "Δ greedy vs base (p) |\n|---|---|---|---|---|---|---|\n")
    lines = []
    for r in rows:
        d = r["vs_base"]
        vs = "—" if d is None else f"{d.mean:+.3f} ± {d.half:.3f} ({_p(d.p_value)})"
        lines.append(f"| {r['variant']} | {r['label']} | {_pm(r['greedy_success'])} | {_pm(r['keep_success'])} | "
                     f"{_pm(r['training_success'])} | {r['trend'][0]:+.3f} ± {r['trend'][1]:.3f} | {vs} |")
    return head + "\n".join(lines) + "\n"


def _pm(value: tuple[float, float]) -> str:
    return f"{value[0]:.3f} ± {value[1]:.3f}"


def _p(p: float) -> str:
    return "p n/a" if p != p else f"p {p:.3g}"


def _csv(rows: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(("variant", "factor", "value", "greedy_success_mean", "greedy_success_ci95", "keep_success_mean",
                "keep_success_ci95", "training_success_mean", "training_success_ci95", "trend_mean", "trend_ci95",
                "diff_vs_base", "diff_ci95", "p_paired_t", "seeds"))
    for r in rows:
        d = r["vs_base"]
        w.writerow((r["variant"], r["factor"], "" if r["value"] is None else r["value"], *r["greedy_success"],
                    *r["keep_success"], *r["training_success"], *r["trend"],
                    *((d.mean, d.half, d.p_value) if d else ("", "", "")), r["seeds"]))
    return buf.getvalue()
