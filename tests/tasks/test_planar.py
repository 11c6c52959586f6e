import itertools
import math

import numpy as np
import pytest

from models.specs import BOX, PUSH
from sqkf.errors import ConfigError
from tasks.box_task import BoxPushingTask
from tasks.interface import DecisionWorld
from tasks.layout import footprint_radius
from tasks.planar import Layout, Obstacle, PlanarConfig, PlanarWorld, physics
from tasks.reward import RewardWeights

JOINT_ACTIONS = list(itertools.permutations(range(6), 3))
NO_OBSTACLES = BoxPushingTask(obstacle_count_range=(0, 0))


def _rng(seed=0):
    return np.random.default_rng(seed)


def _disc(x, y, r):
    return Obstacle("bin", x, y, 0.0, r)


def _push_direction():
    """Unit box-frame direction of the joint action (0, 1, 2): the 3-AT at the rear, both 3-DX on the right."""
    config = PlanarConfig()
    fx, fy = config.push_force_p3at, 2 * config.push_force_p3dx
    return fx / math.hypot(fx, fy), fy / math.hypot(fx, fy)


#: Three 3-DX: (0, 1, 5) leaves the box still (1 and 5 cancel; one 3-DX alone cannot slide it).
THREE_DX = BoxPushingTask(obstacle_count_range=(0, 0), robot_kinds=("p3dx",) * 3)


def _world_at(pose, goal=(3.5, 3.5), obstacles=(), task=NO_OBSTACLES, config=None, seed=0):
    world = PlanarWorld(task, config)
    world.reset_to(Layout(pose, goal, tuple(_disc(*o) for o in obstacles)), _rng(seed))
    return world


def _penetrates(world):
    x, y, yaw = world.box_pose
    c, s = math.cos(yaw), math.sin(yaw)
    a, b = world.task.half_extents
    if physics.box_hits_walls(x, y, c, s, a, b, world.task.arena_size / 2):
        return True
    return any(physics.box_hits_disc(x, y, c, s, a, b, *o) for o in world.obstacles)


def test_is_a_decision_world_with_the_task_spec():
    world = PlanarWorld()
    assert isinstance(world, DecisionWorld)
    assert world.name == "planar"
    spec = world.spec
    assert spec.n_states == 4096
    assert spec.n_robots == 3
    assert spec.action_sets == ((0, 1, 2, 3, 4, 5),) * 3
    assert spec.omega == frozenset()
    assert (spec.state_encoding, spec.state_encoding_version) == ("goal8_obstacle8_near1", 1)
    state = world.reset(_rng())
    assert 0 <= state < 4096


def test_symmetric_push_translates_without_rotation():
    # Two Pioneer 3-DX at the two locations of the right face push the box straight along its +y axis.
    task = BoxPushingTask(obstacle_count_range=(0, 0), robot_kinds=("p3dx", "p3dx"))
    yaw = 0.4
    world = _world_at((-1.0, -1.0, yaw), task=task)
    result = world.step((1, 2))
    x, y, new_yaw = result.info["box_pose"]
    assert new_yaw == pytest.approx(yaw, abs=1e-12)
    moved = math.hypot(x + 1.0, y + 1.0)
    assert moved > 0.1
    # along the box's +y axis, which points at world angle yaw + 90°
    assert math.atan2(y + 1.0, x + 1.0) == pytest.approx(yaw + math.pi / 2, abs=1e-9)
    assert result.info["reward_terms"]["rotation"] == 0.0
    # with all three robots: 3-AT at the rear centre, the 3-DX pair on the right face: still no rotation
    world = _world_at((-1.0, -1.0, yaw))
    result = world.step((0, 1, 2))
    assert result.info["box_pose"][2] == pytest.approx(yaw, abs=1e-12)


@pytest.mark.parametrize(("actions", "sign"), [((2, 0, 3), 1.0), ((5, 0, 3), 1.0), ((1, 0, 3), -1.0),
                                               ((4, 0, 3), -1.0)])
def test_off_centre_push_rotates_with_the_right_sign(actions, sign):
    # The 3-AT pushes off-centre on a long face; the 3-DX pair pushes the two short faces against each
    # other (no moment). Locations 2 and 5 turn the box counter-clockwise (positive), 1 and 4 clockwise.
    world = _world_at((0.0, 0.0, -0.3))
    result = world.step(actions)
    dyaw = result.info["box_pose"][2] + 0.3
    assert sign * dyaw > 0.05
    assert result.info["reward_terms"]["rotation"] == pytest.approx(-0.5 * abs(dyaw))


def test_pushes_follow_the_measured_forces_against_the_box_friction():
    # The defaults come from models.specs: a 3-DX (PUSH.push_force_3dx) is below the box's sliding force,
    # the 3-AT (PUSH.push_force_3at) above it, two 3-DX together above it.
    def moved(kinds, actions):
        task = BoxPushingTask(obstacle_count_range=(0, 0), robot_kinds=kinds)
        world = _world_at((0.0, 0.0, 0.0), task=task)
        x, y, _ = world.step(actions).info["box_pose"]
        return math.hypot(x, y)

    assert PUSH.push_force_3dx < BOX.sliding_force < PUSH.push_force_3at < 2 * BOX.sliding_force
    assert BOX.sliding_force < 2 * PUSH.push_force_3dx
    assert moved(("p3dx",), (0,)) == 0.0
    assert moved(("p3dx",), (2,)) == 0.0
    assert moved(("p3at",), (0,)) > 0.2
    assert moved(("p3dx", "p3dx"), (1, 2)) > 0.12
    assert moved(("p3dx", "p3dx"), (0, 3)) == 0.0  # opposite pushes cancel
    assert moved(("p3at", "p3dx"), (0, 3)) == 0.0  # the 3-AT less a 3-DX is below the sliding force
    assert moved(("p3at", "p3dx", "p3dx"), (0, 1, 2)) > 0.4


def test_obstacle_blocks_the_box():
    # A disc 0.1 m beyond the left face (+y); the push (0, 5, 4)... pushes the box toward it.
    obstacle = (0.0, 0.4 + 0.1 + 0.25, 0.25)
    world = _world_at((0.0, 0.0, 0.0), obstacles=[obstacle])
    free = _world_at((0.0, 0.0, 0.0))
    blocked_result = world.step((0, 1, 2))
    free_result = free.step((0, 1, 2))
    assert blocked_result.info["collision"] is True
    assert free_result.info["collision"] is False
    assert blocked_result.info["reward_terms"]["collision"] == -1.0
    assert not _penetrates(world)
    assert blocked_result.info["box_pose"][1] < free_result.info["box_pose"][1]
    # pushing on keeps it out of the obstacle
    for _ in range(5):
        result = world.step((0, 1, 2))
        assert not _penetrates(world)
        assert result.info["collision"] or result.info["box_pose"][0] > 0.3
        if result.done:
            break


def test_wall_blocks_the_box():
    world = _world_at((3.0, 0.0, 0.0))  # front face 0.4 m from the east wall
    for _ in range(4):
        result = world.step((0, 4, 5))  # forward, sideways to the right (−y) a little turning
        assert not _penetrates(world)
    assert result.info["collision"] is True
    assert world.box_pose[0] + 0.6 <= 4.0


def test_random_rollouts_never_penetrate_and_terms_sum_to_reward():
    config = PlanarConfig(reward_noise_std=0.1, reward_noise_drift=0.01, action_noise_probability=0.1,
                          push_force_noise_std=0.1)
    for seed in range(6):
        world = PlanarWorld(BoxPushingTask(obstacle_count_range=(3, 4)), config)
        rng = _rng(seed)
        policy = _rng(100 + seed)
        world.reset(rng)
        for _ in range(150):
            result = world.step(JOINT_ACTIONS[policy.integers(len(JOINT_ACTIONS))])
            terms = result.info["reward_terms"]
            assert math.isclose(sum(terms.values()), result.reward, abs_tol=1e-12)
            assert set(terms) == {"progress", "rotation", "collision", "goal", "time", "stall", "noise"}
            assert not _penetrates(world)
            assert 0 <= result.state < world.spec.n_states
            if result.done:
                world.reset(rng)


@pytest.mark.parametrize("weights", [RewardWeights(), RewardWeights(time=0.0, stall=0.0)])
def test_difference_rewards_match_worlds_without_that_robot(weights):
    layout = Layout((0.0, 0.0, 0.3), (3.0, 2.0), (_disc(1.0, 1.3, 0.3),))
    kinds = ("p3at", "p3dx", "p3dx")

    def task(kinds):
        return BoxPushingTask(robot_kinds=kinds, reward_weights=weights)

    for actions in [(0, 1, 2), (2, 0, 3), (5, 4, 3), (1, 3, 0)]:
        world = PlanarWorld(task(kinds))
        world.reset_to(layout, _rng())
        for _ in range(3):  # a few steps in so that contacts can occur
            result = world.step(actions)
            pose = world.box_pose
            if result.done:
                break
        # one more step from `pose`, compared with worlds that lack one robot
        world = PlanarWorld(task(kinds))
        world.reset_to(layout._replace(box_pose=pose), _rng())
        result = world.step(actions)
        for i in range(3):
            reduced = PlanarWorld(task(kinds[:i] + kinds[i + 1:]))
            reduced.reset_to(layout._replace(box_pose=pose), _rng())
            without = reduced.step(actions[:i] + actions[i + 1:])
            assert result.info["difference_rewards"][i] == pytest.approx(result.reward - without.reward,
                                                                         abs=1e-12)


def test_difference_rewards_share_the_noise_draws():
    layout = Layout((0.0, 0.0, 0.0), (3.0, 2.0), ())
    noisy = PlanarWorld(NO_OBSTACLES, PlanarConfig(reward_noise_std=0.5, reward_noise_drift=0.2))
    clean = PlanarWorld(NO_OBSTACLES)
    noisy.reset_to(layout, _rng(1))
    clean.reset_to(layout, _rng(1))
    for actions in [(0, 1, 2), (2, 0, 3), (5, 4, 3)]:
        a, b = noisy.step(actions), clean.step(actions)
        np.testing.assert_allclose(a.info["difference_rewards"], b.info["difference_rewards"], atol=1e-12)
        assert a.reward == pytest.approx(b.reward + a.info["reward_terms"]["noise"])


def test_difference_rewards_can_be_turned_off():
    world = PlanarWorld(config=PlanarConfig(difference_rewards=False))
    world.reset(_rng())
    assert np.isnan(world.step((0, 1, 2)).info["difference_rewards"]).all()


def test_reward_noise_is_a_random_walk():
    config = PlanarConfig(reward_noise_std=0.0, reward_noise_drift=0.1)
    world = _world_at((0.0, 0.0, 0.0), config=config)
    noises = [world.step((0, 3, 1)).info["reward_terms"]["noise"] for _ in range(4)]
    assert noises == pytest.approx([0.0, 0.1, 0.2, 0.3])


def test_same_seed_gives_identical_trajectories():
    config = PlanarConfig(reward_noise_std=0.1, action_noise_probability=0.2, push_force_noise_std=0.1)

    def trajectory(seed):
        world = PlanarWorld(config=config)
        rng = _rng(seed)
        policy = _rng(seed + 1000)
        out = [world.reset(rng)]
        for _ in range(300):
            result = world.step(JOINT_ACTIONS[policy.integers(len(JOINT_ACTIONS))])
            out.append((result.state, result.reward, tuple(result.info["box_pose"]), result.info["actions"],
                        tuple(result.info["difference_rewards"])))
            if result.done:
                out.append(world.reset(rng))
        return out

    assert trajectory(7) == trajectory(7)
    assert trajectory(7) != trajectory(8)


def test_round_reaches_the_goal():
    # (0, 1, 2) moves the box along the box-frame direction of the 3-AT's push and both 3-DX's; the goal
    # lies 0.5 m that way.
    u = _push_direction()
    world = _world_at((0.0, 0.0, 0.0), goal=(0.5 * u[0], 0.5 * u[1]))
    result = world.step((0, 1, 2))
    assert result.terminated and not result.truncated
    assert result.info["success"] is True
    assert result.info["reward_terms"]["goal"] == 10.0
    with pytest.raises(RuntimeError, match="call reset"):
        world.step((0, 1, 2))


def test_goal_is_detected_along_the_chord():
    # the goal 0.16 m beside the box's path and halfway along it: both ends lie outside 0.3 m
    u = _push_direction()
    world = _world_at((0.0, 0.0, 0.0))
    step = math.hypot(*world.step((0, 1, 2)).info["box_pose"][:2])
    half = step / 2
    goal = (half * u[0] - 0.28 * u[1], half * u[1] + 0.28 * u[0])
    world = _world_at((0.0, 0.0, 0.0), goal=goal)
    result = world.step((0, 1, 2))
    assert result.info["goal_distance"] > 0.3
    assert result.terminated


def test_step_cap_truncates():
    task = BoxPushingTask(obstacle_count_range=(0, 0), max_decision_steps=3)
    world = _world_at((-2.0, -2.0, 0.0), goal=(3.0, 3.0), task=task)
    results = [world.step(a) for a in [(0, 1, 2), (0, 5, 4), (0, 1, 2)]]
    assert [r.truncated for r in results] == [False, False, True]
    assert not any(r.terminated or r.info["stalled"] for r in results)


def test_stall_truncates():
    world = _world_at((0.0, 0.0, 0.0), task=THREE_DX)
    window = world.task.stall_window
    results = [world.step((0, 1, 5)) for _ in range(window)]
    assert [r.truncated for r in results] == [False] * (window - 1) + [True]
    assert results[-1].info["stalled"] is True
    assert not results[-1].terminated
    assert results[-1].info["reward_terms"]["stall"] == -RewardWeights().stall  # on by default


def test_stall_penalty_and_its_difference_rewards():
    # With a stall penalty, the stalling step carries it; a robot whose removal would have moved the box
    # (and so avoided the stall) gets the penalty in its difference reward. (1, 2, 4): the two 3-DX on the
    # right face push +y, the one at 4 holds them back (net 32 N, below the sliding force).
    world = _world_at((0.0, 0.0, 0.0), task=THREE_DX)
    window = world.task.stall_window
    for _ in range(window - 1):
        result = world.step((1, 2, 4))
        assert result.reward == pytest.approx(-0.1)
    result = world.step((1, 2, 4))
    assert result.info["stalled"]
    assert result.info["reward_terms"]["stall"] == -2.0
    assert result.reward == pytest.approx(-2.1)
    # Without robot 2 the two pushes on the right face slide the box.
    diffs = result.info["difference_rewards"]
    free = PlanarWorld(BoxPushingTask(obstacle_count_range=(0, 0), robot_kinds=("p3dx",) * 2))
    free.reset_to(Layout((0.0, 0.0, 0.0), (3.5, 3.5), ()), _rng())
    without_2 = free.step((1, 2))
    assert without_2.info["box_pose"][1] > 0.1
    assert diffs[2] == pytest.approx(result.reward - without_2.reward)
    assert diffs[0] == pytest.approx(0.0)  # without robot 0 the box stays still: stalled as well


def test_layouts_respect_the_task():
    task = BoxPushingTask()
    for seed in range(100):
        world = PlanarWorld(task)
        world.reset(_rng(seed))
        layout = world.layout
        x, y, _ = layout.box_pose
        assert math.hypot(layout.goal[0] - x, layout.goal[1] - y) >= task.min_start_goal_distance
        assert not _penetrates(world)
        assert 0 <= len(layout.obstacles) <= 4
        for ox, oy, r in layout.discs:
            assert r in (0.25, pytest.approx(math.hypot(0.25, 0.2)))
            assert abs(ox) + r <= 4.0 and abs(oy) + r <= 4.0


def test_action_noise_replaces_actions_without_conflicts():
    world = PlanarWorld(config=PlanarConfig(action_noise_probability=1.0))
    world.reset(_rng(2))
    for _ in range(20):
        executed = world.step((0, 1, 2)).info["actions"]
        assert len(set(executed)) == 3


def test_bad_actions_raise():
    world = PlanarWorld()
    with pytest.raises(RuntimeError, match=r"call reset\(\) before step\(\)"):
        world.step((0, 1, 2))
    world.reset(_rng())
    with pytest.raises(ConfigError, match=r"two robots took the same pushing location \(Ω is empty\), "
                                          r"got \(1, 1, 2\)"):
        world.step((1, 1, 2))
    with pytest.raises(ConfigError, match=r"step\(\) needs one action per robot \(3\), got 2"):
        world.step((1, 2))
    with pytest.raises(ConfigError, match=r"actions must be pushing locations 0..5, got \(0, 1, 6\)"):
        world.step((0, 1, 6))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"box_mass": -1.0}, "box_mass must be a finite number > 0, got -1.0"),
        ({"substeps": 0}, "substeps must be an integer >= 1, got 0"),
        ({"action_noise_probability": 1.5}, "action_noise_probability must lie in [0, 1], got 1.5"),
        ({"reward_noise_std": -0.1}, "reward_noise_std must be a finite number >= 0, got -0.1"),
        ({"reward_noise_drift": math.inf}, "reward_noise_drift must be a finite number, got inf"),
    ],
)
def test_bad_config_raises(kwargs, message):
    with pytest.raises(ConfigError) as excinfo:
        PlanarConfig(**kwargs)
    assert message in str(excinfo.value)


def test_bad_start_layout_raises():
    world = PlanarWorld()
    with pytest.raises(ConfigError, match="crosses the arena's walls"):
        world.reset_to(Layout((3.8, 0.0, 0.0), (0.0, 0.0), ()), _rng())
    with pytest.raises(ConfigError, match="overlaps the obstacle"):
        world.reset_to(Layout((0.0, 0.0, 0.0), (3.0, 0.0), (_disc(0.5, 0.0, 0.2),)), _rng())
    with pytest.raises(ConfigError, match=r"obstacles must be tasks.layout.Obstacle \(kind, x, y, yaw, radius\)"):
        world.reset_to(Layout((0.0, 0.0, 0.0), (3.0, 0.0), ((0.5, 0.0, 0.2),)), _rng())
    with pytest.raises(ConfigError, match="rng must be a numpy.random.Generator, got int"):
        world.reset(0)


def test_documented_defaults_match_the_code():
    doc = PlanarWorld.__doc__
    task = BoxPushingTask()
    assert f"``task.max_decision_steps`` ({task.max_decision_steps})" in doc
    assert f"``task.stall_window`` ({task.stall_window})" in doc
    assert f"``task.stall_distance`` ({task.stall_distance * 100:g} cm)" in doc
    assert f"``task.stall_rotation`` ({task.stall_rotation:g} rad)" in doc
    assert f"at least {task.min_start_goal_distance:g} m away" in doc
    lo, hi = task.obstacle_count_range
    assert f"{lo}–{hi} obstacles (bins and crates" in doc
    assert f"{footprint_radius('bin'):g} m for a bin, {footprint_radius('crate'):.2f} m for" in doc
    assert f"{task.arena_size:g} m × {task.arena_size:g} m walls" in doc


def test_planar_config_docstring_quotes_the_current_numbers():
    # The docstring quotes models.specs and measured motions: it must follow them when they change.
    doc = " ".join(PlanarConfig.__doc__.split())
    config = PlanarConfig()
    f_max, tau_max = physics.friction_limits(config.box_mass, config.box_friction, 0.6, 0.4, config.box_support)
    assert f"{BOX.mass:g} kg, μ = {BOX.friction[0]:g}" in doc
    assert f"{PUSH.push_force_3at:.1f} N for the 3-AT, {PUSH.push_force_3dx:.1f} N for the 3-DX" in doc
    assert f"= {f_max:.1f} N" in doc and f"τ_max = {tau_max:.1f} N·m" in doc

    def moved(kinds, actions):
        world = _world_at((0.0, 0.0, 0.0), task=BoxPushingTask(obstacle_count_range=(0, 0), robot_kinds=kinds))
        x, y, yaw = world.step(actions).info["box_pose"]
        return math.hypot(x, y), math.degrees(yaw)

    assert f"{moved(('p3at',), (0,))[0]:.2f} m from a short face" in doc
    distance, turn = moved(("p3at",), (2,))
    assert f"{distance:.2f} m (turning {turn:.0f}°)" in doc
    assert f"on one long face move it {moved(('p3dx', 'p3dx'), (1, 2))[0]:.2f} m" in doc
    pairs = [moved(("p3at", "p3dx"), a)[0] for a in itertools.permutations(range(6), 2)]
    assert f"the 3-AT with a 3-DX {min(d for d in pairs if d > 0.2):.2f}–{max(pairs):.2f} m" in doc
    world = PlanarWorld(NO_OBSTACLES)
    still, farthest = 0, 0.0
    for actions in JOINT_ACTIONS:
        world.reset_to(Layout((0.0, 0.0, 0.0), (3.5, 3.5), ()), _rng())
        x, y, yaw = world.step(actions).info["box_pose"]
        still += x == y == yaw == 0.0
        farthest = max(farthest, math.hypot(x, y))
    assert f"all three up to {farthest:.2f} m" in doc
    assert f"{still} of the 120 conflict-free joint actions leave the box still" in doc


def test_corner_support_sets_the_friction_moment():
    f_max, tau_max = physics.friction_limits(12.0, 0.4, 0.6, 0.4, "corners")
    assert f_max == pytest.approx(0.4 * 12.0 * 9.81)
    assert tau_max == pytest.approx(f_max * math.hypot(0.6, 0.4))
    assert physics.friction_limits(12.0, 0.4, 0.6, 0.4, "uniform")[1] == pytest.approx(f_max * 0.387, abs=0.1)
    with pytest.raises(ConfigError, match=r"box_support must be one of \('corners', 'uniform'\), got 'sand'"):
        PlanarConfig(box_support="sand")


def test_every_exported_name_resolves():
    import tasks.planar

    for name in tasks.planar.__all__:
        assert getattr(tasks.planar, name) is not None
