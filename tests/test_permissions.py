"""Run outputs get the permissions a plain open() gives: 0o666 less the umask, or the replaced file's mode."""

import os
import stat

import numpy as np
import pytest

from analysis.checkpoint import save_checkpoint
from analysis.config import TrainConfig
from analysis.figures import learning_curve
from analysis.train import train
from analysis.video import write_mp4
from sqkf.atomic import atomic_open, atomic_write_text


@pytest.fixture
def umask():
    """Set the process umask for one test and restore it afterwards."""
    saved = os.umask(0o022)
    yield lambda mask: os.umask(mask)
    os.umask(saved)


def _mode(path):
    return stat.S_IMODE(path.stat().st_mode)


@pytest.mark.parametrize(("mask", "expected"), [(0o022, 0o644), (0o002, 0o664), (0o077, 0o600)])
def test_new_files_follow_the_umask(tmp_path, umask, mask, expected):
    umask(mask)
    atomic_write_text(tmp_path / "a.json", "{}\n")
    with atomic_open(tmp_path / "b.bin", "wb") as f:
        f.write(b"x")
    assert _mode(tmp_path / "a.json") == expected
    assert _mode(tmp_path / "b.bin") == expected


def test_a_replaced_file_keeps_its_mode(tmp_path, umask):
    path = tmp_path / "kept.txt"
    path.write_text("old")
    path.chmod(0o640)
    atomic_write_text(path, "new")
    assert path.read_text() == "new" and _mode(path) == 0o640


def test_a_failed_write_leaves_nothing(tmp_path, umask):
    with pytest.raises(RuntimeError), atomic_open(tmp_path / "x.bin") as f:
        f.write(b"half")
        raise RuntimeError("interrupted")
    assert list(tmp_path.iterdir()) == []


def test_every_output_of_a_run_is_0644_under_umask_022(tmp_path, umask):
    umask(0o022)
    run = tmp_path / "run"
    train(TrainConfig(rounds=5, seed=1), run, progress=False, write_figures=True)
    names = {p.name for p in run.iterdir()}
    assert {"config.json", "checkpoint.npz", "metrics.csv", "qtables.npz", "trace.npz", "summary.json",
            "learning_curve.png", "filter_trace.png"} <= names
    assert {p.name: oct(_mode(p)) for p in run.iterdir()} == {name: oct(0o644) for name in names}
    save_checkpoint(tmp_path / "c.npz", {"a": np.zeros(2)})
    metrics = {m: np.zeros(3) for m in ("steps", "success", "return", "conflicts", "filter_error")}
    learning_curve(metrics, tmp_path / "f.png")
    frames = [np.zeros((16, 16, 3), np.uint8) for _ in range(3)]
    write_mp4(frames, tmp_path / "v.mp4", fps=5)
    for name in ("c.npz", "f.png", "v.mp4"):
        assert _mode(tmp_path / name) == 0o644, name
