import numpy as np
import pytest

from analysis.config import TrainConfig
from analysis.evaluate import evaluate, play_round
from analysis.factory import build_world
from analysis.figures import planar_rollout
from analysis.train import train
from sqkf import GreedyPolicy
from sqkf.errors import ConfigError, QTableFileError
from tests.analysis.test_cli import sqkf


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    path = tmp_path_factory.mktemp("eval") / "run"
    train(TrainConfig(rounds=80, seed=2), path, progress=False, write_figures=False)
    return path


def test_greedy_rollout_follows_the_world(run_dir, tmp_path):
    world = build_world(TrainConfig())
    policy = GreedyPolicy.from_file(str(run_dir / "qtables.npz"), world.spec)
    rollout = play_round(world, policy, np.random.default_rng(0))
    assert len(rollout.poses) == len(rollout.actions) + 1
    assert all(len(set(a)) == 3 for a in rollout.actions)  # conflict-free formations
    planar_rollout(rollout, world.task, tmp_path / "r.png", title="t")
    assert (tmp_path / "r.png").stat().st_size > 10_000


def test_evaluate_is_deterministic_and_reports_both_policies(run_dir):
    a = evaluate(run_dir, rounds=20)
    assert a == evaluate(run_dir, rounds=20)
    assert set(a) == {"greedy", "threshold_keep"}
    for r in a.values():
        assert 0.0 <= r["success_rate"] <= 1.0 and r["mean_steps"] >= 1


def test_evaluate_bad_input(tmp_path):
    with pytest.raises(ConfigError, match="no Q-table file"):
        evaluate(tmp_path)
    bad = tmp_path / "qtables.npz"
    bad.write_bytes(b"not a zip file")
    with pytest.raises(QTableFileError):
        evaluate(bad)


def test_evaluate_cli_corrupt_file_is_one_line(tmp_path):
    bad = tmp_path / "qtables.npz"
    bad.write_bytes(b"garbage")
    proc = sqkf("evaluate", str(bad), cwd=tmp_path)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "qtables.npz" in proc.stderr
