"""`sqkf train/evaluate --world mujoco` and `sqkf transfer`: bad input, determinism, every learner, resume."""

import csv
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from analysis.config import MujocoSettings, TrainConfig
from analysis.train import train
from sqkf import LEARNERS, make_learner, save_q_tables
from sqkf.errors import QTableFileError
from sqkf.spec import TaskSpec
from tasks.box_task import BoxPushingTask
from tests.analysis.test_cli import _assert_one_line_error, sqkf

# One short decision per round, perfect sensors, ground truth: the cheapest real MuJoCo rounds.
TINY = ("--world", "mujoco", "--task.max-decision-steps", "1", "--mujoco.preset", "perfect",
        "--mujoco.state", "privileged", "--mujoco.push-duration", "1")


@pytest.fixture(scope="module")
def planar_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("planar")
    run = root / "run"
    proc = sqkf("train", "--rounds", "30", "--seed", "1", "--run-dir", str(run), "--no-progress", cwd=root)
    assert proc.returncode == 0, proc.stderr
    return run


def _foreign_tables(path, **changes):
    spec = BoxPushingTask().spec
    fields = {f: getattr(spec, f) for f in ("n_states", "action_sets", "omega", "robot_names", "state_encoding",
                                            "state_encoding_version")}
    fields.update(changes)
    learner = make_learner("sqkf", TaskSpec(**fields), np.random.default_rng(0))
    save_q_tables(path, learner)
    return path


@pytest.mark.parametrize("extra, needle", [
    (("--trials", "0"), "--trials must be an integer >= 1"),
    (("--state", "camera"), "unknown state source 'camera'"),
    (("--preset", "foggy"), "unknown noise preset 'foggy'"),
    (("--policy", "random"), "unknown policy 'random'"),
])
def test_bad_evaluate_input_is_one_line_and_writes_nothing(planar_run, tmp_path, extra, needle):
    out = tmp_path / "out"
    proc = sqkf("evaluate", str(planar_run), "--world", "mujoco", "--out", str(out), *extra, cwd=tmp_path)
    _assert_one_line_error(proc, "sqkf evaluate: error:", needle)
    assert not out.exists()


def test_missing_run_and_foreign_tables_are_one_line(tmp_path):
    out = tmp_path / "out"
    proc = sqkf("evaluate", str(tmp_path / "nope"), "--world", "mujoco", "--out", str(out), cwd=tmp_path)
    _assert_one_line_error(proc, "no run directory or Q-table file")
    for name, change, needle in (("enc.npz", {"state_encoding": "other"}, "state_encoding"),
                                 ("act.npz", {"action_sets": ((0, 1, 2, 3),) * 3}, "action_sets")):
        path = _foreign_tables(tmp_path / name, **change)
        proc = sqkf("evaluate", str(path), "--world", "mujoco", "--out", str(out), cwd=tmp_path)
        _assert_one_line_error(proc, "does not match the task", needle)
    assert not out.exists()


def test_init_qtables_checks_learner_and_run(planar_run, tmp_path):
    proc = sqkf("train", *TINY, "--rounds", "1", "--learner", "team_q", "--init-qtables", str(planar_run),
                "--run-dir", str(tmp_path / "ft"), "--no-progress", cwd=tmp_path)
    _assert_one_line_error(proc, "expected 'team_q'")
    proc = sqkf("train", *TINY, "--rounds", "1", "--init-qtables", str(tmp_path / "nope"),
                "--run-dir", str(tmp_path / "ft"), "--no-progress", cwd=tmp_path)
    _assert_one_line_error(proc, "no such run directory")
    assert not (tmp_path / "ft").exists()


def _trials(path):
    rows = list(csv.DictReader((path / "trials.csv").open()))
    return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rows]


def test_three_trials_identical_in_two_fresh_processes(planar_run, tmp_path):
    outs = [tmp_path / "a", tmp_path / "b"]
    for out in outs:
        proc = sqkf("evaluate", str(planar_run), "--world", "mujoco", "--trials", "3", "--max-steps", "1",
                    "--preset", "perfect", "--seed", "5", "--out", str(out), "--no-progress", cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
        assert "of 3 trials reached the goal" in proc.stdout
    assert _trials(outs[0]) == _trials(outs[1])
    assert len(_trials(outs[0])) == 3
    assert (outs[0] / "decisions.csv").read_bytes() == (outs[1] / "decisions.csv").read_bytes()
    summary = json.loads((outs[0] / "summary.json").read_text())
    assert summary["trials"] == 3 and summary["state"] == "sensed" and summary["policy"] == "threshold"


def test_every_learner_trains_in_the_mujoco_world(tmp_path):
    for learner in sorted(LEARNERS):
        config = TrainConfig(world="mujoco", learner=learner, rounds=1, trace_steps=10,
                             task=BoxPushingTask(max_decision_steps=1),
                             mujoco=MujocoSettings(preset="perfect", push_duration=1.0))
        result = train(config, tmp_path / learner, progress=False, write_figures=False)
        assert result.decision_steps == 1
        assert (tmp_path / learner / "qtables.npz").is_file()
        header = json.loads((tmp_path / learner / "config.json").read_text())
        assert header["world"] == "mujoco"


def test_finetune_starts_from_the_planar_tables(planar_run, tmp_path):
    from sqkf import load_q_tables

    proc = sqkf("train", *TINY, "--rounds", "1", "--seed", "1", "--init-qtables", str(planar_run),
                "--run-dir", str(tmp_path / "ft"), "--no-progress", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    before = load_q_tables(planar_run / "qtables.npz").tables
    after = load_q_tables(tmp_path / "ft" / "qtables.npz").tables
    changed = sum(int(np.sum(a != b)) for a, b in zip(before, after))
    assert 0 < changed <= 3, "one decision step updates at most one entry per robot of the planar tables"


def test_wrong_init_encoding_raises(planar_run, tmp_path):
    path = tmp_path / "enc"
    path.mkdir()
    _foreign_tables(path / "qtables.npz", state_encoding="other")
    (path / "checkpoint.npz").write_bytes((planar_run / "checkpoint.npz").read_bytes())
    from analysis.train import init_learner

    learner = make_learner("sqkf", BoxPushingTask().spec, np.random.default_rng(0))
    with pytest.raises(QTableFileError, match="state_encoding"):
        init_learner(learner, path, BoxPushingTask().spec)


@pytest.mark.experiment
def test_finetune_resumes_exactly_after_sigkill(planar_run, tmp_path):
    args = (*TINY, "--task.max-decision-steps", "2", "--rounds", "3", "--checkpoint-every", "1", "--seed", "2",
            "--init-qtables", str(planar_run), "--no-progress")
    full = tmp_path / "full"
    assert sqkf("train", *args, "--run-dir", str(full), cwd=tmp_path).returncode == 0
    killed = tmp_path / "killed"
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    proc = subprocess.Popen([sys.executable, "-m", "analysis.cli", "train", *args, "--run-dir", str(killed)],
                            cwd=tmp_path, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 300
    while not (killed / "checkpoint.npz").exists() and time.time() < deadline:
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (killed / "summary.json").exists()
    assert sqkf("train", "--resume", str(killed), "--no-progress", cwd=tmp_path).returncode == 0
    for name in ("metrics.csv",):
        assert (full / name).read_bytes() == (killed / name).read_bytes()
    with np.load(full / "qtables.npz") as a, np.load(killed / "qtables.npz") as b:
        for k in a.files:
            assert np.array_equal(a[k], b[k]), k


@pytest.mark.parametrize("extra, needle", [
    (("--trials", "0"), "--trials must be an integer >= 1"),
    (("--gap-steps", "0"), "--gap-steps must be an integer >= 1"),
])
def test_bad_transfer_input_is_one_line_and_writes_nothing(planar_run, tmp_path, extra, needle):
    out = tmp_path / "out"
    proc = sqkf("transfer", str(planar_run), "--out", str(out), *extra, cwd=tmp_path)
    _assert_one_line_error(proc, "sqkf transfer: error:", needle)
    proc = sqkf("transfer", str(tmp_path), "--out", str(out), cwd=tmp_path)
    _assert_one_line_error(proc, "is not a finished run directory")
    assert not out.exists()
