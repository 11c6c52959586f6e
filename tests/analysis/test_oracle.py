"""The privileged planar oracle: best planar reward by brute force, determinism, admissible joint actions, starts
in contact, one short MuJoCo trial, and the study's bad-input errors."""

import dataclasses
import itertools
import math
import subprocess
import sys

import numpy as np
import pytest

from analysis.evaluate import experiment_task, mujoco_trial, play_round
from analysis.oracle import MAX_NUDGE, NUDGE_STEP, PlanarLookaheadPolicy
from analysis.tools import oracle_study
from sqkf.errors import ConfigError
from sqkf.learner import Decision
from tasks.box_task import BoxPushingTask
from tasks.layout import Layout, LayoutStream, Obstacle
from tasks.planar import PlanarWorld
from tasks.planar.config import PlanarConfig

TASK = BoxPushingTask()
# A hand-built start: a bin beside the box's left face, the goal behind it on the left.
START = Layout((0.5, -0.5, 0.4), (-2.0, 2.0), (Obstacle("bin", 0.3, 0.55, 0.0, 0.25),))


class _Truth:
    """A stand-in world: only the ground-truth accessors the oracle reads."""

    def __init__(self, layout, pose=None):
        self.task = TASK
        self.layout = layout
        self.goal = layout.goal
        self.box_pose = layout.box_pose if pose is None else pose


def _brute_force(layout, robot_room):
    """Reward of every distinct-location joint action, each from a fresh planar world (lexicographic order)."""
    out = {}
    for joint in itertools.permutations(range(6), 3):
        world = PlanarWorld(TASK, PlanarConfig(robot_room=robot_room))
        world.reset_to(layout, np.random.default_rng(1))
        out[joint] = world.step(joint).reward
    return out


@pytest.mark.parametrize("robot_room", [False, True])
def test_picks_the_best_planar_reward_of_brute_force(robot_room):
    world = PlanarWorld(TASK)
    world.reset_to(START, np.random.default_rng(0))
    policy = PlanarLookaheadPolicy(world, robot_room=robot_room)
    decision = policy.act(0)
    assert isinstance(decision, Decision) and decision.conflicts == 0
    rewards = _brute_force(START, robot_room)
    best = max(rewards.values())
    first_best = next(j for j, r in rewards.items() if r == best)
    assert decision.actions == first_best
    record = policy.records[-1]
    assert record.reward == best and record.nudge == 0.0 and not record.kept_last
    assert record.start == START.box_pose
    # The start exercises the robot-room rule: some joint actions earn another reward with it.
    other = _brute_force(START, not robot_room)
    assert any(abs(other[j] - rewards[j]) > 1e-9 for j in rewards)


def test_ties_go_to_the_lowest_index():
    # The two Pioneer 3-DX push alike: swapping them gives the same reward, so the best reward is tied.
    world = PlanarWorld(TASK)
    world.reset_to(START, np.random.default_rng(0))
    policy = PlanarLookaheadPolicy(world)
    rewards = policy.rewards(START)
    assert len(rewards) == 120
    top = rewards.max()
    ties = np.flatnonzero(rewards == top)
    assert len(ties) > 1
    assert policy.best(START) == (policy.joint_actions[ties[0]], top)


@pytest.mark.parametrize("robot_room", [False, True])
def test_rounds_are_deterministic_and_every_choice_is_admissible(robot_room):
    task = experiment_task(TASK)
    layouts = LayoutStream(task, 10_000, "evaluation").take(3)
    world = PlanarWorld(task, PlanarConfig(robot_room=robot_room))
    played = []
    for _ in range(2):
        policy = PlanarLookaheadPolicy(world, robot_room=robot_room)
        rng = np.random.default_rng(5)
        rounds = [play_round(world, policy, rng, layout) for layout in layouts]
        played.append([(r.actions, r.rewards, r.poses) for r in rounds])
        admissible = set(itertools.permutations(range(6), 3))
        for r in rounds:
            assert r.actions and all(a in admissible for a in r.actions)
    assert played[0] == played[1]


def test_a_start_in_contact_is_moved_out_of_it():
    # The bin's disc overlaps the box's left face by 3 cm: the planar world refuses this start.
    layout = Layout((0.0, 0.0, 0.0), (3.0, 0.0), (Obstacle("bin", 0.0, 0.62, 0.0, 0.25),))
    with pytest.raises(ConfigError):
        PlanarWorld(TASK).reset_to(layout, np.random.default_rng(0))
    policy = PlanarLookaheadPolicy(_Truth(layout))
    decision = policy.act(0)
    record = policy.records[-1]
    assert not record.kept_last and 0.03 <= record.nudge <= 0.04
    x, y, yaw = record.start
    assert (x, yaw) == (0.0, 0.0) and math.isclose(y, -record.nudge)  # straight away from the bin
    with pytest.raises(ConfigError):  # the first free step of NUDGE_STEP
        PlanarWorld(TASK).reset_to(layout._replace(box_pose=(0.0, y + NUDGE_STEP, 0.0)), np.random.default_rng(0))
    moved = layout._replace(box_pose=record.start)
    rewards = _brute_force(moved, False)
    assert rewards[decision.actions] == max(rewards.values()) == record.reward


def test_no_free_start_keeps_the_last_joint_action():
    free = Layout((0.0, 0.0, 0.0), (3.0, 0.0), (Obstacle("bin", 0.0, 0.8, 0.0, 0.25),
                                                Obstacle("bin", 0.0, -0.8, 0.0, 0.25)))
    pinned = free._replace(obstacles=(Obstacle("bin", 0.0, 0.6, 0.0, 0.25), Obstacle("bin", 0.0, -0.6, 0.0, 0.25)))
    truth = _Truth(pinned)
    policy = PlanarLookaheadPolicy(truth)
    first = policy.act(0)  # pinned at a round's start: the lowest-index admissible joint action
    assert first.actions == policy.joint_actions[0] == (0, 1, 2) and policy.records[-1].kept_last
    assert math.isnan(policy.records[-1].reward) and policy.records[-1].start is None
    truth.layout = free
    chosen = policy.act(0).actions
    assert chosen != first.actions and not policy.records[-1].kept_last
    truth.layout = pinned
    assert policy.act(0).actions == chosen and policy.records[-1].kept_last
    policy.reset()
    assert policy.records == [] and policy.act(0).actions == (0, 1, 2)


def test_bad_arguments_are_refused():
    with pytest.raises(ConfigError, match="has no box_pose, goal, layout"):
        PlanarLookaheadPolicy(type("W", (), {"task": TASK})())
    with pytest.raises(ConfigError, match="robot_room must be true or false"):
        PlanarLookaheadPolicy(_Truth(START), robot_room=1)
    with pytest.raises(ConfigError, match="planar must be a tasks.planar.config.PlanarConfig"):
        PlanarLookaheadPolicy(_Truth(START), planar={"robot_room": True})


def test_one_short_mujoco_trial_carries_out_the_oracle_choices():
    from analysis.config import MujocoSettings
    from analysis.factory import build_mujoco_world

    task = dataclasses.replace(experiment_task(TASK), max_decision_steps=2)
    world = build_mujoco_world(task, MujocoSettings(preset="perfect", state="privileged", push_duration=1.0))
    policy = PlanarLookaheadPolicy(world, robot_room=True)
    layout = LayoutStream(task, 10_000, "evaluation").take(1)[0]
    row, decisions, _path = mujoco_trial(world, policy, np.random.default_rng(10_000), layout, 0, False)
    assert row["decisions"] == len(decisions) == len(policy.records) == 2
    for d, r in zip(decisions, policy.records):
        assert d["actions"] == " ".join(map(str, r.actions))  # the world ran the oracle's joint action
    # The second lookahead started from the box's true pose after the first step (moved by at most its nudge).
    second = policy.records[1]
    after = (decisions[0]["box_x"], decisions[0]["box_y"])
    assert not second.kept_last  # this layout's second start has a lookahead: the check below is not skipped
    assert math.hypot(second.start[0] - after[0], second.start[1] - after[1]) <= second.nudge + 1e-9
    assert second.nudge <= MAX_NUDGE


@pytest.mark.parametrize("argv, needle", [
    (["--trials", "0"], "--trials must be an integer >= 1, got 0"),
    (["--state", "camera"], "unknown state source 'camera'; accepted: privileged, sensed, perceived"),
    (["--model", "room"], "unknown model 'room'; accepted: paper-like, robot-room"),
    (["--preset", "foggy"], "unknown noise preset 'foggy'"),
    (["--seed", "-1"], "--seed must be an integer >= 0, got -1"),
    (["--max-steps", "-2"], "--max-steps must be an integer >= 0"),
    (["--run", "no_such_run"], "no such run directory"),
])
def test_bad_study_input_is_one_line_and_writes_nothing(tmp_path, capsys, argv, needle):
    out = tmp_path / "out"
    assert oracle_study.main(["--out", str(out), "--no-progress", *argv]) == 2
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("oracle_study: error:") and needle in lines[0], lines
    assert not out.exists()


def test_a_used_out_or_a_missing_folder_is_refused(tmp_path, capsys):
    used = tmp_path / "used"
    used.mkdir()
    (used / "trials.csv").write_text("kept\n")
    assert oracle_study.main(["--out", str(used)]) == 2
    assert "already exists and is not empty" in capsys.readouterr().err
    assert [p.name for p in used.iterdir()] == ["trials.csv"] and (used / "trials.csv").read_text() == "kept\n"
    assert oracle_study.main(["--out", str(tmp_path / "none" / "out")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_the_command_line_exits_2_with_one_line(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "analysis.tools.oracle_study", "--out", str(out), "--trials",
                           "many"], capture_output=True, text=True, timeout=120)
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 2 and len(lines) == 1 and "invalid int value: 'many'" in lines[0], proc.stderr
    assert not out.exists()


def test_a_tiny_study_writes_evaluate_tables_and_the_planar_success(tmp_path, capsys):
    import csv
    import json

    from analysis.evaluate import DECISION_FIELDS, TRIAL_FIELDS, _summary

    out = tmp_path / "out"
    assert oracle_study.main(["--out", str(out), "--trials", "1", "--max-steps", "1", "--preset", "perfect",
                              "--model", "robot-room", "--no-progress"]) == 0
    printed = capsys.readouterr().out
    with open(out / "trials.csv") as f:
        trials = list(csv.DictReader(f))
    with open(out / "decisions.csv") as f:
        reader = csv.DictReader(f)
        assert tuple(reader.fieldnames) == DECISION_FIELDS
        decisions = list(reader)
    with open(out / "oracle.csv") as f:
        oracle = list(csv.DictReader(f))
    assert [list(t) for t in trials] == [list(TRIAL_FIELDS)] and len(decisions) == 1
    assert [o["actions"] for o in oracle] == [d["actions"] for d in decisions]
    summary = json.loads((out / "summary.json").read_text())
    assert set(_summary([{k: 0 for k in TRIAL_FIELDS}], "x", "y", "z", 0, 0.0, "")) <= set(summary)
    task = dataclasses.replace(experiment_task(TASK), max_decision_steps=1)
    layout = LayoutStream(task, 10_000, "evaluation").take(1)[0]
    world = PlanarWorld(task, PlanarConfig(robot_room=True))
    planar = play_round(world, PlanarLookaheadPolicy(world, robot_room=True), np.random.default_rng(10_000), layout)
    assert summary["planar"]["success_by_trial"] == [int(planar.success)]
    assert summary["model"] == "robot-room" and summary["decisions"] == 1
    assert f"MuJoCo {summary['successes']} of 1, planar {int(planar.success)} of 1" in printed


def _table(path, drop=()):
    import csv

    with open(path, newline="") as f:
        return [{k: v for k, v in r.items() if k not in drop} for r in csv.DictReader(f)]


def test_a_killed_study_resumes_to_the_tables_of_a_whole_run(tmp_path, capsys):
    import json
    import shutil

    args = ["--trials", "2", "--max-steps", "1", "--preset", "perfect", "--no-progress"]
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    assert oracle_study.main(["--out", str(whole), *args]) == 0
    shutil.copytree(whole, cut)
    # Killed while writing trial 1: trials.csv lost it, the other tables hold it, no summary yet.
    lines = (cut / "trials.csv").read_text().splitlines(keepends=True)
    (cut / "trials.csv").write_text("".join(lines[:2]))
    (cut / "summary.json").unlink()
    assert oracle_study.main(["--out", str(cut), *args, "--resume"]) == 0
    for name in ("decisions.csv", "box_path.csv", "oracle.csv"):
        assert (cut / name).read_text() == (whole / name).read_text(), name
    assert _table(cut / "trials.csv", {"wall_time_s"}) == _table(whole / "trials.csv", {"wall_time_s"})
    assert len(_table(cut / "trials.csv")) == 2
    a, b = (json.loads((d / "summary.json").read_text()) for d in (whole, cut))
    a.pop("wall_time_s"), b.pop("wall_time_s")
    assert a == b
    capsys.readouterr()
    before = {p.name: p.read_text() for p in cut.iterdir()}
    assert oracle_study.main(["--out", str(cut), *args, "--resume", "--model", "robot-room"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "holds a study of other arguments (model)" in err[0]
    assert {p.name: p.read_text() for p in cut.iterdir()} == before


def test_resuming_a_folder_without_a_study_is_refused(tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    assert oracle_study.main(["--out", str(empty), "--resume"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "holds no study.json" in err[0] and list(empty.iterdir()) == []


def test_a_setting_the_world_refuses_writes_nothing(tmp_path, capsys, monkeypatch):
    """A ConfigError from building the MuJoCo world (after the arguments' checks) leaves --out unwritten."""
    import analysis.factory

    def refuse(task, settings):
        raise ConfigError("the world refuses these settings")

    monkeypatch.setattr(analysis.factory, "build_mujoco_world", refuse)
    out = tmp_path / "out"
    assert oracle_study.main(["--out", str(out), "--trials", "1", "--max-steps", "1", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["oracle_study: error: the world refuses these settings"]
    assert not out.exists()


@pytest.mark.parametrize("resume", [False, True])
def test_an_out_that_is_a_file_is_refused_as_a_file(tmp_path, capsys, resume):
    out = tmp_path / "out"
    out.write_text("kept\n")
    assert oracle_study.main(["--out", str(out), "--no-progress"] + (["--resume"] if resume else [])) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is a file; choose a new or empty directory" in err[0], err
    assert out.read_text() == "kept\n"


def test_a_run_named_by_another_path_spelling_resumes(tmp_path, capsys, monkeypatch):
    import json

    from analysis.config import TrainConfig
    from analysis.train import train

    run = tmp_path / "run"
    train(TrainConfig(rounds=2, seed=1, trace_steps=5), run, progress=False, write_figures=False)
    out = tmp_path / "out"
    args = ["--trials", "1", "--max-steps", "1", "--preset", "perfect", "--no-progress"]
    assert oracle_study.main(["--out", str(out), "--run", str(run), *args]) == 0
    monkeypatch.chdir(tmp_path)
    assert oracle_study.main(["--out", str(out), "--run", "run", *args, "--resume"]) == 0, capsys.readouterr().err
    assert json.loads((out / "study.json").read_text())["run"] == str(run.resolve())
