"""The robot-room study tool: trains the three planar worlds, evaluates them, resumes, refuses bad input."""

import json

import pytest

from analysis.tools import room_study


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    out = tmp_path_factory.mktemp("study") / "s"
    assert room_study.main(["--out", str(out), "--seeds", "3", "--rounds", "40", "--eval-rounds", "8",
                            "--no-progress"]) == 0
    return out


def test_it_trains_each_world_in_its_own_configuration(small):
    from sqkf import load_q_tables

    rows = json.loads((small / "room_study.json").read_text())
    assert [r["configuration"] for r in rows] == list(room_study.CONFIGURATIONS)
    for row in rows:
        config = load_q_tables(f"{row['run']}/qtables.npz").header["metadata"]["config"]
        planar, task = room_study.CONFIGURATIONS[row["configuration"]]
        assert config["planar"]["robot_room"] == planar.get("robot_room", False)
        assert config["task"]["state_encoding"] == task.get("state_encoding", "goal8_obstacle8_near1")
        assert config["learner"] == "sequential_q" and config["rounds"] == 40 and config["seed"] == 3
        assert all(0.0 <= row[c] <= 1.0 for c in ("greedy", "threshold_keep", "experiment_greedy",
                                                   "experiment_threshold_keep"))
    table = (small / "room_study.md").read_text().splitlines()
    assert len(table) == 2 + 3 and table[2].startswith("| paper-like | 3 |")


def test_a_second_call_reuses_the_runs_and_gives_the_same_table(small, capsys):
    stamps = {p: p.stat().st_mtime_ns for p in small.glob("*/qtables.npz")}
    before = (small / "room_study.json").read_text()
    assert room_study.main(["--out", str(small), "--seeds", "3", "--rounds", "40", "--eval-rounds", "8",
                            "--no-progress"]) == 0
    assert {p: p.stat().st_mtime_ns for p in small.glob("*/qtables.npz")} == stamps
    assert (small / "room_study.json").read_text() == before
    assert capsys.readouterr().out.splitlines()[0].startswith("| planar world |")


def _exit_code(argv):
    try:
        return room_study.main(argv)
    except SystemExit as e:  # argparse's own usage errors
        return e.code


@pytest.mark.parametrize("argv", [["--seeds", "-1"], ["--rounds", "0"], ["--eval-rounds", "0"], ["--bogus"]])
def test_bad_arguments_give_one_line_and_status_2(tmp_path, capsys, argv):
    out = tmp_path / "new"
    assert _exit_code(["--out", str(out), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and not out.exists()


def test_an_out_that_is_a_file_is_refused(tmp_path, capsys):
    path = tmp_path / "f.md"
    path.write_text("x")
    assert _exit_code(["--out", str(path)]) == 2
    assert "must be a directory" in capsys.readouterr().err and path.read_text() == "x"


def test_a_study_resumed_with_other_arguments_is_refused(small, capsys):
    before = (small / "room_study.json").read_text()
    assert _exit_code(["--out", str(small), "--seeds", "3", "--rounds", "41", "--eval-rounds", "8",
                       "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "another configuration" in err[0]
    assert (small / "room_study.json").read_text() == before
