"""The push ends early for a robot that has lost its face: it backs off and stands still; the step's timing is
unchanged."""

import math

import pytest

from sqkf.errors import ConfigError
from tasks.mujoco.control.push import PushController


def _push(**kwargs) -> PushController:
    push = PushController(duration=1.0, speed=0.3, **kwargs)
    push.start((0.0, 0.0, 0.0))
    return push


def _run_out(push: PushController, pose=(0.0, 0.0, 0.0)) -> list[tuple[float, float]]:
    twists = []
    while push.pushing:
        twists.append(push.step(pose, 0.1))
    return twists


def test_a_robot_at_the_face_end_backs_off_and_stops_for_the_rest_of_the_push():
    push = _push(min_room=0.05, release=0.03, release_speed=0.1)
    push.track(0.0, lateral=-0.2, room=(0.3, 0.06))  # 6 cm of face left of its centre line: still enough
    assert push.lost is None and push.step((0.0, 0.0, 0.0), 0.1)[0] == 0.3
    push.track(0.0, lateral=-0.25, room=(0.35, 0.04))
    assert push.lost == "face_end"
    twists = _run_out(push)
    assert twists[:3] == [(-0.1, 0.0)] * 3  # 3 cm back at 0.1 m/s in 0.1 s steps
    assert len(twists) > 3 and all(t == (0.0, 0.0) for t in twists[3:])
    assert push.done and math.isclose(push.elapsed, 1.0, abs_tol=1e-9)
    push.track(0.0, room=(0.5, 0.5))  # after the end: ignored
    assert push.lost == "face_end"


def test_an_unseen_corner_does_not_stop_the_push():
    push = _push(min_room=0.05)
    push.track(0.0, lateral=None, room=(None, None))
    push.track(0.0, lateral=0.1, room=(0.2, None))
    assert push.lost is None and push.step((0.0, 0.0, 0.0), 0.1)[0] == 0.3


def test_a_robot_turned_past_max_twist_from_the_face_stops():
    push = _push(max_twist=math.radians(20.0), release=0.0)
    push.track(0.0)
    assert push.step((0.0, 0.0, math.radians(19.0)), 0.1)[0] == 0.3
    assert push.lost is None
    assert push.step((0.0, 0.0, math.radians(-21.0)), 0.1) == (0.0, 0.0)
    assert push.lost == "twist"
    push.track(math.radians(-21.0))  # seeing the face again does not restart it
    assert push.step((0.0, 0.0, math.radians(-21.0)), 0.1) == (0.0, 0.0)


def test_a_robot_that_does_not_see_its_face_for_blind_time_stops():
    push = _push(blind_time=0.35, release=0.0)
    for _ in range(3):
        assert push.step((0.0, 0.0, 0.0), 0.1)[0] == 0.3
    push.track(0.0)  # seen again at 0.3 s: the count starts over
    for _ in range(3):
        assert push.step((0.0, 0.0, 0.0), 0.1)[0] == 0.3
    assert push.step((0.0, 0.0, 0.0), 0.1) == (0.0, 0.0)
    assert push.lost == "blind"


def test_a_new_push_forgets_the_lost_face():
    push = _push()
    push.track(0.0, room=(0.0, 0.5))
    assert push.lost == "face_end"
    push.start((0.0, 0.0, 0.5))
    assert push.lost is None and push.step((0.0, 0.0, 0.5), 0.1)[0] == 0.3


def test_bad_guard_settings_are_config_errors():
    with pytest.raises(ConfigError, match="min_room"):
        PushController(min_room=-0.1)
    with pytest.raises(ConfigError, match="blind_time"):
        PushController(blind_time=float("nan"))
    with pytest.raises(ConfigError, match="release_speed must be > 0"):
        PushController(release=0.05, release_speed=0.0)
    with pytest.raises(ConfigError, match="max_twist must be >= max_steer"):
        PushController(max_steer=math.radians(12.0), max_twist=math.radians(10.0))
