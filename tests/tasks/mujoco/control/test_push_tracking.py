"""The push follows the face the laser sees and steers back toward its location, within its limits."""

import math

import pytest

from sqkf.errors import ConfigError
from tasks.mujoco.control.push import PushController


def test_track_turns_the_held_heading_to_the_face_and_steers_by_the_slide():
    push = PushController(duration=1.0, speed=0.3, heading_gain=1.0, lateral_gain=1.5, max_steer=math.radians(12))
    push.track(0.7)  # before the start: ignored
    assert push.heading is None
    push.start((0.0, 0.0, 0.2))
    push.track(0.3)  # the face turned by 0.1 rad; no corner seen
    v, w = push.step((0.0, 0.0, 0.2), 0.1)
    assert v == 0.3 and math.isclose(w, 0.1, abs_tol=1e-12)
    push.track(0.3, lateral=0.04)  # the location lies 4 cm to the left: steer left by 1.5 * 0.04 rad
    assert math.isclose(push.heading, 0.3 + 0.06, abs_tol=1e-12)
    push.track(0.3, lateral=-1.0)  # far to the right: the steer is clamped
    assert math.isclose(push.heading, 0.3 - math.radians(12), abs_tol=1e-12)
    while push.pushing:
        push.step((0.0, 0.0, 0.3), 0.1)
    heading = push.heading
    push.track(1.0)  # after the end: ignored
    assert push.heading == heading and push.step((0, 0, 0), 0.1) == (0.0, 0.0)


def test_bad_tracking_gains_are_config_errors():
    with pytest.raises(ConfigError, match="lateral_gain"):
        PushController(lateral_gain=-1.0)
    with pytest.raises(ConfigError, match="max_steer"):
        PushController(max_steer=float("inf"))
