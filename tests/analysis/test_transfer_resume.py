"""`sqkf transfer` resumes a killed study: the same tables as an uninterrupted one, finished parts reused."""

import csv
import json
import shutil

import numpy as np
import pytest

import analysis.evaluate
import analysis.factory
import analysis.train
from analysis.transfer import GAP_CHECKPOINT, STUDY, _load_gap, finetune, reward_gap, study_record, transfer
from tests.analysis.test_cli import _assert_one_line_error, sqkf, tree

# The tiny study of every part: 16 one-decision cells, one fine-tuning round, two reward-gap steps.
BUDGET = {"trials": 1, "max_steps": 1, "finetune_rounds": 1, "gap_steps": 2, "seed": 10_000}
TABLES = ("transfer.csv", "transfer.md", "reward_gap.csv", "reward_gap.md", "summary.json", "transfer.png")


class _Stop(Exception):
    """Stands for a kill at a chosen point."""


@pytest.fixture(scope="module")
def planar_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("planar")
    run = root / "run"
    # rounds of at most 2 decisions: the reward gap's MuJoCo episodes end within 2 steps
    proc = sqkf("train", "--rounds", "30", "--seed", "1", "--task.max-decision-steps", "2", "--run-dir", str(run),
                "--no-progress", cwd=root)
    assert proc.returncode == 0, proc.stderr
    return run


@pytest.fixture(scope="module")
def study(planar_run, tmp_path_factory):
    """One uninterrupted tiny study, its directory and its result."""
    out = tmp_path_factory.mktemp("study") / "full"
    return out, transfer(planar_run, out, **BUDGET)


def _without_wall_times(summary):
    return {"cells": [{k: v for k, v in c.items() if k != "wall_time_s"} for c in summary["cells"]],
            "reward_gap": summary["reward_gap"]}


def _forbid(monkeypatch, *targets):
    def refuse(*args, **kwargs):
        raise AssertionError("a finished part was recomputed")

    for module, name in targets:
        monkeypatch.setattr(module, name, refuse)


def test_resume_reruns_lost_and_unfinished_cells_and_gives_the_uninterrupted_tables(planar_run, study, tmp_path):
    full, result = study
    out = tmp_path / "resumed"
    shutil.copytree(full, out)
    shutil.rmtree(out / "cells" / "finetuned__realistic__mu1.0__sensed")  # lost
    unfinished = out / "cells" / "planar__perfect__mu0.6__privileged"
    (unfinished / "summary.json").unlink()  # killed after its trials, before its summary
    (unfinished / "stray.txt").write_text("left by the killed run\n")
    for name in (*TABLES, GAP_CHECKPOINT):
        (out / name).unlink()
    resumed = transfer(planar_run, out, **BUDGET)
    assert resumed["reused"] == {"finetune": True, "cells": 14, "reward_gap": False}
    assert not (unfinished / "stray.txt").exists()  # rerun in a clean directory
    assert sorted(p.name for p in unfinished.iterdir()) == ["box_path.csv", "decisions.csv", "summary.json",
                                                            "trials.csv"]
    assert _without_wall_times(resumed) == _without_wall_times(result)
    a, b = (json.loads((d / "summary.json").read_text()) for d in (full, out))
    assert json.dumps(_without_wall_times(a)) == json.dumps(_without_wall_times(b))  # NaN correlations too
    for name in ("reward_gap.csv", "reward_gap.md", GAP_CHECKPOINT):
        assert (out / name).read_bytes() == (full / name).read_bytes(), name
    rows = [list(csv.DictReader((d / "transfer.csv").open())) for d in (full, out)]
    assert [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rows[0]] == \
           [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rows[1]]


def test_resume_of_a_finished_study_rewrites_identical_tables_without_recomputing(planar_run, study, tmp_path,
                                                                                   monkeypatch):
    full, _ = study
    out = tmp_path / "again"
    shutil.copytree(full, out)
    for name in TABLES:
        (out / name).unlink()
    _forbid(monkeypatch, (analysis.evaluate, "evaluate_mujoco"), (analysis.train, "train"),
            (analysis.factory, "build_mujoco_world"))
    resumed = transfer(planar_run, out, **BUDGET)
    assert resumed["reused"] == {"finetune": True, "cells": 16, "reward_gap": True}
    for name in TABLES:
        assert (out / name).read_bytes() == (full / name).read_bytes(), name


def _interrupt_rounds(monkeypatch, at):
    """Make `play_learning_round` raise _Stop at its call `at` (0-based)."""
    real, calls = analysis.train.play_learning_round, []

    def play(*args, **kwargs):
        if len(calls) == at:
            raise _Stop
        calls.append(None)
        return real(*args, **kwargs)

    monkeypatch.setattr(analysis.train, "play_learning_round", play)


@pytest.mark.parametrize("killed_in_round", [0, 1])
def test_fine_tuning_resumes_exactly(planar_run, tmp_path, monkeypatch, killed_in_round):
    """Killed in round 1, it resumes from its round-1 checkpoint; killed in round 0, from the planar tables."""
    budget = {**BUDGET, "finetune_rounds": 2}
    reference = finetune(planar_run.resolve(), tmp_path / "reference", 2, 1, BUDGET["seed"])
    out = tmp_path / "killed"
    with monkeypatch.context() as m:
        _interrupt_rounds(m, killed_in_round)
        with pytest.raises(_Stop):
            transfer(planar_run, out, **budget)
    assert json.loads((out / STUDY).read_text()) == study_record(planar_run, **budget)  # written first
    assert (out / "finetuned" / "checkpoint.npz").is_file() == (killed_in_round == 1)
    assert not (out / "finetuned" / "summary.json").exists()
    tuned = finetune(planar_run.resolve(), out, 2, 1, BUDGET["seed"])
    assert (tuned / "metrics.csv").read_bytes() == (reference / "metrics.csv").read_bytes()
    with np.load(reference / "qtables.npz") as a, np.load(tuned / "qtables.npz") as b:
        assert a.files == b.files
        for k in a.files:
            assert np.array_equal(a[k], b[k]), k


def _count_steps(monkeypatch, stop_after=None):
    """Wrap each built MuJoCo world's `step`: count its calls, raise _Stop once `stop_after` have run."""
    real, calls = analysis.factory.build_mujoco_world, []

    def build(*args, **kwargs):
        world = real(*args, **kwargs)
        step = world.step

        def counted(actions):
            if stop_after is not None and len(calls) == stop_after:
                raise _Stop
            calls.append(actions)
            return step(actions)

        world.step = counted
        return world

    monkeypatch.setattr(analysis.factory, "build_mujoco_world", build)
    return calls


def test_reward_gap_resumes_from_its_last_finished_episode(planar_run, tmp_path, monkeypatch):
    steps, seed = 4, 3
    with monkeypatch.context() as m:
        full_calls = _count_steps(m)
        expected = reward_gap(planar_run, steps, seed)
    path = tmp_path / GAP_CHECKPOINT
    with monkeypatch.context() as m:
        _count_steps(m, stop_after=3)
        with pytest.raises(_Stop):
            reward_gap(planar_run, steps, seed, checkpoint=path)
    saved = json.loads(path.read_text())
    assert saved["complete"] is False and 0 < len(saved["rows"]) < steps
    with monkeypatch.context() as m:
        resumed_calls = _count_steps(m)
        rows = reward_gap(planar_run, steps, seed, checkpoint=path)
    assert rows == expected
    assert len(resumed_calls) < len(full_calls)  # the saved episodes were not played again
    assert json.loads(path.read_text())["complete"] is True
    assert _load_gap(path, steps, seed) is not None
    assert _load_gap(path, steps, seed + 1) is None and _load_gap(path, steps + 1, seed) is None  # not reused


def test_other_arguments_or_a_non_study_out_are_one_line_errors_that_write_nothing(planar_run, study, tmp_path):
    full, _ = study
    before = tree(full)
    proc = sqkf("transfer", str(planar_run), "--out", str(full), "--trials", "2", "--gap-steps", "2",
                cwd=tmp_path)
    _assert_one_line_error(proc, "sqkf transfer: error:", "holds a transfer study with other arguments",
                           "trials 1 (now 2)")
    assert tree(full) == before
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("not a study\n")
    proc = sqkf("transfer", str(planar_run), "--out", str(other), cwd=tmp_path)
    _assert_one_line_error(proc, "sqkf transfer: error:", "holds no transfer study (study.json)")
    assert sorted(p.name for p in other.iterdir()) == ["notes.txt"]


def test_study_record_changes_with_the_planar_run_files(planar_run, tmp_path):
    copy = tmp_path / "run"
    shutil.copytree(planar_run, copy)
    a = study_record(copy, **BUDGET)
    assert a == study_record(copy, **BUDGET)
    with (copy / "qtables.npz").open("ab") as f:
        f.write(b"\0")
    b = study_record(copy, **BUDGET)
    assert a["planar_run_sha256"] != b["planar_run_sha256"]
    assert {k for k in a if a[k] != b[k]} == {"planar_run_sha256"}


def test_a_planar_run_changed_since_the_study_started_is_refused(planar_run, tmp_path):
    """The study's planar run trained on (its files changed): resuming is a one-line error that writes nothing."""
    from sqkf.errors import ConfigError

    copy = tmp_path / "run"
    shutil.copytree(planar_run, copy)
    out = tmp_path / "out"
    out.mkdir()
    (out / STUDY).write_text(json.dumps(study_record(copy.resolve(), **BUDGET)) + "\n")
    before = tree(out)
    with (copy / "checkpoint.npz").open("ab") as f:
        f.write(b"\0")
    with pytest.raises(ConfigError, match="holds a transfer study with other arguments: planar_run_sha256") as e:
        transfer(copy, out, **BUDGET)
    assert "\n" not in str(e.value)
    assert tree(out) == before


def test_a_kill_while_the_figure_is_written_leaves_no_half_figure_and_no_summary(planar_run, study, tmp_path,
                                                                                monkeypatch):
    """The figure is written atomically and ``summary.json`` last: a kill while saving the figure leaves neither
    a truncated ``transfer.png`` nor a ``summary.json`` that reads as a finished study; a rerun completes it."""
    import matplotlib.figure

    full, _ = study
    out = tmp_path / "killed"
    shutil.copytree(full, out)
    for name in TABLES:
        (out / name).unlink()

    def killed(self, fname, *args, **kwargs):
        with open(fname, "wb") if isinstance(fname, (str, type(out))) else _Null(fname) as f:
            f.write(b"\x89PNG half")
        raise _Stop

    with monkeypatch.context() as m:
        m.setattr(matplotlib.figure.Figure, "savefig", killed)
        with pytest.raises(_Stop):
            transfer(planar_run, out, **BUDGET)
    assert not (out / "transfer.png").exists() and not (out / "summary.json").exists()
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]  # no temporary file left
    transfer(planar_run, out, **BUDGET)
    for name in TABLES:
        assert (out / name).read_bytes() == (full / name).read_bytes(), name


class _Null:
    """A file object passed to savefig, used as a context manager that leaves it open."""

    def __init__(self, f):
        self.f = f

    def __enter__(self):
        return self.f

    def __exit__(self, *exc):
        return False


def test_an_out_that_is_a_file_is_a_one_line_error(planar_run, tmp_path):
    out = tmp_path / "out"
    out.write_text("kept\n")
    proc = sqkf("transfer", str(planar_run), "--out", str(out), cwd=tmp_path)
    _assert_one_line_error(proc, "sqkf transfer: error:", "is a file; choose another --out")
    assert out.read_text() == "kept\n"
