import math

import pytest

from sqkf.errors import ConfigError
from tasks import state_encoding
from tasks.box_task import BoxPushingTask
from tasks.reward import RewardWeights


def test_defaults_follow_the_design():
    task = BoxPushingTask()
    assert task.arena_size == 8.0
    assert task.goal_radius == 0.3
    assert (task.box_length, task.box_width, task.box_height) == (1.2, 0.8, 0.5)
    assert task.sensing_radius == 1.5
    assert task.robot_kinds == ("p3at", "p3dx", "p3dx")
    assert task.robot_names == ("p3at", "p3dx_1", "p3dx_2")
    assert task.box_radius == pytest.approx(math.hypot(0.6, 0.4))


def test_pushing_locations_table():
    locations = BoxPushingTask().pushing_locations
    assert [loc.action for loc in locations] == list(range(6))
    expected = {
        0: ((-0.6, 0.0), (1.0, 0.0), 0.0),
        1: ((-0.3, -0.4), (0.0, 1.0), -0.3),
        2: ((0.3, -0.4), (0.0, 1.0), 0.3),
        3: ((0.6, 0.0), (-1.0, 0.0), 0.0),
        4: ((0.3, 0.4), (0.0, -1.0), -0.3),
        5: ((-0.3, 0.4), (0.0, -1.0), 0.3),
    }
    for loc in locations:
        contact, normal, arm = expected[loc.action]
        assert loc.contact == pytest.approx(contact)
        assert loc.normal == pytest.approx(normal)
        assert loc.torque_arm == pytest.approx(arm)
        # the contact lies on the boundary and the normal points into the box
        cx, cy = loc.contact
        assert math.isclose(abs(cx), 0.6) or math.isclose(abs(cy), 0.4)
        assert cx * loc.normal[0] + cy * loc.normal[1] < 0.0
    long_face = [loc for loc in locations if loc.face in ("left", "right")]
    assert sorted(round(loc.contact[0], 9) for loc in long_face) == [-0.3, -0.3, 0.3, 0.3]


def test_spec():
    spec = BoxPushingTask().spec  # the default encoding: the paper-like state plus a near-obstacle bit
    assert spec.n_states == 4096
    assert spec.n_robots == 3
    assert spec.action_sets == ((0, 1, 2, 3, 4, 5),) * 3
    assert spec.omega == frozenset()
    assert (spec.state_encoding, spec.state_encoding_version) == ("goal8_obstacle8_near1", 1)
    old = BoxPushingTask(state_encoding="goal8_obstacle8").spec
    assert old.n_states == 2048
    assert old.state_encoding == state_encoding.NAME == "goal8_obstacle8"
    assert old.state_encoding_version == state_encoding.VERSION == 1


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"box_length": 0.5}, "box_length (0.5 m) must be >= box_width (0.8 m)"),
        ({"goal_radius": -1.0}, "goal_radius must be a finite number > 0 [m], got -1.0"),
        ({"long_face_offset": 0.7}, "long_face_offset must lie in (0, box_length/2 = 0.6) m, got 0.7"),
        ({"robot_kinds": ("p3at", "roomba")},
         "unknown robot kind 'roomba'; accepted kinds are ('p3at', 'p3dx')"),
        ({"robot_kinds": ("p3dx",) * 7},
         "robot_kinds must name 1..6 robots (one pushing location each), got 7"),
        ({"obstacle_count_range": (3, 1)},
         "obstacle_count_range must be (min, max) integers with 0 <= min <= max, got (3, 1)"),
        ({"obstacle_kinds": ("bin", "barrel")},
         "obstacle_kinds must be a non-empty sequence of ('bin', 'crate'), got ('bin', 'barrel')"),
        ({"obstacle_kinds": ()}, "obstacle_kinds must be a non-empty sequence of ('bin', 'crate'), got ()"),
        ({"robot_clearance": 5.0}, "robot_clearance must be < arena_size/2 - box_radius = 3.279 m, got 5.0"),
        ({"stall_window": 0}, "stall_window must be an integer >= 1, got 0"),
        ({"stall_distance": -1.0}, "stall_distance must be a finite number >= 0, got -1.0"),
        ({"max_decision_steps": 0}, "max_decision_steps must be an integer >= 1, got 0"),
        ({"min_start_goal_distance": 20.0}, "min_start_goal_distance must lie in (0, 5.958) m"),
        ({"path_obstacle_probability": 2.0}, "path_obstacle_probability must lie in [0, 1], got 2.0"),
    ],
)
def test_bad_parameters_raise(kwargs, message):
    with pytest.raises(ConfigError) as excinfo:
        BoxPushingTask(**kwargs)
    assert message in str(excinfo.value)


def test_bad_reward_weight_raises():
    with pytest.raises(ConfigError, match=r"reward weight goal must be a finite number >= 0, got -1.0"):
        RewardWeights(goal=-1.0)
