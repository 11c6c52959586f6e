"""Smoke test of `sqkf bench --quick`: it runs and prints every figure with its baseline. No timing asserts."""

from tests.analysis.test_cli import sqkf


def test_bench_quick_prints_each_goal_with_its_baseline(tmp_path):
    proc = sqkf("bench", "--quick", cwd=tmp_path, timeout=600)
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert "world alone, random actions" in out and "SQKF training (world+learner)" in out
    assert "goal >= 20,000" in out
    assert out.count("per second of CPU time") == 3  # the state key, state_action exact and with the key window
    assert "where a training step goes" in out and "the loop's CPU time" in out
    assert "[train] SQKF, 1,000 rounds" in out
    assert "filterpy" in out and "speedup" in out and "max rel diff" in out
    assert list(tmp_path.iterdir()) == []  # benchmarks write nothing into the working directory


def test_mujoco_task_benchmark_rejects_bad_counts_in_one_line(capsys):
    import pytest

    from analysis.benchmarks import mujoco_task

    for argv in (["--repeats", "0"], ["--control-steps", "-3"], ["--laser-beams", "0"]):
        with pytest.raises(SystemExit) as exit_info:
            mujoco_task.main(argv)
        assert exit_info.value.code == 2
        error = capsys.readouterr().err.strip().splitlines()[-1]
        assert "must be an integer >= 1" in error, error


def test_bench_runs_the_physics_and_mujoco_benchmarks_on_their_defaults(monkeypatch):
    """`sqkf bench physics|mujoco` runs each module's own defaults, not the sqkf command line."""
    import sys

    from analysis import bench
    from analysis.benchmarks import mujoco_task, physics

    calls = []
    monkeypatch.setattr(sys, "argv", ["sqkf", "bench", "mujoco"])
    monkeypatch.setattr(physics, "main", lambda argv=None: calls.append(("physics", argv)))
    monkeypatch.setattr(mujoco_task, "main", lambda argv=None: calls.append(("mujoco", argv)))
    assert bench.main("physics") == 0 and bench.main("mujoco") == 0
    assert calls == [("physics", []), ("mujoco", [])]
