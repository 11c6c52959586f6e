"""The planar box's contact models: "stop" at the first overlapping sub-step, or "slide" along what it touches."""

import dataclasses
import math

import numpy as np
import pytest

from sqkf.errors import ConfigError
from tasks.box_task import BoxPushingTask
from tasks.layout import Layout, LayoutStream, Obstacle
from tasks.planar import PlanarConfig, PlanarWorld, contact, physics
from tasks.reward import global_reward_total

TASK = BoxPushingTask()
A, B = TASK.half_extents
HALF = TASK.arena_size / 2
FAR = Layout((0.0, 0.0, 0.0), (-3.0, -3.0), ())  # nothing within reach of a step


def _world(mode: str, task: BoxPushingTask = TASK, **config) -> PlanarWorld:
    return PlanarWorld(task, PlanarConfig(obstacle_contact=mode, **config))


def _step(mode: str, layout: Layout, actions, task: BoxPushingTask = TASK):
    world = _world(mode, task)
    world.reset_to(layout, np.random.default_rng(0))
    return world.step(actions)


def _overlaps(pose, discs) -> bool:
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    return (physics.box_hits_walls(x, y, c, s, A, B, HALF)
            or any(physics.box_hits_disc(x, y, c, s, A, B, ox, oy, r) for ox, oy, r in discs))


def test_a_diagonal_push_into_a_wall_slides_along_it():
    # The 3-AT pushes +x from the rear face, the two 3-DX +y from the right face (their moments cancel): a pure
    # diagonal translation. The box starts 5 cm from the wall at x = +4 m.
    actions = (0, 1, 2)
    free = _step("slide", FAR, actions)
    assert not free.info["collision"]
    fx, fy, _ = free.info["box_pose"]
    assert fx > 0.3 and fy > 0.25  # the free step moves the box 0.36 m along x and 0.29 m along y
    wall = Layout((HALF - A - 0.05, 0.0, 0.0), (-3.0, -3.0), ())
    stop, slide = _step("stop", wall, actions), _step("slide", wall, actions)
    for result in (stop, slide):
        assert result.info["collision"]
        assert result.info["reward_terms"]["collision"] == -TASK.reward_weights.collision
    sx, sy, syaw = slide.info["box_pose"]
    assert HALF - A - 0.05 < sx <= HALF - A and syaw == 0.0
    assert sy == pytest.approx(fy, abs=1e-9)  # the wall removes the normal part only: all of the tangential motion
    tx, ty, _ = stop.info["box_pose"]
    assert tx == pytest.approx(sx) and ty == pytest.approx(fy / 8)  # stop: halted after the one free sub-step


def test_a_head_on_push_into_a_disc_stops():
    # Robots at 0, 1 and 5: the 3-DX pushes cancel, the box moves straight along +x into a bin on its axis.
    layout = Layout((0.0, 0.0, 0.0), (-3.0, -3.0), (Obstacle("bin", A + 0.25 + 0.05, 0.0, 0.0, 0.25),))
    stop, slide = _step("stop", layout, (0, 1, 5)), _step("slide", layout, (0, 1, 5))
    assert slide.info["collision"] and stop.info["collision"]
    assert np.array_equal(slide.info["box_pose"], stop.info["box_pose"])
    assert slide.reward == stop.reward
    x, y, _ = slide.info["box_pose"]
    assert 0.0 < x <= 0.05 and y == 0.0


def test_an_oblique_contact_with_a_disc_slides_round_it():
    # The same straight push (0.27 m along +x when free), the bin ahead of the box's front-left corner, 0.6 mm
    # from it, at 61° from the push: stop halts the box where it is; slide moves it on along the contact's
    # tangent, forward and away from the bin (−y).
    layout = Layout((0.0, 0.0, 0.0), (3.0, -3.0), (Obstacle("bin", A + 0.12, B + 0.22, 0.0, 0.25),))
    stop, slide = _step("stop", layout, (0, 1, 5)), _step("slide", layout, (0, 1, 5))
    assert stop.info["collision"] and slide.info["collision"]
    assert np.array_equal(stop.info["box_pose"], (0.0, 0.0, 0.0))
    x, y, yaw = slide.info["box_pose"]
    assert 0.15 < x < 0.27 and -0.2 < y < -0.05 and yaw == 0.0
    assert not _overlaps((x, y, yaw), layout.discs)
    assert slide.reward > stop.reward  # both collide; the slide made progress toward the goal at (3, −3)


def test_the_slide_translation_obeys_every_contact():
    assert contact.slide_translation(1.0, 1.0, [(-1.0, 0.0)]) == (0.0, 1.0)
    assert contact.slide_translation(-1.0, 1.0, [(-1.0, 0.0)]) == (-1.0, 1.0)  # moving away: untouched
    # A corner of two walls: the translation into both stops; along one wall it is kept.
    assert contact.slide_translation(1.0, 1.0, [(-1.0, 0.0), (0.0, -1.0)]) == (0.0, 0.0)
    assert contact.slide_translation(1.0, -1.0, [(-1.0, 0.0), (0.0, -1.0)]) == (0.0, -1.0)
    # Two contacts 90° apart at 45° to the push: the projections on either tangent enter the other: a wedge.
    r = math.sqrt(0.5)
    assert contact.slide_translation(1.0, 0.0, [(-r, r), (-r, -r)]) == (0.0, 0.0)
    rng = np.random.default_rng(5)
    for _ in range(500):
        normals = [tuple(v / np.linalg.norm(v)) for v in rng.normal(size=(int(rng.integers(1, 4)), 2))]
        t = rng.normal(size=2)
        tx, ty = contact.slide_translation(float(t[0]), float(t[1]), normals)
        assert all(tx * nx + ty * ny >= -1e-12 for nx, ny in normals)
        assert math.hypot(tx, ty) <= math.hypot(*t) + 1e-12


def test_the_disc_normal_points_from_the_centre_to_the_boxs_closest_point():
    assert contact.disc_normal(0.0, 0.0, 1.0, 0.0, A, B, 2.0, 0.1) == (-1.0, 0.0)  # facing the front face
    nx, ny = contact.disc_normal(0.0, 0.0, 1.0, 0.0, A, B, A + 1.0, B + 1.0)  # facing the corner
    assert nx == pytest.approx(-math.sqrt(0.5)) and ny == pytest.approx(-math.sqrt(0.5))
    assert contact.closest_point_on_box(1.0, 1.0, 0.0, 1.0, A, B, 1.0, 3.0) == pytest.approx((1.0, 1.0 + A))
    with pytest.raises(ValueError, match="inside the box"):
        contact.disc_normal(0.0, 0.0, 1.0, 0.0, A, B, 0.1, 0.0)
    assert contact.wall_normals(HALF - 0.5, -HALF + 0.3, 1.0, 0.0, A, B, HALF) == [(-1.0, 0.0), (0.0, 1.0)]
    assert contact.wall_normals(0.0, 0.0, 1.0, 0.0, A, B, HALF) == []


def test_the_box_never_penetrates_from_random_starts_and_pushes():
    """Random layouts and boxes pushed into walls and obstacles, with force noise: no step ends overlapping."""
    rng = np.random.default_rng(17)
    world = _world("slide", push_force_noise_std=0.3)
    stream = LayoutStream(TASK, 23)
    contacts = slid = 0
    for _ in range(150):
        layout = stream.next()
        # Crowd the box: a bin within 0.1 m of its boundary, on a random side.
        x, y, yaw = layout.box_pose
        angle = float(rng.uniform(-math.pi, math.pi))
        qx, qy = contact.closest_point_on_box(x, y, math.cos(yaw), math.sin(yaw), A, B,
                                              x + 3.0 * math.cos(angle), y + 3.0 * math.sin(angle))
        gap = 0.25 + float(rng.uniform(0.005, 0.1))
        crowd = Obstacle("bin", qx + gap * math.cos(angle), qy + gap * math.sin(angle), 0.0, 0.25)
        if physics.box_hits_walls(crowd.x, crowd.y, 1.0, 0.0, 0.25, 0.25, HALF):
            crowd = None
        world.reset_to(layout._replace(obstacles=layout.obstacles + ((crowd,) if crowd else ())), rng)
        discs = world.obstacles
        done = False
        while not done:
            before = world.box_pose
            result = world.step(tuple(int(a) for a in rng.permutation(6)[:3]))
            pose = tuple(float(v) for v in result.info["box_pose"])
            assert not _overlaps(pose, discs), (layout, pose)
            if result.info["collision"]:
                contacts += 1
                slid += math.hypot(pose[0] - before[0], pose[1] - before[1]) > 0.05
            done = result.terminated or result.truncated
    assert contacts > 200 and slid > 50  # the starts exercise contact, and the box slides in many of them


def test_slide_move_never_ends_overlapping_on_random_geometry():
    rng = np.random.default_rng(3)
    for _ in range(2000):
        pose = (float(rng.uniform(-2.5, 2.5)), float(rng.uniform(-2.5, 2.5)), float(rng.uniform(-math.pi, math.pi)))
        discs = [(pose[0] + float(rng.uniform(-1.5, 1.5)), pose[1] + float(rng.uniform(-1.5, 1.5)), 0.3)
                 for _ in range(int(rng.integers(1, 4)))]
        half = float(rng.uniform(3.0, 3.6))
        if _overlaps(pose, discs) or physics.box_hits_walls(*pose[:2], math.cos(pose[2]), math.sin(pose[2]),
                                                            A, B, half):
            continue
        substep = (float(rng.normal(0, 0.1)), float(rng.normal(0, 0.1)), float(rng.normal(0, 0.05)))
        x, y, yaw, _ = contact.slide_move(substep, 8, pose, (A, B, half, discs, True))
        c, s = math.cos(yaw), math.sin(yaw)
        assert not physics.box_hits_walls(x, y, c, s, A, B, half)
        assert not any(physics.box_hits_disc(x, y, c, s, A, B, ox, oy, r) for ox, oy, r in discs)


def _stop_reference(world, motion, x, y, yaw, near):
    """The stop model as first written: the last sub-step pose that overlaps nothing."""
    obstacles, walls = near
    c, s = math.cos(yaw), math.sin(yaw)
    for _ in range(world.config.substeps):
        nx, ny, nyaw = x + c * motion[3] - s * motion[4], y + s * motion[3] + c * motion[4], yaw + motion[5]
        nc, ns = math.cos(nyaw), math.sin(nyaw)
        if (walls and physics.box_hits_walls(nx, ny, nc, ns, A, B, HALF)) or any(
                physics.box_hits_disc(nx, ny, nc, ns, A, B, ox, oy, r) for ox, oy, r in obstacles):
            return x, y, yaw, True
        x, y, yaw, c, s = nx, ny, nyaw, nc, ns
    return x, y, yaw, False


def test_stop_is_the_default_and_keeps_the_first_contact_rule():
    assert PlanarConfig().obstacle_contact == "stop"
    world = PlanarWorld(TASK)
    stream, rng = LayoutStream(TASK, 4), np.random.default_rng(9)
    contacts = 0
    for _ in range(60):
        world.reset_to(stream.next(), rng)
        done = False
        while not done:
            key = tuple(int(a) for a in rng.permutation(6)[:3])
            x, y, yaw = world._x, world._y, world._yaw
            motion, _, sweep = world._motions_for(key, (1.0,) * 3)
            near = world._near(x, y, sweep) if motion is not None else None
            if near is not None:
                got = world._move(motion, x, y, yaw, math.cos(yaw), math.sin(yaw), near)
                assert got == _stop_reference(world, motion, x, y, yaw, near)
                contacts += got[3]
            result = world.step(key)
            done = result.terminated or result.truncated
    assert contacts > 20


def test_both_models_agree_until_the_first_contact():
    stream, rng_a, rng_b = LayoutStream(TASK, 8), np.random.default_rng(2), np.random.default_rng(2)
    stop, slide = _world("stop"), _world("slide")
    differed = 0
    for _ in range(40):
        layout = stream.next()
        stop.reset_to(layout, rng_a)
        slide.reset_to(layout, rng_b)
        done = False
        while not done:
            key = tuple(int(a) for a in rng_a.permutation(6)[:3])
            rng_b.permutation(6)
            a, b = stop.step(key), slide.step(key)
            if a.info["collision"] or b.info["collision"]:
                differed += not np.array_equal(a.info["box_pose"], b.info["box_pose"])
                break
            # (The difference rewards may differ: a counterfactual push may touch where the real one does not.)
            assert np.array_equal(a.info["box_pose"], b.info["box_pose"]) and a.reward == b.reward
            assert a.state == b.state
            done = a.terminated or a.truncated
    assert differed > 5


def test_difference_rewards_slide_too():
    """g(all) − g(all but robot 2): the counterfactual is the two-robot world's step, which slides on the wall."""
    wall = Layout((HALF - A - 0.05, 0.0, 0.0), (-3.0, -3.0), ())
    pair = BoxPushingTask(robot_kinds=("p3at", "p3dx"))
    for mode in ("stop", "slide"):
        full = _step(mode, wall, (0, 1, 2))
        without = _step(mode, wall, (0, 1), pair)
        g_without = without.reward - without.info["reward_terms"]["noise"]
        assert full.info["difference_rewards"][2] == pytest.approx(full.reward - g_without, abs=1e-12)
    slide, stop = _step("slide", wall, (0, 1), pair), _step("stop", wall, (0, 1), pair)
    assert slide.info["box_pose"][1] > stop.info["box_pose"][1] + 0.1  # the counterfactual did slide
    # The direct form of the counterfactual reward, from the slid pose.
    x, y, yaw = slide.info["box_pose"]
    d0 = math.hypot(-3.0 - wall.box_pose[0], -3.0)
    g = global_reward_total(TASK.reward_weights, d0, math.hypot(-3.0 - x, -3.0 - y), yaw, True, False, False)
    assert slide.reward == pytest.approx(g, abs=1e-12)


def test_same_seed_same_slide_rounds():
    def play(seed):
        world, rng, stream = _world("slide", push_force_noise_std=0.2, action_noise_probability=0.1), \
            np.random.default_rng(seed), LayoutStream(TASK, seed)
        poses = []
        for _ in range(5):
            world.reset_to(stream.next(), rng)
            done = False
            while not done:
                result = world.step(tuple(int(a) for a in rng.permutation(6)[:3]))
                poses.append(result.info["box_pose"])
                done = result.terminated or result.truncated
        return np.array(poses)

    assert np.array_equal(play(6), play(6))


def test_config_rejects_unknown_contact_models_in_one_line():
    with pytest.raises(ConfigError, match=r"obstacle_contact must be one of \('stop', 'slide'\), got 'bounce'"):
        PlanarConfig(obstacle_contact="bounce")
    with pytest.raises(ConfigError, match="obstacle_contact must be one of"):
        PlanarConfig(obstacle_contact=None)


def test_the_option_reaches_config_files_and_the_command_line(capsys):
    from analysis.cli import build_parser, main
    from analysis.config import TrainConfig, config_from_dict, make_config

    old = dataclasses.asdict(TrainConfig())
    del old["planar"]["obstacle_contact"]
    assert config_from_dict(old).planar.obstacle_contact == "stop"  # configs saved before the option
    new = dataclasses.asdict(TrainConfig())
    new["planar"]["obstacle_contact"] = "slide"
    assert config_from_dict(new).planar.obstacle_contact == "slide"
    new["planar"]["obstacle_contact"] = "bounce"
    with pytest.raises(ConfigError, match="obstacle_contact"):
        config_from_dict(new)
    args = build_parser().parse_args(["train", "--planar.obstacle-contact", "slide"])
    assert args.config__planar__obstacle_contact == "slide"
    assert make_config({}, **{"planar.obstacle_contact": "slide"}).planar.obstacle_contact == "slide"
    assert main(["train", "--rounds", "1", "--planar.obstacle-contact", "bounce", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "obstacle_contact must be one of ('stop', 'slide')" in err[0]
