"""Sweeps: grid expansion, serial = process pool = Dask LocalCluster, resume after a kill, one-line errors."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from analysis import sweep_cli
from analysis.sweep import (
    RESULT,
    TABLE,
    TIMES,
    SchedulerError,
    make_spec,
    mean_ci95,
    parse_learner,
    parse_seeds,
    read_table,
    resolve_key,
    run_sweep,
    summarize,
)
from sqkf.errors import ConfigError

ROOT = Path(__file__).resolve().parents[2]

# 2 conditions x 2 learners x 2 seeds, 10 rounds each, a checkpoint every 4 rounds (so a killed cell resumes).
GRID = {"reward_noise_std": ["0", "0.1"]}
BASE = {"rounds": "10", "checkpoint_every": "4", "trace_steps": "50"}
CLI_ARGS = ["--learners", "sqkf,team_q", "--seeds", "0-1", "--set", "reward_noise_std=0,0.1",
            "--rounds", "10", "--base", "checkpoint_every=4", "--base", "trace_steps=50"]


def spec():
    return make_spec(["sqkf", "team_q"], "0-1", GRID, BASE)


def without_wall(rows):
    return [{k: v for k, v in r.items() if k not in TIMES} for r in rows]


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    report = run_sweep(spec(), out, workers=1, progress=False)
    return out, report


@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp", host="127.0.0.1",
                      dashboard_address=None) as c:
        yield c


def test_seed_ranges():
    assert parse_seeds("0-4") == (0, 1, 2, 3, 4)
    assert parse_seeds("0-2,9") == (0, 1, 2, 9)
    assert parse_seeds([3, 1]) == (3, 1)
    for bad, needle in [("4-1", "1 < 4"), ("x", "accepted: e.g. 0-4"), ("-1", "accepted"), ("0,0", "repeat"),
                        ("", "accepted")]:
        with pytest.raises(ConfigError, match=needle):
            parse_seeds(bad)


def test_mean_ci95_by_hand():
    mean, half = mean_ci95([0.0, 1.0])
    assert mean == 0.5 and half == pytest.approx(12.7062047 * 0.5)  # t(0.975, 1) * s / sqrt(2), s = 1/sqrt(2)
    assert mean_ci95([0.25]) == (0.25, 0.0)
    rows = [{"condition": "c", "learner": "a", "success_rate": v} for v in ("0.2", "0.4", "0.6")]
    (m, h, n), = summarize(rows).values()
    assert (m, n) == (pytest.approx(0.4), 3) and h == pytest.approx(4.30265273 * 0.2 / 3 ** 0.5)


def test_keys_and_learners():
    assert resolve_key("reward_noise_std") == "planar.reward_noise_std"
    assert resolve_key("time") == "task.reward_weights.time"
    assert resolve_key("planar.box_mass") == "planar.box_mass"
    with pytest.raises(ConfigError, match="unknown override key 'nope'"):
        resolve_key("nope")
    with pytest.raises(ConfigError, match="axis of the sweep"):
        resolve_key("seed")
    assert parse_learner("sqkf[state_action]") == {"learner": "sqkf", "key_mode": "state_action"}
    with pytest.raises(ConfigError, match="only sqkf takes a filter key"):
        parse_learner("team_q[state]")


def test_grid_expands_to_every_cell():
    s = make_spec(["sqkf", "sqkf[state_action]", "team_q"], "0-2",
                  {"reward_noise_std": ["0", "0.1"], "action_noise_probability": [0.0, 0.2]}, {"rounds": 7})
    assert len(s.cells) == 4 * 3 * 3
    assert len({c.cell_id for c in s.cells}) == len(s.cells)
    assert [c.name for c in s.conditions][1] == "reward_noise_std=0.0,action_noise_probability=0.2"
    cell = s.cells[-1]
    assert (cell.learner, cell.seed, cell.config.learner, cell.config.rounds) == ("team_q", 2, "team_q", 7)
    assert (cell.config.planar.reward_noise_std, cell.config.planar.action_noise_probability) == (0.1, 0.2)
    assert {c.config.key_mode for c in s.cells if c.learner == "sqkf[state_action]"} == {"state_action"}
    assert s.last == 7


def test_serial_sweep_writes_table_figure_and_runs(serial):
    out, report = serial
    rows = read_table(out / TABLE)
    assert set(TIMES) < set(rows[0]) and all(float(r["cpu_time_s"]) > 0 for r in rows)
    assert len(rows) == len(report.ran) == 8 and not report.skipped
    assert [(r["condition"], r["learner"], r["seed"]) for r in rows][:3] == [
        ("reward_noise_std=0.0", "sqkf", "0"), ("reward_noise_std=0.0", "sqkf", "1"),
        ("reward_noise_std=0.0", "team_q", "0")]
    assert (out / "success.png").stat().st_size > 1000
    for r in rows:
        run = out / "cells" / r["cell"] / "run"
        assert json.loads((run / "config.json").read_text())["seed"] == int(r["seed"])
        assert 0.0 <= float(r["success_rate"]) <= 1.0 and int(r["decision_steps"]) > 0
    # Noise changes the runs, so the condition reached the world.
    assert rows[0]["mean_return"] != rows[4]["mean_return"]


def test_dask_cluster_equals_serial_and_resumes_only_missing_cells(serial, cluster, tmp_path, capsys):
    ref_dir, _ = serial
    reference = without_wall(read_table(ref_dir / TABLE))
    out = tmp_path / "dask"
    # The command line's path: `sqkf sweep ... --scheduler tcp://127.0.0.1:PORT`.
    assert sweep_cli.main([*CLI_ARGS, "--scheduler", cluster.scheduler_address, "--no-progress", "--no-figure",
                           "--out", str(out)]) == 0
    assert "8 cells: 8 run, 0 already done" in capsys.readouterr().out
    assert without_wall(read_table(out / TABLE)) == reference
    # A kill leaves cells without results: one lost its run directory too, one keeps a mid-run checkpoint.
    lost, halfway = reference[1]["cell"], reference[6]["cell"]
    shutil.rmtree(out / "cells" / lost)
    (out / "cells" / halfway / RESULT).unlink()
    os.unlink(out / TABLE)
    again = run_sweep(spec(), out, scheduler=cluster.scheduler_address, progress=False)
    assert sorted(again.ran) == sorted([lost, halfway])
    assert len(again.skipped) == 6
    assert without_wall(read_table(out / TABLE)) == reference


def test_process_pool_equals_serial(serial, tmp_path):
    ref_dir, _ = serial
    run_sweep(spec(), tmp_path, workers=2, progress=False, figure=False)
    assert without_wall(read_table(tmp_path / TABLE)) == without_wall(read_table(ref_dir / TABLE))


def test_killed_sweep_finishes_only_the_missing_cells(serial, tmp_path):
    ref_dir, _ = serial
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "analysis.sweep_cli", *CLI_ARGS, "--workers", "1",
                             "--no-progress", "--out", str(out)], cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while not list(out.glob(f"cells/*/{RESULT}")) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    done = {p.parent.name for p in out.glob(f"cells/*/{RESULT}")}
    assert 1 <= len(done) < 8, f"{len(done)} cells had finished when the sweep was killed"
    assert not (out / TABLE).exists()
    report = run_sweep(spec(), out, workers=1, progress=False, figure=False)
    reference = without_wall(read_table(ref_dir / TABLE))
    assert set(report.skipped) == done
    assert set(report.ran) == {r["cell"] for r in reference} - done
    assert without_wall(read_table(out / TABLE)) == reference
    print(f"killed after {len(done)} of 8 cells; the re-run ran {len(report.ran)}")


def test_other_config_in_out_dir_is_an_error(serial):
    ref_dir, _ = serial
    before = {p: p.stat().st_mtime_ns for p in ref_dir.rglob("*")}
    with pytest.raises(ConfigError, match="was made with another config"):
        run_sweep(make_spec(["sqkf", "team_q"], "0-1", GRID, {**BASE, "rounds": "11"}), ref_dir, workers=1,
                  progress=False)
    assert {p: p.stat().st_mtime_ns for p in ref_dir.rglob("*")} == before


def test_half_done_cells_of_another_config_are_an_error(serial, tmp_path):
    out = tmp_path / "copy"
    shutil.copytree(serial[0], out)
    for path in out.glob(f"cells/*/{RESULT}"):
        path.unlink()  # every cell killed after writing its run's config.json
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*")}
    with pytest.raises(ConfigError, match="was made with another config"):
        run_sweep(make_spec(["sqkf", "team_q"], "0-1", GRID, {**BASE, "rounds": "11"}), out, workers=1,
                  progress=False)
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*")} == before


def test_unreachable_scheduler_writes_nothing(tmp_path):
    with pytest.raises(SchedulerError, match="cannot reach the Dask scheduler at tcp://127.0.0.1:9"):
        run_sweep(spec(), tmp_path / "out", scheduler="tcp://127.0.0.1:9", connect_timeout=0.5, progress=False)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("args, needle", [
    (["--learners", "sqkf,nope"], "unknown learner 'nope'; accepted: independent_q"),
    (["--seeds", "3-1"], "bad seed range '3-1': 1 < 3"),
    (["--set", "frobnicate=1,2"], "unknown override key 'frobnicate'"),
    (["--set", "reward_noise_std=0,abc"], "bad value 'abc' for planar.reward_noise_std"),
    (["--set", "learning_rate=0.5,1.5"], "condition reward_noise_std=0.0,learning_rate=1.5: learning_rate must lie in"),
    (["--set", "reward_noise_std"], "bad --set 'reward_noise_std'; accepted: --set KEY=VALUE,VALUE"),
    (["--scheduler", "localhost"], "bad scheduler address 'localhost'; accepted: tcp://HOST:PORT"),
    (["--scheduler", "tcp://127.0.0.1:9", "--connect-timeout", "0.5"], "cannot reach the Dask scheduler"),
    (["--workers", "0"], "workers must be an integer >= 1"),
    (["--scheduler", "tcp://127.0.0.1:9", "--connect-timeout", "-1"], "connect_timeout must be a finite number > 0"),
    (["--scheduler", "http://127.0.0.1:8786"], "bad scheduler address 'http://127.0.0.1:8786'"),
])
def test_cli_bad_input_is_one_line_exit_2_and_writes_nothing(args, needle, tmp_path, capsys):
    out = tmp_path / "out"
    assert sweep_cli.main([*CLI_ARGS, *args, "--out", str(out)]) == 2
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("sqkf sweep: error: ") and needle in lines[0], lines
    assert not out.exists()


def test_sweep_file_with_nested_tables_and_flag_overrides(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_text('learners = ["sqkf[state_action]", "team_q"]\nseeds = [0, 5]\nlast = 3\n'
                    '[base]\nrounds = 6\n[grid.planar]\naction_noise_probability = [0.0, 0.25]\n')
    parser = sweep_cli.argparse.ArgumentParser()
    sweep_cli.register(parser.add_subparsers())
    s = sweep_cli.spec_from_args(parser.parse_args(["sweep", "--file", str(path), "--seeds", "7"]))
    assert len(s.cells) == 2 * 2 * 1 and s.last == 3
    assert {c.seed for c in s.cells} == {7}
    assert [c.config.planar.action_noise_probability for c in s.cells] == [0.0, 0.0, 0.25, 0.25]
    path.write_text('learners = ["sqkf"]\ncolour = "red"\n')
    with pytest.raises(ConfigError, match="unknown key.*colour.*accepted: learners, seeds, last, base, grid"):
        sweep_cli.spec_from_args(parser.parse_args(["sweep", "--file", str(path)]))


def test_benchmark_runs_both_pool_sizes_on_the_same_cells(capsys):
    from analysis.benchmarks import sweep as bench

    assert bench.main(["--cells", "2", "--rounds", "2", "--repeats", "1"]) == 0
    out = capsys.readouterr().out
    assert "1 worker process (this one)" in out and "2 worker processes (loky pool)" in out
    assert "ratio 2/1: x" in out and "results identical: yes" in out
    assert bench.main(["--cells", "1"]) == 2
