"""The decision-step benchmark: its timers count nested parts once, it leaves the classes as it found them,
and it checks its arguments before building anything."""

from __future__ import annotations

import time

import pytest

from analysis.benchmarks import decision_step
from tasks.mujoco.control.approach import TeamApproach
from tasks.mujoco.control.collision_filter import CollisionFilter


def _busy(seconds: float) -> None:
    end = time.process_time() + seconds
    while time.process_time() < end:
        pass


def test_the_clock_counts_nested_parts_once():
    clock = decision_step._Clock()
    start = time.process_time()
    clock.enter("outer")
    _busy(0.02)
    clock.enter("inner")
    _busy(0.03)
    clock.leave()
    _busy(0.01)
    clock.leave()
    total = time.process_time() - start
    assert set(clock.seconds) == {"outer", "inner"}
    assert clock.seconds["inner"] >= 0.03 and clock.seconds["outer"] >= 0.03
    assert sum(clock.seconds.values()) == pytest.approx(total, abs=2e-3)


def test_instrumentation_wraps_the_parts_and_restores_them():
    before = (TeamApproach.plan, TeamApproach.step, CollisionFilter.filter)
    with decision_step._instrumented(decision_step._Clock()):
        assert TeamApproach.plan is not before[0] and CollisionFilter.filter is not before[2]
    assert (TeamApproach.plan, TeamApproach.step, CollisionFilter.filter) == before


@pytest.mark.parametrize("flag", ["--repeats", "--round-steps"])
def test_bad_counts_are_a_one_line_error_before_anything_runs(flag, capsys, monkeypatch):
    import analysis.factory

    monkeypatch.setattr(analysis.factory, "build_mujoco_world", lambda *a, **k: pytest.fail("built a world"))
    with pytest.raises(SystemExit) as done:
        decision_step.main([flag, "0"])
    assert done.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"{flag} must be an integer >= 1" in err


@pytest.mark.experiment
def test_one_run_prints_the_step_the_round_and_the_goal(capsys):
    assert decision_step.main(["--round-steps", "1", "--repeats", "1"]) == 0
    out = capsys.readouterr().out
    for text in ("MuJoCo task:", "decision step", "approach and synchronization", "push (and settling)",
                 "round of 1 random decisions", "bare physics", "path planning", "goal <= 30 %"):
        assert text in out
