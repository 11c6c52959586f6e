import math

import numpy as np
import pytest

from models.specs import OBSTACLES
from sqkf.errors import ConfigError
from tasks.box_task import BoxPushingTask
from tasks.layout import (
    OBSTACLE_KINDS,
    Layout,
    LayoutStream,
    Obstacle,
    footprint_radius,
    gap_to_box,
    layout_rng,
    sample_layout,
)


def test_footprint_radii_come_from_the_obstacle_models():
    assert footprint_radius("bin") == OBSTACLES.bin_radius
    assert footprint_radius("crate") == pytest.approx(math.hypot(*OBSTACLES.crate_size[:2]) / 2)
    with pytest.raises(ConfigError, match=r"unknown obstacle kind 'barrel'; accepted kinds are \('bin', 'crate'\)"):
        footprint_radius("barrel")


def test_layouts_keep_every_clearance():
    task = BoxPushingTask()
    half, a, b = task.arena_size / 2, *task.half_extents
    rng = layout_rng(0)
    kinds, on_path = set(), 0
    for _ in range(500):
        layout = sample_layout(task, rng)
        x, y, yaw = layout.box_pose
        assert abs(x) + task.box_radius + task.robot_clearance <= half
        assert abs(y) + task.box_radius + task.robot_clearance <= half
        gx, gy = layout.goal
        assert math.hypot(gx - x, gy - y) >= task.min_start_goal_distance
        assert max(abs(gx), abs(gy)) + task.box_radius + task.wall_clearance <= half
        assert len(layout.obstacles) <= task.obstacle_count_range[1]
        for i, o in enumerate(layout.obstacles):
            assert isinstance(o, Obstacle) and o.radius == footprint_radius(o.kind)
            kinds.add(o.kind)
            assert gap_to_box(layout.box_pose, a, b, o.x, o.y) >= o.radius + task.robot_clearance
            assert math.hypot(o.x - gx, o.y - gy) >= o.radius + task.box_radius + task.wall_clearance
            assert max(abs(o.x), abs(o.y)) + o.radius + task.wall_clearance <= half
            for p in layout.obstacles[:i]:
                assert math.hypot(o.x - p.x, o.y - p.y) >= o.radius + p.radius + task.wall_clearance
        if layout.obstacles:
            o, (lx, ly) = layout.obstacles[0], (gx - x, gy - y)
            t = ((o.x - x) * lx + (o.y - y) * ly) / (lx * lx + ly * ly)
            side = abs((o.x - x) * ly - (o.y - y) * lx) / math.hypot(lx, ly)
            on_path += 0.35 <= t <= 0.65 and side <= 0.5
        assert layout.discs == tuple((o.x, o.y, o.radius) for o in layout.obstacles)
    assert kinds == set(OBSTACLE_KINDS)
    assert 150 < on_path < 350  # about half the rounds (path_obstacle_probability 0.5), less misses


def test_same_seed_same_layouts_and_streams_are_independent():
    task = BoxPushingTask()
    first = LayoutStream(task, 7).take(5)
    assert LayoutStream(task, 7).take(5) == first
    assert LayoutStream(task, 8).take(5) != first
    evaluation = LayoutStream(task, 7, "evaluation").take(5)
    assert not set(evaluation) & set(first)
    # Not the run's exploration generator: default_rng(seed) draws other layouts.
    assert sample_layout(task, np.random.default_rng(7)) != first[0]


def test_bad_stream_arguments_raise():
    with pytest.raises(ConfigError, match="seed must be an integer >= 0, got -1"):
        layout_rng(-1)
    with pytest.raises(ConfigError, match="unknown layout purpose 'test'; accepted: training, evaluation"):
        LayoutStream(BoxPushingTask(), 0, "test")
    with pytest.raises(ConfigError, match="rng must be a numpy.random.Generator, got int"):
        sample_layout(BoxPushingTask(), 3)


def test_only_the_allowed_kinds_are_drawn():
    task = BoxPushingTask(obstacle_kinds=("crate",), obstacle_count_range=(3, 3))
    layouts = LayoutStream(task, 1).take(20)
    assert {o.kind for layout in layouts for o in layout.obstacles} == {"crate"}
    assert isinstance(layouts[0], Layout)
