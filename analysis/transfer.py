"""`sqkf transfer`: planar-trained Q-tables in the MuJoCo world, the sim-to-real study.

For one planar run, the study

1. fine-tunes its tables in physics for a short budget (``--finetune-rounds`` rounds of ``sqkf train --world
   mujoco --init-qtables RUN``, realistic preset, sensed state);
2. evaluates the planar tables and the fine-tuned ones (threshold-keep policy, the paper's experiment layouts
   of :func:`analysis.evaluate.experiment_task`) under the ``perfect`` and ``realistic`` presets, at two wheel
   frictions, with the ``privileged`` and the ``sensed`` state: 16 cells;
3. measures the reward gap: over ``--gap-steps`` decision steps of random conflict-free joint actions in the
   MuJoCo world (realistic, privileged), the same joint action is also stepped in the planar world from the
   same box pose, goal and obstacles; per reward term, the correlation and the mean difference (MuJoCo minus
   planar).

It writes ``transfer.csv``/``transfer.md`` (one row per cell), ``reward_gap.csv``/``reward_gap.md`` and
``transfer.png`` into ``--out``. The default budget (1 trial per cell, 1 decision per trial, 1 fine-tuning
round of 1 decision, 6 gap steps) is a smoke run of every part; the full study is ``--trials 15 --max-steps 0
--finetune-rounds 20 --gap-steps 300``.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from sqkf.atomic import atomic_write_text
from sqkf.errors import ConfigError

PRESETS = ("perfect", "realistic")
STATES = ("privileged", "sensed")
FRICTIONS = (0.6, 1.0)
"""Wheel-floor friction levels of the study (the models' randomized range is 0.7 to 1.0)."""

TERMS = ("progress", "rotation", "collision", "goal", "time", "stall", "total")


def _check(planar_run: Path, out: Path, trials: int, max_steps: int, finetune_rounds: int, gap_steps: int) -> None:
    if not (planar_run / "qtables.npz").is_file() or not (planar_run / "checkpoint.npz").is_file():
        raise ConfigError(f"{str(planar_run)!r} is not a finished run directory of `sqkf train` "
                          "(it needs qtables.npz and checkpoint.npz)")
    for name, value, low in (("--trials", trials, 1), ("--max-steps", max_steps, 0),
                             ("--finetune-rounds", finetune_rounds, 1), ("--gap-steps", gap_steps, 1)):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ConfigError(f"{name} must be an integer >= {low}, got {value!r}")
    if out.exists() and any(out.iterdir()):
        raise ConfigError(f"output directory {str(out)!r} already exists and is not empty; choose another --out")


def finetune(planar_run: Path, out: Path, rounds: int, max_steps: int, seed: int) -> Path:
    """Fine-tune the planar run's learner in the MuJoCo world; return the new run directory."""
    from analysis.train import load_run_config, train

    base = load_run_config(planar_run, action="fine-tune")
    task = dataclasses.replace(base.task, max_decision_steps=max_steps) if max_steps else base.task
    config = dataclasses.replace(base, world="mujoco", rounds=rounds, seed=seed, init_qtables=str(planar_run),
                                 checkpoint_every=1, task=task,
                                 mujoco=dataclasses.replace(base.mujoco, preset="realistic", state="sensed"))
    run = out / "finetuned"
    train(config, run, progress=False, write_figures=False)
    return run


def reward_gap(planar_run: Path, steps: int, seed: int) -> list[dict[str, float]]:
    """Per decision step, each reward term in the MuJoCo world and in the planar world for the same start."""
    from analysis.factory import build_mujoco_world
    from analysis.train import load_run_config
    from tasks.layout import Layout, LayoutStream
    from tasks.planar import PlanarWorld

    config = load_run_config(planar_run, action="measure the reward gap of")
    world = build_mujoco_world(config.task, dataclasses.replace(config.mujoco, preset="realistic",
                                                                state="privileged"))
    planar = PlanarWorld(task=config.task, config=config.planar)
    rng = np.random.default_rng(seed)
    layouts = LayoutStream(config.task, seed, "evaluation")
    rows: list[dict[str, float]] = []
    done = True
    while len(rows) < steps:
        if done:
            layout = layouts.next()
            world.reset(rng, layout)
        actions = tuple(int(a) for a in rng.choice(6, size=world.spec.n_robots, replace=False))
        start = Layout(world.box_pose, layout.goal, layout.obstacles)
        result = world.step(actions)
        done = result.done
        try:
            planar.reset_to(start, np.random.default_rng(0))
        except ConfigError:  # the box touches an obstacle or a wall: no planar start from here
            continue
        p_terms = planar.step(actions).info["reward_terms"]
        m_terms = result.info["reward_terms"]
        row = {"actions": " ".join(map(str, actions))}
        for term in TERMS[:-1]:
            row[f"mujoco_{term}"], row[f"planar_{term}"] = m_terms[term], p_terms[term]
        row["mujoco_total"] = sum(m_terms[t] for t in TERMS[:-1])
        row["planar_total"] = sum(p_terms[t] for t in TERMS[:-1])
        rows.append(row)
    return rows


def gap_table(rows: list[dict[str, float]]) -> list[dict[str, Any]]:
    """Per term: steps, correlation (NaN where a term is constant) and mean difference MuJoCo − planar."""
    out = []
    for term in TERMS:
        m = np.array([r[f"mujoco_{term}"] for r in rows], dtype=float)
        p = np.array([r[f"planar_{term}"] for r in rows], dtype=float)
        corr = float(np.corrcoef(m, p)[0, 1]) if len(m) > 1 and np.ptp(m) > 1e-12 and np.ptp(p) > 1e-12 else math.nan
        out.append({"term": term, "steps": len(m), "correlation": corr, "mean_difference": float(np.mean(m - p)),
                    "mujoco_mean": float(m.mean()), "planar_mean": float(p.mean())})
    return out


def transfer(planar_run: str | Path, out: str | Path, trials: int = 1, max_steps: int = 1, finetune_rounds: int = 1,
             gap_steps: int = 6, seed: int = 10_000, progress: bool = False) -> dict[str, Any]:
    """Run the study (module docstring) and write its tables and figure into `out`; return the tables."""
    from analysis.evaluate import evaluate_mujoco

    planar_run, out = Path(planar_run), Path(out)
    _check(planar_run, out, trials, max_steps, finetune_rounds, gap_steps)
    tuned = finetune(planar_run, out, finetune_rounds, max_steps, seed)
    cells = []
    for tables_name, tables in (("planar", planar_run), ("finetuned", tuned)):
        for preset in PRESETS:
            for friction in FRICTIONS:
                for state in STATES:
                    name = f"{tables_name}__{preset}__mu{friction}__{state}"
                    s = evaluate_mujoco(tables, out / "cells" / name, trials=trials, state=state, preset=preset,
                                        seed=seed, wheel_friction=friction, max_steps=max_steps)
                    rows = list(csv.DictReader((out / "cells" / name / "trials.csv").open()))
                    gain = np.mean([float(r["start_goal_distance_m"]) - float(r["goal_distance_m"]) for r in rows])
                    cells.append({"tables": tables_name, "preset": preset, "wheel_friction": friction,
                                  "state": state, "trials": s["trials"], "successes": s["successes"],
                                  "mean_progress_m": float(gain), "decisions": s["decisions"],
                                  "box_collisions": s["box_collisions"],
                                  "approach_collisions": sum(s["approach_collisions"].values()),
                                  "wall_time_s": s["wall_time_s"]})
                    if progress:
                        print(f"{name}: {cells[-1]}", flush=True)
    gap_rows = reward_gap(planar_run, gap_steps, seed)
    gap = gap_table(gap_rows)
    _write(out, cells, gap_rows, gap)
    return {"cells": cells, "reward_gap": gap}


def _csv(rows: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


def _markdown(rows: list[dict[str, Any]]) -> str:
    keys = list(rows[0])
    fmt = lambda v: f"{v:.3f}" if isinstance(v, float) else str(v)  # noqa: E731
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(fmt(r[k]) for k in keys) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def _write(out: Path, cells: list[dict], gap_rows: list[dict], gap: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    atomic_write_text(out / "transfer.csv", _csv(cells))
    atomic_write_text(out / "transfer.md", _markdown(cells))
    atomic_write_text(out / "reward_gap.csv", _csv(gap_rows))
    atomic_write_text(out / "reward_gap.md", _markdown(gap))
    atomic_write_text(out / "summary.json", json.dumps({"cells": cells, "reward_gap": gap}, indent=2) + "\n")
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.5))
    labels = [f"{c['tables'][:5]} {c['preset'][:4]} mu{c['wheel_friction']} {c['state'][:4]}" for c in cells]
    ax1.barh(range(len(cells)), [c["mean_progress_m"] for c in cells],
             color=["tab:blue" if c["tables"] == "planar" else "tab:orange" for c in cells])
    ax1.set_yticks(range(len(cells)), labels, fontsize=7)
    ax1.set_xlabel("mean progress toward the goal per trial [m]")
    ax1.set_title("planar (blue) and fine-tuned (orange) tables in MuJoCo")
    m = [r["mujoco_total"] for r in gap_rows]
    p = [r["planar_total"] for r in gap_rows]
    ax2.scatter(p, m, s=12)
    lim = [min(m + p), max(m + p)]
    ax2.plot(lim, lim, "k--", lw=0.8)
    ax2.set_xlabel("planar reward g")
    ax2.set_ylabel("MuJoCo reward g")
    ax2.set_title("reward gap: same start, same joint action")
    fig.tight_layout()
    fig.savefig(out / "transfer.png", dpi=110)
    plt.close(fig)
