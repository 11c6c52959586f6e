"""Same seed and config give bit-identical results in fresh processes; SIGKILL + --resume changes nothing."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from tests.analysis.test_cli import sqkf


def _arrays(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as f:
        return {k: f[k] for k in f.files}


def _assert_same_run(a: Path, b: Path) -> None:
    qa, qb = _arrays(a / "qtables.npz"), _arrays(b / "qtables.npz")
    assert qa.keys() == qb.keys()
    for k in qa:
        assert np.array_equal(qa[k], qb[k]), k
    assert (a / "metrics.csv").read_bytes() == (b / "metrics.csv").read_bytes()


def test_same_seed_two_fresh_processes_bit_identical(tmp_path):
    runs = [tmp_path / "a", tmp_path / "b"]
    for run in runs:
        proc = sqkf("train", "--rounds", "150", "--seed", "7", "--run-dir", str(run), "--no-progress",
                    "--planar.reward-noise-std", "0.05", "--planar.action-noise-probability", "0.05", cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
    _assert_same_run(*runs)
    other = tmp_path / "c"
    assert sqkf("train", "--rounds", "150", "--seed", "8", "--run-dir", str(other), "--no-progress",
                cwd=tmp_path).returncode == 0
    assert (other / "metrics.csv").read_bytes() != (runs[0] / "metrics.csv").read_bytes()


def test_sigkill_then_resume_equals_uninterrupted(tmp_path):
    args = ["--rounds", "2500", "--seed", "1", "--checkpoint-every", "200", "--no-progress"]
    full = tmp_path / "full"
    assert sqkf("train", *args, "--run-dir", str(full), cwd=tmp_path).returncode == 0

    killed = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "analysis.cli", "train", *args, "--run-dir", str(killed)],
                            cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while not (killed / "checkpoint.npz").exists():
        assert proc.poll() is None, "train ended before its first checkpoint"
        assert time.monotonic() < deadline
        time.sleep(0.005)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert not (killed / "summary.json").exists(), "the run finished before it could be killed"

    resumed = sqkf("train", "--resume", str(killed), "--no-progress", cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    _assert_same_run(full, killed)
