"""The decision-level MuJoCo world: spec, action checks, layouts, one real decision step, state sources."""

import math

import numpy as np
import pytest

from analysis.config import NOISE_PRESETS, STATE_SOURCES
from sqkf.errors import ConfigError
from tasks.layout import LayoutStream
from tasks.mujoco import preset_names
from tasks.mujoco.decision_world import MujocoDecisionWorld
from tasks.mujoco.perception.obstacle_map import cluster_discs
from tasks.mujoco.state_sources import STATE_SOURCES as WORLD_SOURCES
from tasks.mujoco.state_sources import make_state_source
from tasks.planar import PlanarWorld

PLANAR_INFO = ("reward_terms", "difference_rewards", "success", "stalled", "box_pose", "collision", "actions",
               "step", "goal_distance")


@pytest.fixture(scope="module")
def world():
    return MujocoDecisionWorld(preset="perfect", state="privileged")


def test_spec_equals_the_planar_worlds(world):
    assert world.spec == PlanarWorld(task=world.task).spec
    assert world.name == "mujoco"


def test_names_in_the_config_match_the_world():
    assert STATE_SOURCES == WORLD_SOURCES
    assert NOISE_PRESETS == tuple(preset_names())


def test_reset_uses_the_shared_layout(world):
    layout = LayoutStream(world.task, 3).next()
    world.reset(np.random.default_rng(0), layout)
    assert world.layout == layout
    assert np.allclose(world.box_pose, layout.box_pose, atol=1e-3)
    placed = world.env.task.episode_parameters["obstacles"]
    assert [(k, round(x, 6), round(y, 6)) for k, x, y, _ in placed] == \
        [(o.kind, round(o.x, 6), round(o.y, 6)) for o in layout.obstacles]


@pytest.mark.parametrize("encoding", ["goal8_obstacle8_near1", "goal8_obstacle8", "goal8_obstacle8_near1_walls"])
def test_start_state_equals_the_planar_worlds_in_the_selected_encoding(encoding):
    # Same layouts, ground-truth state: both worlds encode the start with the task's selected encoding.
    import dataclasses

    world = MujocoDecisionWorld(preset="perfect", state="privileged")
    task = dataclasses.replace(world.task, state_encoding=encoding)
    world = MujocoDecisionWorld(task=task, preset="perfect", state="privileged")
    planar = PlanarWorld(task=task)
    from tasks.layout import Layout, Obstacle

    layouts = LayoutStream(task, 5).take(2)
    x, y, yaw = layouts[0].box_pose  # and a bin 0.2 m beside the box's long face, inside the near radius
    d = task.box_width / 2 + 0.2 + 0.25
    near = Obstacle("bin", x - d * math.sin(yaw), y + d * math.cos(yaw), 0.0, 0.25)
    layouts.append(Layout(layouts[0].box_pose, layouts[0].goal, (near,)))
    states = []
    for layout in layouts:
        s_mujoco = world.reset(np.random.default_rng(0), layout)
        assert 0 <= s_mujoco < task.encoding.n_states
        assert s_mujoco == planar.reset(np.random.default_rng(0), layout)
        states.append(s_mujoco)
    assert (states[-1] >= 2048) == (encoding != "goal8_obstacle8")  # the near bit, where encoded


@pytest.mark.parametrize("actions, needle", [
    ((0, 1), "one action per robot"),
    ((0, 1, 6), "pushing locations 0..5"),
    ((0, 1, 1.0), "pushing locations 0..5"),
    ((0, True, 2), "pushing locations 0..5"),
    ((2, 2, 0), "same pushing location"),
])
def test_bad_actions_raise_before_any_physics(world, actions, needle):
    world.reset(np.random.default_rng(0), LayoutStream(world.task, 0).next())
    before = world.env.physics.time()
    with pytest.raises(ConfigError, match=needle) as err:
        world.step(actions)
    assert "\n" not in str(err.value)
    assert world.env.physics.time() == before


def test_unknown_state_source_is_one_line(world):
    with pytest.raises(ConfigError, match=r"unknown state source 'camera'; accepted: privileged, sensed"):
        make_state_source("camera", world.env)
    with pytest.raises(ConfigError, match="unknown noise preset"):
        MujocoDecisionWorld(preset="foggy")


def test_one_decision_step_carries_out_the_actions(world):
    layout = LayoutStream(world.task, 0).next()
    world.reset(np.random.default_rng(3), layout)  # this generator starts the robots at (1, 2, 0)
    start = world.env.task.episode_parameters["pushing_locations"]
    actions = tuple(int(a) for a in start)  # keep the start places: no approach, all push at once
    assert actions == (1, 2, 0)
    seen = []
    world.on_control_step = seen.append
    result = world.step(actions)
    world.on_control_step = None
    info = result.info
    assert set(PLANAR_INFO) <= set(info)
    assert np.all(np.isnan(info["difference_rewards"]))
    assert math.isclose(sum(info["reward_terms"].values()), result.reward, abs_tol=1e-9)
    assert info["actions"] == actions and info["step"] == 1
    assert not any(info["moved"]) and all(info["docked"])
    assert info["duration"] >= world.executor_config.push_duration
    dt = world.env.task.config.control_timestep  # the executor's final braking steps call no hook
    assert round(world.executor_config.push_duration / dt) <= len(seen) <= round(info["duration"] / dt)
    assert set(info["approach_contacts"]) == {"robot_robot", "robot_box", "robot_obstacle", "push_robot_robot"}
    moved = np.hypot(*(np.asarray(info["box_pose"][:2]) - layout.box_pose[:2]))
    assert moved > 0.3, "the rear face and both right-face places push the box forward and to the left"
    d = math.hypot(info["box_pose"][0] - layout.goal[0], info["box_pose"][1] - layout.goal[1])
    assert math.isclose(info["goal_distance"], d, abs_tol=1e-9)
    assert np.all(info["localization_error"] == 0.0), "privileged: ground-truth localization"


def test_sensed_obstacles_come_from_laser_hits():
    world = MujocoDecisionWorld(preset="perfect", state="sensed")
    seen = unseen = 0
    for seed in range(6):
        layout = LayoutStream(world.task, seed).next()
        world.reset(np.random.default_rng(0), layout)
        known = world.source.obstacles()
        robots = world.env.task.true_poses(world.env.physics)[:, :2]
        for o in layout.obstacles:
            reach = np.min(np.hypot(*(robots - (o.x, o.y)).T)) - o.radius  # nearest robot to its surface [m]
            found = any(math.hypot(x - o.x, y - o.y) < r + 0.1 for x, y, r in known)
            if reach > 1.5 + 0.35:  # beyond every laser (1.5 m from a mount inside the robot): unknown
                assert not found
                unseen += 1
            seen += found
        for x, y, r in known:  # nothing is invented: each disc lies at a real obstacle
            assert min(math.hypot(x - o.x, y - o.y) - o.radius for o in layout.obstacles) < r
    assert seen >= 1 and unseen >= 1, (seen, unseen)


def test_laser_arc_clusters_into_one_disc_over_the_obstacle():
    centre, radius = np.array([1.0, -2.0]), 0.25
    angles = np.linspace(-math.pi / 2, math.pi / 2, 40)  # the near half of a bin, seen from -x
    arc = centre + radius * np.stack([-np.cos(angles), np.sin(angles)], axis=1)
    cells = np.unique(np.floor(arc / 0.05).astype(int), axis=0)
    far = np.array([[100, 100]])  # one stray cell: dropped as noise
    discs = cluster_discs(np.vstack([cells, far]))
    assert discs.shape == (1, 3)
    x, y, r = discs[0]
    assert math.hypot(x - centre[0], y - centre[1]) + 0.0 < r  # the disc holds the obstacle's centre
    assert r < 0.45


def test_contacts_are_told_apart(world):
    from tasks.mujoco.contacts import ContactClassifier, StepContacts

    layout = LayoutStream(world.task, 0).next()
    world.reset(np.random.default_rng(0), layout)
    task, physics = world.env.task, world.env.physics
    classify = ContactClassifier(world.env)
    contacts = StepContacts(3)
    classify.observe(physics, contacts, [False] * 3)  # the start: everyone clear of the box
    assert not contacts.robot_box.any() and not contacts.robot_obstacle.any() and not contacts.box_collision
    o = layout.obstacles[0]
    bx, by, byaw = layout.box_pose
    rear = (bx - 0.75 * math.cos(byaw), by - 0.75 * math.sin(byaw), byaw)  # bumper into the rear face
    task.place(physics, robots=[(o.x - o.radius - 0.15, o.y, 0.0), rear, None])
    classify.observe(physics, contacts, [False] * 3)
    assert contacts.robot_obstacle.tolist() == [True, False, False]
    assert contacts.robot_box.tolist() == [False, True, False]
    pushing = StepContacts(3)
    classify.observe(physics, pushing, [False] * 3)
    assert not pushing.robot_box.any(), "a robot that was never clear of the box in the step is not counted"


def test_perceived_source_is_registered(world):
    from tasks.mujoco.perception.state_source import PerceivedState

    assert "perceived" in WORLD_SOURCES
    assert isinstance(make_state_source("perceived", world.env), PerceivedState)
