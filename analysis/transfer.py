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

It writes ``transfer.csv``/``transfer.md`` (one row per cell), ``reward_gap.csv``/``reward_gap.md``,
``summary.json`` and ``transfer.png`` into ``--out``. The default budget (1 trial per cell, 1 decision per trial,
1 fine-tuning round of 1 decision, 6 gap steps) is a smoke run of every part; the full study is ``--trials 15
--max-steps 0 --finetune-rounds 20 --gap-steps 300``.

Resume. ``--out`` holds the study's work as it goes::

    study.json                  the study's arguments and a SHA-256 of the planar run's files (written first)
    finetuned/                  the fine-tuning run (a ``sqkf train`` run directory, checkpointed every round)
    cells/<tables>__<preset>__mu<friction>__<state>/   one `sqkf evaluate --world mujoco` output per cell
    reward_gap_checkpoint.json  the reward gap's steps so far and its generators' states, per finished episode

Run the same command again on a killed study and it continues: the fine-tuning run resumes from its last
round checkpoint (:func:`analysis.train.train`, exact), finished cells (a ``summary.json`` of the study's
trials, state, preset and seed, and all their rows in ``trials.csv``) are reused, an unfinished cell is rerun
from its first trial in a clean directory, and the reward gap resumes from its last finished episode (each
MuJoCo episode starts from the generator alone, so the resumed gap steps are the uninterrupted ones). The
tables are then the uninterrupted study's, cell wall times aside; a finished study is rewritten from its parts
without recomputing any. ``--out`` must be new, empty, or hold a study of the same arguments and planar run.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import io
import json
import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from sqkf.atomic import atomic_open, atomic_write_text
from sqkf.errors import ConfigError

PRESETS = ("perfect", "realistic")
STATES = ("privileged", "sensed")
FRICTIONS = (0.6, 1.0)
"""Wheel-floor friction levels of the study (the models' randomized range is 0.7 to 1.0)."""

TERMS = ("progress", "rotation", "collision", "goal", "time", "stall", "total")

STUDY = "study.json"
GAP_CHECKPOINT = "reward_gap_checkpoint.json"
RUN_FILES = ("config.json", "qtables.npz", "checkpoint.npz")
"""The planar run's files the study depends on; their SHA-256 goes into ``study.json``."""


def _check(planar_run: Path, trials: int, max_steps: int, finetune_rounds: int, gap_steps: int, seed: int) -> None:
    if not (planar_run / "qtables.npz").is_file() or not (planar_run / "checkpoint.npz").is_file():
        raise ConfigError(f"{str(planar_run)!r} is not a finished run directory of `sqkf train` "
                          "(it needs qtables.npz and checkpoint.npz)")
    for name, value, low in (("--trials", trials, 1), ("--max-steps", max_steps, 0),
                             ("--finetune-rounds", finetune_rounds, 1), ("--gap-steps", gap_steps, 1),
                             ("--seed", seed, 0)):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ConfigError(f"{name} must be an integer >= {low}, got {value!r}")


def study_record(planar_run: Path, trials: int, max_steps: int, finetune_rounds: int, gap_steps: int,
                 seed: int) -> dict[str, Any]:
    """What ``study.json`` holds: the arguments, the planar run's absolute path and a SHA-256 of its files."""
    digest = hashlib.sha256()
    for name in RUN_FILES:
        path = planar_run / name
        digest.update(name.encode() + b"\0" + (path.read_bytes() if path.is_file() else b"") + b"\0")
    return {"study": "sqkf transfer", "planar_run": str(planar_run.resolve()), "planar_run_sha256": digest.hexdigest(),
            "trials": trials, "max_steps": max_steps, "finetune_rounds": finetune_rounds, "gap_steps": gap_steps,
            "seed": seed}


def _check_out(out: Path, study: dict[str, Any]) -> bool:
    """Whether `out` holds this study already (resume); ConfigError for any other non-empty `out`."""
    if out.exists() and not out.is_dir():
        raise ConfigError(f"output directory {str(out)!r} is a file; choose another --out")
    if not out.exists() or not any(out.iterdir()):
        return False
    try:
        saved = json.loads((out / STUDY).read_text())
    except (OSError, ValueError):
        saved = None
    if not isinstance(saved, dict) or saved.get("study") != "sqkf transfer":
        raise ConfigError(f"output directory {str(out)!r} already exists, is not empty and holds no transfer study "
                          f"({STUDY}); choose another --out")
    changed = [f"{k} {saved.get(k)!r} (now {v!r})" for k, v in study.items() if saved.get(k) != v]
    if changed:
        raise ConfigError(f"output directory {str(out)!r} holds a transfer study with other arguments: "
                          f"{', '.join(changed)}; rerun it with its own arguments to resume it or choose another --out")
    return True


def finetune(planar_run: Path, out: Path, rounds: int, max_steps: int, seed: int) -> Path:
    """Fine-tune the planar run's learner in the MuJoCo world into ``out/finetuned``; return that run directory.

    A finished ``out/finetuned`` (``summary.json`` complete) is reused as it is; one with its config resumes
    (exact, :func:`analysis.train.train`: from its round checkpoint, or from the planar tables where it was killed
    before its first); one killed before its config was written starts over.
    """
    from analysis.train import load_run_config, train

    base = load_run_config(planar_run, action="fine-tune")
    task = dataclasses.replace(base.task, max_decision_steps=max_steps) if max_steps else base.task
    config = dataclasses.replace(base, world="mujoco", rounds=rounds, seed=seed, init_qtables=str(planar_run),
                                 checkpoint_every=1, task=task,
                                 mujoco=dataclasses.replace(base.mujoco, preset="realistic", state="sensed"))
    run = out / "finetuned"
    if _complete(run / "summary.json"):
        return run
    resume = (run / "config.json").is_file()
    if not resume and run.exists():
        shutil.rmtree(run)
    train(config, run, resume=resume, progress=False, write_figures=False)
    return run


def _complete(path: Path) -> bool:
    try:
        return json.loads(path.read_text()).get("complete") is True
    except (OSError, ValueError, AttributeError):
        return False


def _finished_cell(cell: Path, trials: int, state: str, preset: str, seed: int
                   ) -> tuple[dict[str, Any], list[dict[str, str]]] | None:
    """A finished cell's summary and trial rows, or None when `cell` is missing, unfinished or of other settings."""
    try:
        summary = json.loads((cell / "summary.json").read_text())
        with (cell / "trials.csv").open(newline="") as f:
            rows = list(csv.DictReader(f))
    except (OSError, ValueError):
        return None
    wanted = {"trials": trials, "state": state, "preset": preset, "seed": seed}
    if not isinstance(summary, dict) or any(summary.get(k) != v for k, v in wanted.items()) or len(rows) != trials:
        return None
    return summary, rows


def _cell(tables: Path, cell: Path, trials: int, preset: str, friction: float, state: str, max_steps: int,
          seed: int) -> tuple[dict[str, Any], list[dict[str, str]], bool]:
    """One cell's summary and trial rows, and whether they were reused; an unfinished cell is rerun from scratch."""
    from analysis.evaluate import evaluate_mujoco

    found = _finished_cell(cell, trials, state, preset, seed)
    if found is not None:
        return *found, True
    if cell.exists():
        shutil.rmtree(cell)
    evaluate_mujoco(tables, cell, trials=trials, state=state, preset=preset, seed=seed, wheel_friction=friction,
                    max_steps=max_steps)
    found = _finished_cell(cell, trials, state, preset, seed)
    if found is None:
        raise RuntimeError(f"cell {str(cell)!r} did not finish")  # evaluate_mujoco writes both files
    return *found, False


def reward_gap(planar_run: Path, steps: int, seed: int, checkpoint: Path | None = None) -> list[dict[str, Any]]:
    """Per decision step, each reward term in the MuJoCo world and in the planar world for the same start.

    Args:
        planar_run: The planar run directory (its task, planar and MuJoCo settings).
        steps: Decision steps to measure.
        seed: Seeds the joint actions, the episodes' starts and the evaluation layout stream.
        checkpoint: A JSON file that receives the rows so far and both generators' states at every episode
            boundary (atomic), and all rows at the end; an existing one of the same `steps` and `seed` is
            resumed from (each MuJoCo episode is a function of the generator state at its reset, so the
            resumed rows equal the uninterrupted ones) or, when complete, returned as it is.
    """
    from analysis.factory import build_mujoco_world
    from analysis.train import load_run_config
    from tasks.layout import Layout, LayoutStream
    from tasks.planar import PlanarWorld

    config = load_run_config(planar_run, action="measure the reward gap of")
    rng = np.random.default_rng(seed)
    layouts = LayoutStream(config.task, seed, "evaluation")
    rows: list[dict[str, Any]] = []
    saved = _load_gap(checkpoint, steps, seed)
    if saved is not None:
        rows = saved["rows"]
        if saved["complete"]:
            return rows
        rng.bit_generator.state = saved["rng"]
        layouts.rng.bit_generator.state = saved["layout_rng"]
    world = build_mujoco_world(config.task, dataclasses.replace(config.mujoco, preset="realistic",
                                                                state="privileged"))
    planar = PlanarWorld(task=config.task, config=config.planar)
    done, saved_rows = True, len(rows)
    while len(rows) < steps:
        if done:
            if checkpoint is not None and len(rows) > saved_rows:
                _save_gap(checkpoint, steps, seed, rows, rng, layouts.rng, complete=False)
                saved_rows = len(rows)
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
        row: dict[str, Any] = {"actions": " ".join(map(str, actions))}
        for term in TERMS[:-1]:
            row[f"mujoco_{term}"], row[f"planar_{term}"] = float(m_terms[term]), float(p_terms[term])
        row["mujoco_total"] = float(sum(m_terms[t] for t in TERMS[:-1]))
        row["planar_total"] = float(sum(p_terms[t] for t in TERMS[:-1]))
        rows.append(row)
    if checkpoint is not None:
        _save_gap(checkpoint, steps, seed, rows, rng, layouts.rng, complete=True)
    return rows


def _save_gap(path: Path, steps: int, seed: int, rows: list[dict[str, Any]], rng: np.random.Generator,
              layout_rng: np.random.Generator, complete: bool) -> None:
    atomic_write_text(path, json.dumps({"steps": steps, "seed": seed, "complete": complete, "rows": rows,
                                        "rng": rng.bit_generator.state,
                                        "layout_rng": layout_rng.bit_generator.state}) + "\n")


def _load_gap(path: Path | None, steps: int, seed: int) -> dict[str, Any] | None:
    """The reward gap checkpoint at `path` when it is one of `steps` and `seed`, else None (start over)."""
    if path is None:
        return None
    try:
        saved = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(saved, dict) or saved.get("steps") != steps or saved.get("seed") != seed:
        return None
    if not isinstance(saved.get("rows"), list) or (saved.get("complete") is True) != (len(saved["rows"]) == steps):
        return None
    return saved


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
    """Run the study (module docstring) and write its tables and figure into `out`; return the tables.

    A non-empty `out` that holds a study of the same arguments and planar run files is resumed (module
    docstring). ``reused`` in the result says which parts came from an earlier call: ``finetune`` (bool),
    ``cells`` (count) and ``reward_gap`` (bool, complete before this call).

    Raises:
        ConfigError: not a finished planar run, a bad budget or seed, or a non-empty `out` that holds no study or
            one of other arguments; nothing is written.
    """
    planar_run, out = Path(planar_run), Path(out)
    _check(planar_run, trials, max_steps, finetune_rounds, gap_steps, seed)
    planar_run = planar_run.resolve()
    study = study_record(planar_run, trials, max_steps, finetune_rounds, gap_steps, seed)
    if not _check_out(out, study):
        out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(out / STUDY, json.dumps(study, indent=2) + "\n")
    gap_saved = _load_gap(out / GAP_CHECKPOINT, gap_steps, seed)
    reused = {"finetune": _complete(out / "finetuned" / "summary.json"), "cells": 0,
              "reward_gap": gap_saved is not None and gap_saved["complete"]}
    tuned = finetune(planar_run, out, finetune_rounds, max_steps, seed)
    cells = []
    for tables_name, tables in (("planar", planar_run), ("finetuned", tuned)):
        for preset in PRESETS:
            for friction in FRICTIONS:
                for state in STATES:
                    name = f"{tables_name}__{preset}__mu{friction}__{state}"
                    s, rows, was_done = _cell(tables, out / "cells" / name, trials, preset, friction, state,
                                              max_steps, seed)
                    reused["cells"] += was_done
                    gain = np.mean([float(r["start_goal_distance_m"]) - float(r["goal_distance_m"]) for r in rows])
                    cells.append({"tables": tables_name, "preset": preset, "wheel_friction": friction,
                                  "state": state, "trials": s["trials"], "successes": s["successes"],
                                  "mean_progress_m": float(gain), "decisions": s["decisions"],
                                  "box_collisions": s["box_collisions"],
                                  "approach_collisions": sum(s["approach_collisions"].values()),
                                  "wall_time_s": s["wall_time_s"]})
                    if progress:
                        print(f"{name}{' (reused)' if was_done else ''}: {cells[-1]}", flush=True)
    gap_rows = reward_gap(planar_run, gap_steps, seed, checkpoint=out / GAP_CHECKPOINT)
    gap = gap_table(gap_rows)
    _write(out, cells, gap_rows, gap)
    return {"cells": cells, "reward_gap": gap, "reused": reused}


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
    try:
        with atomic_open(out / "transfer.png") as f:  # a kill while saving leaves no truncated figure
            fig.savefig(f, format="png", dpi=110)
    finally:
        plt.close(fig)
    # Last: the mark of a finished study.
    atomic_write_text(out / "summary.json", json.dumps({"cells": cells, "reward_gap": gap}, indent=2) + "\n")
