"""`sqkf compare`: every learner variant on the same seeds, in parallel over the cores.

Writes ``curves.png`` (mean with a 95% interval over seeds), ``table.md`` / ``table.csv`` and one run
directory per (variant, seed) under ``runs/``. Completed runs are kept, so an interrupted compare resumes
where it stopped.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from analysis.config import TrainConfig, differences
from analysis.train import METRICS, load_run_config, train
from sqkf.atomic import atomic_write_text
from sqkf.errors import ConfigError

VARIANTS: dict[str, dict[str, Any]] = {
    "sqkf[state]": {"learner": "sqkf", "key_mode": "state"},
    "sqkf[state_action]": {"learner": "sqkf", "key_mode": "state_action"},
    "sequential_q": {"learner": "sequential_q"},
    "independent_q": {"learner": "independent_q"},
    "independent_q_chang": {"learner": "independent_q_chang"},
    "team_q": {"learner": "team_q"},
}
"""The compared variants: SQKF with both filter keys, and the paper's baselines and ablations."""


def read_metrics(run_dir: Path) -> dict[str, np.ndarray]:
    with open(run_dir / "metrics.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return {m: np.array([float(r[m]) for r in rows]) for m in METRICS}


def _run_one(config: TrainConfig, run_dir: Path) -> dict[str, Any]:
    summary_path = run_dir / "summary.json"
    if summary_path.is_file() and json.loads(summary_path.read_text()).get("complete"):
        summary = json.loads(summary_path.read_text())
    else:
        resume = (run_dir / "config.json").is_file()
        train(config, run_dir, resume=resume, progress=False, write_figures=False)
        summary = json.loads(summary_path.read_text())
    return {"summary": summary, "metrics": read_metrics(run_dir)}


def _mean_ci(values: np.ndarray) -> tuple[float, float]:
    from scipy import stats

    values = np.asarray(values, float)
    if values.size < 2:
        return float(values.mean()), 0.0
    half = stats.t.ppf(0.975, values.size - 1) * values.std(ddof=1) / np.sqrt(values.size)
    return float(values.mean()), float(half)


def compare(base: TrainConfig, seeds: int, out_dir: str | Path, *, jobs: int | None = None,
            variants: list[str] | None = None, progress: bool = True) -> dict[str, Any]:
    """Train every variant on seeds 0..seeds-1 with `base`'s other settings; write figure and table."""
    from joblib import Parallel, delayed

    from analysis import figures

    out_dir = Path(out_dir)
    (out_dir / "runs").mkdir(parents=True, exist_ok=True)
    names = variants or list(VARIANTS)
    tasks = []
    for name in names:
        for seed in range(seeds):
            config = dataclasses.replace(base, seed=seed, **VARIANTS[name])
            tasks.append((name, seed, config, out_dir / "runs" / f"{base.world}__{name}__{seed}"))
    for _, _, cfg, rd in tasks:
        if (rd / "config.json").is_file():
            saved = load_run_config(rd, action="compare into")
            if saved != cfg:
                raise ConfigError(f"{str(rd)!r} was made with another config (differs in "
                                  f"{differences(saved, cfg)}); compare into another --out")
    jobs = jobs or os.cpu_count() or 1
    parallel = Parallel(n_jobs=jobs, return_as="generator")
    results_iter = parallel(delayed(_run_one)(cfg, rd) for _, _, cfg, rd in tasks)
    if progress:
        from tqdm import tqdm

        results_iter = tqdm(results_iter, total=len(tasks), desc=f"compare ({jobs} jobs)", unit="run")
    results = list(results_iter)

    by_variant: dict[str, list[dict[str, Any]]] = {n: [] for n in names}
    for (name, _, _, _), res in zip(tasks, results):
        by_variant[name].append(res)
    curves = {n: np.stack([np.stack([r["metrics"][k] for r in rs]) for k in ("steps", "success", "filter_error")])
              for n, rs in by_variant.items()}
    figures.compare_curves(curves, out_dir / "curves.png", keys=("steps", "success", "filter_error"))

    rows = []
    for name, rs in by_variant.items():
        steps = _mean_ci([r["summary"]["last1000_mean_steps"] for r in rs])
        success = _mean_ci([r["summary"]["last1000_success_rate"] for r in rs])
        error = _mean_ci([r["summary"]["last1000_mean_filter_error"] for r in rs])
        wall = _mean_ci([r["summary"]["wall_time_s"] for r in rs])
        entries = rs[0]["summary"]["q_table_entries"]
        rows.append({"variant": name, "steps_last1000": steps, "success_last1000": success,
                     "filter_error_last1000": error, "q_entries_per_robot": entries,
                     "q_entries_total": int(sum(entries)), "wall_time_s": wall, "seeds": len(rs)})
    table = format_table(rows, base.rounds)
    atomic_write_text(out_dir / "table.md", table)
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(("variant", "steps_mean", "steps_ci95", "success_mean", "success_ci95", "filter_error_mean",
                "filter_error_ci95", "q_entries_per_robot", "q_entries_total", "wall_time_s_mean", "seeds"))
    for r in rows:
        w.writerow((r["variant"], *r["steps_last1000"], *r["success_last1000"], *r["filter_error_last1000"],
                    " ".join(map(str, r["q_entries_per_robot"])), r["q_entries_total"], r["wall_time_s"][0],
                    r["seeds"]))
    atomic_write_text(out_dir / "table.csv", buf.getvalue())
    return {"rows": rows, "table": table, "out_dir": out_dir}


def format_table(rows: list[dict[str, Any]], rounds: int) -> str:
    window = min(1000, rounds)
    head = (f"| variant | steps per round (last {window}) | success rate (last {window}) | "
            f"mean abs(r_i - d_i) (last {window}) | Q entries per robot | Q entries total | wall time per run [s] |\n"
            "|---|---|---|---|---|---|---|\n")
    lines = []
    for r in rows:
        (sm, sh), (um, uh), (em, eh), (wm, _) = (r["steps_last1000"], r["success_last1000"],
                                                  r["filter_error_last1000"], r["wall_time_s"])
        per_robot = " / ".join(f"{e:,}" for e in r["q_entries_per_robot"])
        lines.append(f"| {r['variant']} | {sm:.1f} ± {sh:.1f} | {um:.3f} ± {uh:.3f} | {em:.3f} ± {eh:.3f} | "
                     f"{per_robot} | {r['q_entries_total']:,} | {wm:.1f} |")
    return head + "\n".join(lines) + f"\n\n± is the 95% t-interval over {rows[0]['seeds']} seeds.\n"
