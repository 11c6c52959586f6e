import pytest

from sqkf.errors import ConfigError
from tasks.box_task import BoxPushingTask
from tasks.round_rules import Outcome, RoundRules, StallDetector


def _rules(**kw):
    values = dict(goal_radius=0.3, max_decision_steps=5, stall_window=3, stall_distance=0.01,
                  stall_rotation=0.02)
    values.update(kw)
    return RoundRules(**values)


def test_the_task_carries_the_round_rules():
    task = BoxPushingTask(max_decision_steps=7, stall_window=4)
    assert task.round_rules == RoundRules(task.goal_radius, 7, 4, task.stall_distance, task.stall_rotation)


def test_goal_at_the_end_or_along_the_chord():
    rules = _rules()
    assert rules.reached((0.0, 0.0), (1.0, 0.0), (1.2, 0.0))
    assert rules.reached((0.0, 0.0), (2.0, 0.0), (1.0, 0.29))  # both ends 1 m away, the chord 0.29 m
    assert not rules.reached((0.0, 0.0), (2.0, 0.0), (1.0, 0.31))
    assert not rules.reached((0.0, 0.0), (0.0, 0.0), (1.0, 0.0))
    assert not rules.reached((0.0, 0.0), (1.0, 0.0), (-0.5, 0.1))  # behind the start


def test_outcome_cap_and_stall():
    rules = _rules()
    assert rules.outcome(True, False, 5) == Outcome(True, False)
    assert rules.outcome(False, False, 4) == Outcome(False, False)
    assert rules.outcome(False, False, 5) == Outcome(False, True)
    assert rules.outcome(False, True, 1) == Outcome(False, True)


def test_stall_is_judged_over_the_window():
    detector = _rules().stall_detector()
    assert isinstance(detector, StallDetector)
    detector.reset((0.0, 0.0, 0.0))
    judged = []
    for pose in [(0.0, 0.0, 0.0), (0.005, 0.0, 0.0), (0.005, 0.0, 0.0), (0.02, 0.0, 0.0), (0.02, 0.0, 0.0),
                 (0.02, 0.0, 0.0)]:
        reference = detector.reference()
        judged.append(detector.still(pose, reference))
        detector.record(pose)
    # Steps 1 and 2 cannot stall (K = 3); step 3 moved 5 mm since the start; steps 4, 5 and 6 moved 2, 1.5
    # and 1.5 cm since steps 1, 2 and 3.
    assert judged == [False, False, True, False, False, False]
    detector.record((0.02, 0.0, 0.0))  # step 7; step 8 is judged against step 5, at the same place
    assert detector.still((0.02, 0.0, 0.0), detector.reference())
    assert not detector.still((0.02, 0.0, 0.05), detector.reference())  # a turn is not a stall


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"goal_radius": 0.0}, "goal_radius must be a finite number > 0 [m], got 0.0"),
        ({"max_decision_steps": 0}, "max_decision_steps must be an integer >= 1, got 0"),
        ({"stall_window": 2.5}, "stall_window must be an integer >= 1, got 2.5"),
        ({"stall_rotation": float("nan")}, "stall_rotation must be a finite number >= 0, got nan"),
    ],
)
def test_bad_rules_raise(kwargs, message):
    with pytest.raises(ConfigError) as excinfo:
        _rules(**kwargs)
    assert message in str(excinfo.value)
