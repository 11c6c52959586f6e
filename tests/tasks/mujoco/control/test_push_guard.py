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
    assert push.lost == "face_end"  # confirmed: the scan before showed the same corner 2 cm farther
    # It backs off, facing +x, until its pose estimate stands 3 cm behind the farthest point it reached (the
    # wheels' ramp carries it 1 cm on first).
    xs = [0.01, 0.0, -0.01, -0.019, -0.021, -0.021]
    twists = [push.step((x, 0.0, 0.0), 0.1) for x in xs]
    assert twists[:4] == [(-0.1, 0.0)] * 4 and twists[4:] == [(0.0, 0.0)] * 2
    assert all(t == (0.0, 0.0) for t in _run_out(push, (-0.021, 0.0, 0.0)))
    assert push.done and math.isclose(push.elapsed, 1.0, abs_tol=1e-9)
    push.track(0.0, room=(0.5, 0.5))  # after the end: ignored
    assert push.lost == "face_end"


def test_the_face_end_is_predicted_from_the_rate_the_face_slides_at():
    push = PushController(duration=4.0, speed=0.3, min_room=0.15, lead=1.0)
    push.start((0.0, 0.0, 0.0))
    left = [0.47, 0.45, 0.43, 0.41, 0.39, 0.37]  # the left end comes 0.2 m/s closer
    for room in left:
        push.track(0.0, room=(0.5, room))
        assert push.lost is None, room
        push.step((0.0, 0.0, 0.0), 0.1)
    push.track(0.0, room=(0.5, 0.33))  # 0.33 - 0.24 m/s * 1 s < 0.15, though 0.33 is more than 0.15
    assert push.lost == "face_end"


def test_a_jump_in_the_room_seen_is_no_slide_and_a_corner_seen_once_is_no_end():
    push = PushController(duration=4.0, speed=0.3, min_room=0.15, lead=1.0)
    push.start((0.0, 0.0, 0.0))
    for room in (0.9, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4):  # a misread first corner, then a steady face
        push.track(0.0, room=(room, 0.5))
        push.step((0.0, 0.0, 0.0), 0.1)
    assert push.lost is None
    for left in (0.02, 0.5, 0.5, 0.03, None, 0.5):  # two dropouts side by side read as a corner, now and then
        push.track(0.0, room=(0.4, left))
        push.step((0.0, 0.0, 0.0), 0.1)
    assert push.lost is None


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
    assert push.lost is None  # one scan's corner: not yet confirmed
    push.step((0.0, 0.0, 0.0), 0.1)
    push.track(0.0, room=(0.01, 0.5))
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


def test_without_lead_only_the_room_seen_counts():
    push = PushController(duration=4.0, speed=0.3, min_room=0.15, lead=0.0)
    push.start((0.0, 0.0, 0.0))
    for room in (0.47, 0.45, 0.43, 0.41, 0.39, 0.37, 0.33, 0.2, 0.16):
        push.track(0.0, room=(0.5, room))
        push.step((0.0, 0.0, 0.0), 0.1)
    assert push.lost is None
    push.track(0.0, room=(0.5, 0.14))
    assert push.lost == "face_end"


def test_without_the_guard_the_push_drives_on_wherever_the_face_goes():
    push = PushController(duration=1.0, speed=0.3, guard=False, blind_time=0.1)
    push.start((0.0, 0.0, 0.0))
    push.track(0.0, room=(0.0, 0.5))
    push.track(0.0, room=(0.0, 0.5))
    twists = _run_out(push, (0.0, 0.0, 1.0))  # turned 57° from the face, never seen again
    assert push.lost is None and len(twists) == 10 and all(v == 0.3 for v, _ in twists)
