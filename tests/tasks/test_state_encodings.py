"""The registry of named, versioned state encodings and the default with the near bit."""

import math

import numpy as np
import pytest

from analysis.config import TrainConfig
from sqkf.errors import ConfigError, QTableFileError
from tasks import state_encoding as se
from tasks.box_task import BoxPushingTask
from tasks.layout import LayoutStream
from tasks.planar import PlanarWorld

POSE = (0.0, 0.0, 0.0)  # box at the origin, long axis along world x: half extents 0.6 m × 0.4 m


def test_registry_lists_the_encodings_with_name_version_and_size():
    assert set(se.ENCODINGS) == {"goal8_obstacle8", "goal8_obstacle8_near1", "goal8_obstacle8_near1_walls"}
    v1, near = se.ENCODINGS["goal8_obstacle8"], se.ENCODINGS["goal8_obstacle8_near1"]
    assert (v1.name, v1.version, v1.n_states) == ("goal8_obstacle8", 1, 2048)
    assert (near.name, near.version, near.n_states) == ("goal8_obstacle8_near1", 1, 4096)
    assert se.DEFAULT == "goal8_obstacle8_near1"


@pytest.mark.parametrize(("name", "n_states"), [("goal8_obstacle8", 2048), ("goal8_obstacle8_near1", 4096),
                                                ("goal8_obstacle8_near1_walls", 4096)])
def test_task_spec_reports_the_selected_encoding(name, n_states):
    spec = BoxPushingTask(state_encoding=name).spec
    assert (spec.state_encoding, spec.state_encoding_version, spec.n_states) == (name, 1, n_states)


def test_default_task_uses_the_near_encoding():
    spec = BoxPushingTask().spec
    assert (spec.state_encoding, spec.n_states) == ("goal8_obstacle8_near1", 4096)


def test_unknown_encoding_is_one_config_error():
    with pytest.raises(ConfigError, match=r"^unknown state_encoding 'rings'; accepted: goal8_obstacle8, "
                                          r"goal8_obstacle8_near1, goal8_obstacle8_near1_walls$"):
        BoxPushingTask(state_encoding="rings")


def test_train_config_selects_the_encoding_through_the_task():
    config = TrainConfig(task=BoxPushingTask(state_encoding="goal8_obstacle8"))
    assert config.flat()["task.state_encoding"] == "goal8_obstacle8"


# The near bit on hand-worked cases: gap = distance from the disc to the box's rectangle.
@pytest.mark.parametrize(("obstacle", "near"), [
    ((0.6 + 0.4 + 0.25 - 0.01, 0.0, 0.25), True),   # in front, gap 0.39 m
    ((0.6 + 0.4 + 0.25 + 0.01, 0.0, 0.25), False),  # in front, gap 0.41 m
    ((0.0, -(0.4 + 0.3 + 0.32), 0.32), True),       # right of the box, gap 0.30 m
    ((0.0, 0.4 + 0.5 + 0.25, 0.25), False),         # left, gap 0.50 m: seen (within 1.5 m) but not near
    ((0.6 + 0.28, 0.4 + 0.28, 0.0 + 0.01), True),   # off the corner: gap hypot(0.28, 0.28) − 0.01 = 0.386 m
    ((0.6 + 0.29, 0.4 + 0.29, 0.0 + 0.01), False),  # gap 0.400 m + 0.0041 m
])
def test_near_bit_worked_examples(obstacle, near):
    assert se.near_obstacle(POSE, [obstacle]) is near
    goal = (3.0, 0.0)
    v1 = se.encode_world(POSE, goal, [obstacle])
    assert v1 % 256 != 0  # every case lies within the sensing radius
    assert se.ENCODINGS[se.NEAR_NAME].encode_world(POSE, goal, [obstacle]) == v1 + (2048 if near else 0)


def test_near_bit_follows_the_box_yaw():
    # Rotated by 90°, the box's long axis points along world y: an obstacle 1.25 m up is 0.4 m + 0.25 m
    # past the front face's 0.6 m only when the box is rotated.
    obstacle = (0.0, 0.6 + 0.39 + 0.25, 0.25)
    assert se.near_obstacle((0.0, 0.0, math.pi / 2), [obstacle])
    assert not se.near_obstacle((0.0, 0.0, 0.0), [obstacle])  # gap 1.24 − 0.4 − 0.25 = 0.59 m


def test_near_encode_and_decode_round_trip():
    for state in range(0, 4096, 37):
        g, bits, near = se.decode_near(state)
        assert se.encode_near(se.encode(g, bits), near) == state
    with pytest.raises(ConfigError, match=r"^state must lie in 0..4095, got 4096$"):
        se.decode_near(4096)
    with pytest.raises(ConfigError, match=r"^v1_state must lie in 0..2047, got 2048$"):
        se.encode_near(2048, True)


def test_near_state_is_the_v1_state_plus_the_bit_on_random_layouts():
    task = BoxPushingTask()
    encoding = task.encoding
    stream = LayoutStream(task, 3)
    seen_near = seen_far = 0
    for layout in stream.take(300):
        v1 = se.encode_world(layout.box_pose, layout.goal, layout.discs)
        s = encoding.encode_world(layout.box_pose, layout.goal, layout.discs)
        near = se.near_obstacle(layout.box_pose, layout.discs)
        assert s == v1 + 2048 * near
        seen_near += near
        seen_far += not near
    assert seen_far > 0  # the start keeps 0.7 m of robot room, so starts are never near; this checks both paths


def test_planar_world_hands_out_the_selected_encoding():
    rng = np.random.default_rng(0)
    for name, n_states in (("goal8_obstacle8", 2048), ("goal8_obstacle8_near1", 4096),
                           ("goal8_obstacle8_near1_walls", 4096)):
        world = PlanarWorld(BoxPushingTask(state_encoding=name, obstacle_count_range=(4, 4)))
        assert world.spec.n_states == n_states
        layout = LayoutStream(world.task, 1).next()
        state = world.reset(rng, layout)
        assert state == world.task.encoding.encode_world(layout.box_pose, layout.goal, layout.discs)
        states = [state]
        for _ in range(30):
            result = world.step((0, 1, 2))
            states.append(result.state)
            x, y, yaw = result.info["box_pose"]
            expected = world.task.encoding.encode_world((x, y, yaw), layout.goal, layout.discs)
            assert result.state == expected
            if result.terminated or result.truncated:
                break
        assert all(0 <= s < n_states for s in states)


def test_near_encoding_sets_the_bit_when_the_box_is_pushed_into_an_obstacle():
    # The box at the origin, an obstacle 1.0 m ahead of the front face: pushing forward brings it near.
    task = BoxPushingTask(obstacle_count_range=(0, 0))
    world = PlanarWorld(task)
    from tasks.layout import Layout, Obstacle

    layout = Layout((0.0, 0.0, 0.0), (3.0, 0.0), (Obstacle("bin", 1.85, 0.0, 0.0, 0.25),))
    state = world.reset_to(layout, np.random.default_rng(0))
    assert state < 2048
    nears = []
    for _ in range(20):
        result = world.step((0, 1, 5))
        nears.append(result.state >= 2048)
        if result.terminated or result.truncated or result.info["collision"]:
            break
    assert nears[-1] and not nears[0]


def test_q_tables_of_one_encoding_do_not_load_into_the_other(tmp_path):
    from sqkf import load_q_tables, make_learner, save_q_tables

    old = BoxPushingTask(state_encoding="goal8_obstacle8").spec
    learner = make_learner("sequential_q", old, np.random.default_rng(0))
    path = save_q_tables(tmp_path / "q.npz", learner)
    assert load_q_tables(path, expected=old).header["state_encoding"] == "goal8_obstacle8"
    with pytest.raises(QTableFileError, match="does not match the task"):
        load_q_tables(path, expected=BoxPushingTask().spec)
