"""The CLI as a user runs it: subprocesses with tiny budgets, bad input gives one line and exit 2."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def sqkf(*args, cwd, timeout=300):
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    return subprocess.run([sys.executable, "-m", "analysis.cli", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, env=env)


def tree(path: Path) -> dict[str, float]:
    return {str(p.relative_to(path)): p.stat().st_mtime_ns for p in path.rglob("*")}


def _assert_one_line_error(proc, *needles):
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]


@pytest.mark.parametrize("args, needles", [
    (["train", "--learner", "nope"], ["unknown learner 'nope'", "accepted:", "sqkf"]),
    (["train", "--world", "moon"], ["unknown world 'moon'", "accepted: planar"]),
    (["train", "--learning-rate", "1.5"], ["learning_rate must lie in the open interval (0, 1)", "1.5"]),
    (["train", "--learning-rate", "0"], ["learning_rate must lie in the open interval (0, 1)"]),
    (["train", "--discount", "-0.1"], ["discount must lie in the open interval (0, 1)"]),
    (["train", "--rounds", "ten"], ["--rounds", "invalid int value"]),
    (["train", "--resume", "no/such/run"], ["cannot resume", "no such run directory"]),
    (["compare", "--seeds", "0"], ["--seeds must be >= 1"]),
    (["compare", "--variants", "magic"], ["unknown variant(s) magic", "accepted:"]),
    (["bench", "fastest"], ["invalid choice"]),
    (["train", "--learner", "sequential_q", "--kalman-keys", "64"],
     ["kalman_keys applies to sqkf's exact filter", "learner sequential_q has none"]),
])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, args, needles):
    extra = ["--out", str(tmp_path / "runs")] if args[0] != "bench" else []
    proc = sqkf(*args, *extra, cwd=tmp_path)
    _assert_one_line_error(proc, *needles)
    assert list(tmp_path.iterdir()) == []


def test_config_file_with_unknown_keys(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text('learner = "sqkf"\nlearning_rte = 0.1\n')
    before = tree(tmp_path)
    proc = sqkf("train", "--config", str(cfg), "--out", str(tmp_path / "runs"), cwd=tmp_path)
    _assert_one_line_error(proc, "unknown config key(s) learning_rte", "accepted:")
    assert tree(tmp_path) == before


def test_config_file_wrong_type(tmp_path):
    cfg = tmp_path / "c.json"
    cfg.write_text(json.dumps({"rounds": "many"}))
    proc = sqkf("train", "--config", str(cfg), "--out", str(tmp_path / "runs"), cwd=tmp_path)
    _assert_one_line_error(proc, "rounds must be of type int")
    assert not (tmp_path / "runs").exists()


def test_resume_of_a_folder_that_is_not_a_run(tmp_path):
    (tmp_path / "empty").mkdir()
    before = tree(tmp_path)
    proc = sqkf("train", "--resume", str(tmp_path / "empty"), cwd=tmp_path)
    _assert_one_line_error(proc, "cannot resume", "config.json")
    assert tree(tmp_path) == before


def test_resume_with_a_mismatching_config(tmp_path):
    run = tmp_path / "run"
    ok = sqkf("train", "--rounds", "20", "--run-dir", str(run), "--no-progress", cwd=tmp_path)
    assert ok.returncode == 0, ok.stderr
    before = tree(tmp_path)
    proc = sqkf("train", "--resume", str(run), "--learner", "team_q", cwd=tmp_path)
    _assert_one_line_error(proc, "cannot resume", "learner (saved 'sqkf', given 'team_q')")
    assert tree(tmp_path) == before


def test_train_writes_a_complete_run_directory(tmp_path):
    run = tmp_path / "run"
    proc = sqkf("train", "--rounds", "60", "--seed", "3", "--run-dir", str(run), "--no-progress", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    for name in ("config.json", "checkpoint.npz", "metrics.csv", "qtables.npz", "trace.npz", "summary.json",
                 "learning_curve.png", "filter_trace.png"):
        assert (run / name).is_file(), name
    rows = (run / "metrics.csv").read_text().splitlines()
    assert rows[0] == "round,steps,success,return,conflicts,filter_error" and len(rows) == 61
    assert json.loads((run / "config.json").read_text())["seed"] == 3


def test_help_shows_the_config_field_docs(tmp_path):
    proc = sqkf("train", "--help", cwd=tmp_path)
    assert proc.returncode == 0
    assert "Learning rate epsilon of paper eq. (2)" in proc.stdout
    assert "--key-mode" in proc.stdout


def test_plot_redraws_a_run_and_rejects_a_non_run(tmp_path):
    run = tmp_path / "run"
    assert sqkf("train", "--rounds", "30", "--run-dir", str(run), "--no-progress", cwd=tmp_path).returncode == 0
    proc = sqkf("plot", str(run), "--out", str(tmp_path / "figs"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "figs" / "learning_curve.png").stat().st_size > 10_000
    assert (tmp_path / "figs" / "filter_trace.png").stat().st_size > 10_000
    _assert_one_line_error(sqkf("plot", str(tmp_path / "nope"), cwd=tmp_path), "cannot plot", "no such run directory")


def test_resume_with_an_empty_checkpoint_is_one_line(tmp_path):
    run = tmp_path / "run"
    assert sqkf("train", "--rounds", "20", "--run-dir", str(run), "--no-progress", cwd=tmp_path).returncode == 0
    (run / "checkpoint.npz").write_bytes(b"")
    before = tree(tmp_path)
    _assert_one_line_error(sqkf("train", "--resume", str(run), cwd=tmp_path), "checkpoint", "corrupt")
    assert tree(tmp_path) == before


def test_compare_refuses_runs_made_with_another_config(tmp_path):
    out = tmp_path / "cmp"
    args = ["compare", "--seeds", "1", "--variants", "team_q", "--out", str(out), "--no-progress"]
    assert sqkf(*args, "--rounds", "3", cwd=tmp_path).returncode == 0
    before = tree(tmp_path)
    _assert_one_line_error(sqkf(*args, "--rounds", "4", cwd=tmp_path), "was made with another config")
    assert tree(tmp_path) == before


def test_evaluate_and_demo_argument_ranges(tmp_path):
    run = tmp_path / "run"
    assert sqkf("train", "--rounds", "5", "--run-dir", str(run), "--no-progress", cwd=tmp_path).returncode == 0
    _assert_one_line_error(sqkf("evaluate", str(run), "--seed", "-1", cwd=tmp_path), "seed must be >= 0")
    _assert_one_line_error(sqkf("demo", "--out", str(tmp_path / "d"), "--seconds", "0.1", cwd=tmp_path),
                           "--seconds must lie in [0.5, 120]")
    assert not (tmp_path / "d").exists()
