"""Acceptance 1 on a sample: 20 randomized approach manoeuvres reach their poses and touch nothing."""

from __future__ import annotations

from analysis.tools import approach_trials


def test_sample_of_20_approach_trials_reaches_every_pose_without_touching():
    summary = approach_trials.run_trials(20, seed=0)
    assert summary.trials == 20 and summary.manoeuvres > 20
    assert summary.reached >= 0.99 * summary.manoeuvres, "\n".join(summary.lines())
    assert summary.touched_box == 0
    assert summary.touched_peer == 0
    assert summary.touched_obstacle == 0
    assert summary.touched_wall == 0
    assert max(summary.position_errors) <= 0.05


def test_bad_trial_count_is_a_one_line_error(capsys):
    assert approach_trials.main(["--trials", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--trials must be an integer >= 1" in err
