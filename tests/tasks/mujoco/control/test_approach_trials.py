"""Acceptance 1 on a sample: 20 randomized approach manoeuvres reach their poses and touch nothing."""

from __future__ import annotations

import pytest

from analysis.tools import approach_trials


def test_sample_of_20_approach_trials_reaches_its_poses_without_touching():
    summary = approach_trials.run_trials(20, seed=0)
    assert summary.trials == 20 and summary.manoeuvres > 20
    # The goal of acceptance 1: 99 % (the 200-trial command reports the full count). Trial 17, the box near a
    # wall corner with a docked peer closing the other way round, is reached since that peer makes way.
    assert summary.reached >= 0.99 * summary.manoeuvres, "\n".join(summary.lines())
    assert summary.fell_back == 0
    assert summary.touched_box == 0
    assert summary.touched_peer == 0
    assert summary.touched_obstacle == 0
    assert summary.touched_wall == 0


def test_bad_trial_count_is_a_one_line_error(capsys):
    assert approach_trials.main(["--trials", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--trials must be an integer >= 1" in err


def test_contact_monitor_sees_a_robot_touch_the_box_and_a_peer():
    import numpy as np

    from tasks.box_task import BoxPushingTask
    from tasks.mujoco import Randomization, make_env

    env = make_env("perfect", seed=0, definition=BoxPushingTask(obstacle_count_range=(0, 0)), obstacle_slots=1,
                   randomization=Randomization.nominal())
    env.reset()
    monitor = approach_trials.ContactMonitor(env)
    task = env.task
    box = (0.0, 0.0, 0.0)
    # Robot 1 docked at location 1 (5 cm from the face); robot 2 facing robot 0 across a 10 cm gap.
    task.place(env.physics, box=box, robots=[(-2.0, 2.0, 0.0), task.pushing_pose(box, 1, 1), (-1.45, 2.0, np.pi)],
               obstacles=[], goal=(3.0, 3.0))
    monitor.reset()
    for _ in range(5):
        env.step([np.zeros(2)] * 3)
    assert not (monitor.box.any() or monitor.peer.any() or monitor.obstacle.any() or monitor.wall.any())
    for _ in range(10):
        env.step([np.zeros(2), np.full(2, 3.0), np.full(2, 3.0)])
    assert monitor.box.tolist() == [False, True, False]
    assert monitor.peer.tolist() == [True, False, True]


@pytest.mark.parametrize("argv, message", [
    (["--only", "x,1", "--trials", "3"], "--only must be a comma-separated list of trial indices >= 0, got 'x,1'"),
    (["--only", "7", "--trials", "3"], "--only must list trial indices in [0, trials = 3), got [7]"),
    (["--only", "-1"], "--only must be a comma-separated list of trial indices >= 0"),
])
def test_bad_only_is_one_line_and_exit_2_before_any_trial(argv, message, capsys):
    assert approach_trials.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err
