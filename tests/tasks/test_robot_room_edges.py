"""Edge cases of the planar world's robot-room rule: robots with no room, noise, rejected actions, round
starts, determinism, the walls encoding's arena and the config round trip."""

import dataclasses
import math

import numpy as np
import pytest

from sqkf.errors import ConfigError
from tasks import state_encoding as se
from tasks.box_task import BoxPushingTask
from tasks.layout import Layout, LayoutStream, Obstacle
from tasks.planar import PlanarConfig, PlanarWorld
from tasks.planar.robot_room import PUSHES_NOT, RobotRoom

TASK = BoxPushingTask()
ROOM = RobotRoom(TASK.pushing_locations, TASK.robot_kinds, TASK.arena_size / 2, TASK.box_radius)


def _blocking_layout(open_locations=()) -> Layout:
    """A box at the origin with a small bin 0.2 m off each pushing location's contact point (none for the
    locations in `open_locations`): no robot fits at a blocked location, and the box touches no bin."""
    bins = []
    for loc in TASK.pushing_locations:
        if loc.action in open_locations:
            continue
        (px, py), (nx, ny) = loc.contact, loc.normal
        bins.append(Obstacle("bin", px - 0.3 * nx, py - 0.3 * ny, 0.0, 0.1))
    return Layout((0.0, 0.0, 0.0), (3.0, 3.0), tuple(bins))


NOISES = [
    {},
    {"push_force_noise_std": 0.2},
    {"push_force_noise_std": 0.2, "action_noise_probability": 0.5},
]


@pytest.mark.parametrize("noise", NOISES)
def test_robots_with_room_nowhere_do_not_push_under_every_noise(noise):
    world = PlanarWorld(TASK, PlanarConfig(robot_room=True, **noise))
    world.reset_to(_blocking_layout(), np.random.default_rng(0))
    for _ in range(3):
        result = world.step((0, 1, 2))
        assert result.info["pushed_at"] == (PUSHES_NOT,) * 3 and result.info["fell_back"] == (True,) * 3
        assert world.box_pose == (0.0, 0.0, 0.0) and not result.info["collision"]
        assert np.array_equal(result.info["difference_rewards"], np.zeros(3))


@pytest.mark.parametrize("noise", NOISES)
def test_a_robot_that_does_not_push_has_a_zero_difference_reward_while_another_moves_the_box(noise):
    world = PlanarWorld(TASK, PlanarConfig(robot_room=True, **noise))
    world.reset_to(_blocking_layout(open_locations=(3,)), np.random.default_rng(0))
    result = world.step((0, 1, 2))
    pushed = result.info["pushed_at"]
    assert pushed[0] == 3 and pushed[1:] == (PUSHES_NOT, PUSHES_NOT)  # only the front face has room, for the first
    assert world.box_pose[0] < 0.0  # pushed from the front: the box moves back (-x)
    diffs = result.info["difference_rewards"]
    assert diffs[1] == 0.0 and diffs[2] == 0.0 and diffs[0] != 0.0


def test_the_no_push_robots_leave_the_box_as_the_single_pusher_would_alone():
    """The zero wrench of a robot that does not push: (3, -1, -1) moves the box as robot 0 pushing at 3 in a
    one-robot task moves it."""
    layout = _blocking_layout(open_locations=(3,))
    world = PlanarWorld(TASK, PlanarConfig(robot_room=True))
    world.reset_to(layout, np.random.default_rng(0))
    result = world.step((0, 1, 2))
    alone = PlanarWorld(dataclasses.replace(TASK, robot_kinds=("p3at",)), PlanarConfig())
    alone.reset_to(layout, np.random.default_rng(0))
    expected = alone.step((3,))
    assert np.array_equal(result.info["box_pose"], expected.info["box_pose"])
    assert result.info["collision"] == expected.info["collision"]


@pytest.mark.parametrize("noise", NOISES)
def test_a_rejected_step_leaves_no_trace(noise):
    """Bad actions raise before the box, the noise generator or the previous locations change: the next
    steps equal those of a world that never saw them."""
    layout = Layout((0.0, -3.35, 0.0), (0.0, 2.0), (Obstacle("bin", -2.0, -3.0, 0.0, 0.25),))
    cfg = PlanarConfig(robot_room=True, **noise)
    tried, fresh = PlanarWorld(TASK, cfg), PlanarWorld(TASK, cfg)
    tried.reset_to(layout, np.random.default_rng(7))
    fresh.reset_to(layout, np.random.default_rng(7))
    first = (tried.step((1, 0, 4)), fresh.step((1, 0, 4)))
    assert first[0].info["fell_back"][0]  # a substitution happened, so a previous location is recorded
    for bad in ((0, 1), (0, 1, 6), (0, 1, PUSHES_NOT), (0.0, 1, 2), (3, 3, 5)):
        with pytest.raises(ConfigError):
            tried.step(bad)
    for key in ((1, 0, 4), (2, 0, 4), (1, 3, 5), (0, 1, 2)):
        a, b = tried.step(key), fresh.step(key)
        assert a.reward == b.reward and a.state == b.state
        assert a.info["pushed_at"] == b.info["pushed_at"] and np.array_equal(a.info["box_pose"], b.info["box_pose"])


def test_a_new_round_forgets_the_last_rounds_locations():
    """The first step of a round substitutes by the chosen location, whatever the robots pushed at before."""
    wall = Layout((0.0, -3.35, 0.0), (0.0, 2.0), ())  # locations 1 and 2 against the wall
    used, fresh = PlanarWorld(TASK, PlanarConfig(robot_room=True)), PlanarWorld(TASK, PlanarConfig(robot_room=True))
    used.reset_to(wall, np.random.default_rng(0))
    used.step((4, 0, 3))  # robot 0 last pushed at 4
    used.reset_to(wall, np.random.default_rng(0))
    fresh.reset_to(wall, np.random.default_rng(0))
    a, b = used.step((1, 0, 3)), fresh.step((1, 0, 3))
    # Free with room: 4 and 5; 5 lies nearer the blocked 1 (the same side of the box).
    assert a.info["pushed_at"] == b.info["pushed_at"] == (5, 0, 3) and a.reward == b.reward
    # Within a round the previous location comes first: after pushing at 4 the blocked 1 falls back to 4.
    used.reset_to(wall, np.random.default_rng(0))
    used.step((4, 0, 3))
    assert used.step((1, 0, 3)).info["pushed_at"] == (4, 0, 3)


def test_same_seed_same_rounds_with_room_and_every_noise():
    cfg = PlanarConfig(robot_room=True, action_noise_probability=0.3, push_force_noise_std=0.2,
                       reward_noise_std=0.1)
    layouts = LayoutStream(TASK, 21).take(6)

    def play():
        world, rng, pick = PlanarWorld(TASK, cfg), np.random.default_rng(3), np.random.default_rng(4)
        trace = []
        for layout in layouts:
            world.reset_to(layout, rng)
            for _ in range(12):
                r = world.step(tuple(int(x) for x in pick.choice(6, 3, replace=False)))
                trace.append((r.state, r.reward, r.info["pushed_at"], r.info["actions"],
                              tuple(r.info["box_pose"].tolist()), tuple(r.info["difference_rewards"].tolist())))
                if r.terminated or r.truncated:
                    break
        return trace

    first = play()
    assert first == play()
    assert any(t[2] != t[3] for t in first)  # the rounds exercise the substitution


def test_substitution_gives_distinct_locations_with_room_on_random_scenes():
    rng = np.random.default_rng(17)
    substituted = 0
    for _ in range(400):
        pose = (float(rng.uniform(-3.3, 3.3)), float(rng.uniform(-3.3, 3.3)), float(rng.uniform(-math.pi, math.pi)))
        discs = [(pose[0] + float(rng.uniform(-1.5, 1.5)), pose[1] + float(rng.uniform(-1.5, 1.5)),
                  float(rng.uniform(0.1, 0.4))) for _ in range(int(rng.integers(0, 4)))]
        chosen = tuple(int(v) for v in rng.permutation(6)[:3])
        previous = tuple(int(v) for v in rng.permutation(6)[:3]) if rng.random() < 0.7 else None
        executed, changed = ROOM.substitute(chosen, previous, pose, discs)
        pushing = [loc for loc in executed if loc != PUSHES_NOT]
        assert len(pushing) == len(set(pushing))
        for i, (a, e, c) in enumerate(zip(chosen, executed, changed)):
            assert c == (a != e)
            assert ROOM.has_room(i, a, pose, discs) == (not c)
            if e != PUSHES_NOT:
                assert ROOM.has_room(i, e, pose, discs)
            if c and previous is not None and e != previous[i] and previous[i] not in executed[:i] + chosen[i:]:
                assert not ROOM.has_room(i, previous[i], pose, discs)  # the previous location comes first
        substituted += any(changed)
    assert 40 < substituted < 400


def test_room_is_the_same_for_a_box_and_obstacles_moved_and_turned_together():
    """Away from the walls the answer depends on the box-frame scene only (frames handled consistently)."""
    rng = np.random.default_rng(8)
    blocked = 0
    for _ in range(150):
        local = [(float(rng.uniform(-1.6, 1.6)), float(rng.uniform(-1.6, 1.6)), float(rng.uniform(0.1, 0.4)))]
        local = [d for d in local if max(abs(d[0]) - 0.6, abs(d[1]) - 0.4) > d[2]]
        x, y, yaw = float(rng.uniform(-1.0, 1.0)), float(rng.uniform(-1.0, 1.0)), float(rng.uniform(-math.pi, math.pi))
        c, s = math.cos(yaw), math.sin(yaw)
        world_discs = [(x + c * dx - s * dy, y + s * dx + c * dy, r) for dx, dy, r in local]
        for robot in range(3):
            for loc in range(6):
                here = ROOM.has_room(robot, loc, (0.0, 0.0, 0.0), local)
                assert ROOM.has_room(robot, loc, (x, y, yaw), world_discs) == here
                blocked += not here
    assert blocked > 0


def test_the_planar_world_states_see_the_walls_of_its_own_arena():
    small = BoxPushingTask(arena_size=6.0, state_encoding=se.WALLS_NAME)
    layout = Layout((2.2, 0.0, 0.0), (-1.0, 0.0), ())  # front face 0.2 m from the 6 m arena's wall, 1.2 m from 8 m's
    state = PlanarWorld(small, PlanarConfig(robot_room=True)).reset_to(layout, np.random.default_rng(0))
    assert se.decode_near(state) == (4, 1, True)
    state = PlanarWorld(BoxPushingTask(state_encoding=se.WALLS_NAME)).reset_to(layout, np.random.default_rng(0))
    assert se.decode_near(state) == (4, 1, False)
    step = PlanarWorld(small, PlanarConfig(robot_room=True))
    step.reset_to(layout, np.random.default_rng(0))
    result = step.step((0, 1, 2))
    x, y, yaw = result.info["box_pose"]
    assert result.state == se.encode_pose_near_walls(x, y, yaw, -1.0, 0.0, (), arena_half=3.0)


def test_configs_saved_before_the_option_load_with_it_off_and_the_flag_parses():
    from analysis.cli import build_parser
    from analysis.config import TrainConfig, config_from_dict

    old = dataclasses.asdict(TrainConfig())
    del old["planar"]["robot_room"]
    assert config_from_dict(old).planar.robot_room is False
    new = dataclasses.asdict(TrainConfig())
    new["planar"]["robot_room"] = True
    assert config_from_dict(new).planar.robot_room is True
    new["planar"]["robot_room"] = "true"
    with pytest.raises(ConfigError, match="robot_room"):
        config_from_dict(new)
    parser = build_parser()
    for text, value in (("true", True), ("false", False)):
        args = parser.parse_args(["train", "--planar.robot-room", text])
        assert args.config__planar__robot_room is value
