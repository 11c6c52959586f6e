"""The decision-step executor in the MuJoCo world: a whole step (approach, sync, push) and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sqkf.errors import ConfigError
from tasks.mujoco.control.executor import DecisionStepExecutor, ExecutorConfig
from tasks.mujoco.control.wheel_velocity import drive_geometry


def _place(env):
    """Box at the centre, robots docked at locations 0, 1, 2 (as after a push)."""
    task = env.task
    box = (0.0, 0.0, 0.3)
    env.task.place(env.physics, box=box, robots=[task.pushing_pose(box, i, loc) for i, loc in enumerate((0, 1, 2))],
                   obstacles=[("bin", 2.2, 1.8)], goal=(3.0, 0.0))
    return np.array(box)


def test_drive_geometry_is_the_calibrated_one_and_turns_as_commanded(env):
    task = env.task
    geometry = drive_geometry(task, 0)
    assert (geometry.wheel_radius, geometry.track_width) == pytest.approx(task.odometry_constants[0])
    executor = DecisionStepExecutor(env)
    _place(env)
    env.task.place(env.physics, robots=[(-2.5, -2.5, 0.0), None, None])
    wheels = executor.wheels[0]
    yaw0 = task.true_poses(env.physics)[0, 2]
    turned, steps = 0.0, 30
    for _ in range(steps):
        command = wheels.command(0.0, 0.5)
        ts = env.step([command, np.zeros(2), np.zeros(2)])
        yaw = task.true_poses(env.physics)[0, 2]
        turned += math.remainder(yaw - yaw0, 2 * math.pi)
        yaw0 = yaw
    del ts
    # 30 steps at 0.5 rad/s after a 0.3 s ramp (100 deg/s^2): 1.5 - 0.5 * 0.5 * 0.29 rad commanded.
    commanded = 0.5 * 3.0 - 0.5 * 0.5 * (0.5 / math.radians(100.0))
    assert turned == pytest.approx(commanded, rel=0.15)


def test_a_decision_step_approaches_synchronizes_and_pushes(env):
    box = _place(env)
    executor = DecisionStepExecutor(env, ExecutorConfig(push_duration=3.0))
    executor.locations = [0, 1, 2]
    report = executor.execute([0, 2, 5], box, [(2.2, 1.8, 0.25)], order=[1, 2, 0])
    assert report.moved == [False, True, True]
    assert report.docked == [True, True, True]
    assert report.pushed == [True, True, True] and report.synchronized == [True, True, True]
    assert report.approach_time[0] == 0.0 and min(report.approach_time[1:]) > 0.0
    assert report.duration >= report.approach_duration + 3.0
    # Robot 0 stands still: its path is only the jitter of its own pose estimate (encoder noise, compass).
    assert report.path_length[1] > 1.0 and report.path_length[0] < 0.01
    moved = env.task.box_pose(env.physics)[:2] - box[:2]
    assert np.linalg.norm(moved) > 0.1  # three robots pushing for 3 s slide the 12 kg box
    assert executor.locations == [0, 2, 5]


@pytest.mark.parametrize("locations, box, message", [
    ([0, 1, 7], (0.0, 0.0, 0.0), "unknown pushing location 7; accepted: 0..5"),
    ([0, 1, 1], (0.0, 0.0, 0.0), "pushing locations must be distinct"),
    ([0, 1], (0.0, 0.0, 0.0), "need one pushing location per robot"),
    ([0, 1, 2], (0.0, float("nan"), 0.0), "box_pose must be a finite"),
])
def test_bad_input_is_one_config_error_before_anything_moves(env, locations, box, message):
    executor = DecisionStepExecutor(env)
    before = env.physics.data.time
    with pytest.raises(ConfigError) as err:
        executor.execute(locations, box)
    assert message in str(err.value) and "\n" not in str(err.value)
    assert env.physics.data.time == before


def test_relocalization_at_the_face_undoes_the_slip_of_an_opposed_push(env):
    task = env.task
    box = np.array([0.0, 0.0, 0.0])
    locations = (0, 1, 3)  # the 3-AT pushes +x from the rear face, a 3-DX pushes back from the front face
    task.place(env.physics, box=tuple(box), robots=[task.pushing_pose(box, i, loc) for i, loc in enumerate(locations)],
               obstacles=[], goal=(0.0, -3.0))
    # Placed by hand: the observed scans still show the scene before `place` until the lasers' next scan (every
    # second control step), so stand still for one scan period before the step relocalizes from them.
    timestep = None
    for _ in range(2):
        timestep = env.step([np.zeros(2)] * 3)
    assert all(_sees_placed_scene(env, timestep, i) for i in range(3))
    executor = DecisionStepExecutor(env, ExecutorConfig(push_duration=3.0), timestep)
    executor.locations = list(locations)
    report = executor.execute(list(locations), box)
    assert report.moved == [False, False, False] and report.pushed == [True, True, True]
    observation = report.timestep.observation
    true = task.true_poses(env.physics)
    own = [0, 1, 2], [0, 1, 2]
    before = np.hypot(*(executor.views(observation)[own][:, :2] - true[:, :2]).T)
    assert before[0] > 0.2  # the 3-AT's wheels spun against the opposed push
    executor.relocalize(observation, task.box_pose(env.physics))
    views = executor.views(observation)
    after = np.hypot(*(views[own][:, :2] - true[:, :2]).T)
    assert after[0] < 0.03 and np.all(after < 0.05)
    assert views[1, 0, :2] == pytest.approx(views[0, 0, :2])  # the peers get the corrected pose too


def _sees_placed_scene(env, timestep, robot: int) -> bool:
    """Whether robot ``robot``'s observed laser scan is the one the lasers cast of the scene as it stands."""
    ranges = np.asarray(timestep.observation[robot]["laser"], dtype=float)
    return bool(np.allclose(ranges, env.task.robots[robot].readings.laser))


def _box_contacts(env, robot: int):
    """Whether robot ``robot`` touches the box now (MuJoCo's contact list)."""
    physics, task = env.physics, env.task
    mine = set(np.atleast_1d(physics.bind(task.robots[robot].mjcf_model.find_all("geom")).element_id).tolist())
    box = set(np.atleast_1d(physics.bind(task.box.mjcf_model.find_all("geom")).element_id).tolist())
    d = physics.data.ptr
    pairs = zip(d.contact.geom1[:d.ncon].tolist(), d.contact.geom2[:d.ncon].tolist())
    return any((a in mine and b in box) or (b in mine and a in box) for a, b in pairs)


def test_a_robot_whose_estimate_drifted_relocalizes_at_its_approach_pose_and_docks_on_its_mark(env):
    task = env.task
    box = _place(env)
    executor = DecisionStepExecutor(env)
    executor.locations = [0, 1, 2]
    # Robot 1's estimate 13 cm off across its target face and 15 cm along it, as after a long route: more than
    # the docking leg's laser fix trusts (it would dock on dead reckoning, into the face or beside its mark).
    c, s = math.cos(box[2]), math.sin(box[2])
    executor.corrections[1] = [0.13 * c - 0.15 * s, 0.13 * s + 0.15 * c]
    executor.at_face[1] = False  # no fix at the face it stands at, before the step
    touched = []
    report = executor.approach_step([0, 3, 2], box, [(2.2, 1.8, 0.25)],
                                    on_step=lambda ts: touched.append(_box_contacts(env, 1)))
    assert report.moved == [False, True, False] and report.docked == [True, True, True]
    true = task.true_poses(env.physics)[1]
    target = np.array(task.pushing_pose(box, 1, 3))
    assert np.hypot(*(true[:2] - target[:2])) < 0.05
    assert abs(math.remainder(true[2] - target[2], 2 * math.pi)) < math.radians(5.0)
    estimate = executor.views(report.timestep.observation)[1, 1]
    assert np.hypot(*(estimate[:2] - true[:2])) < 0.04, "the estimate was corrected on the way"
    assert not any(touched), "it never touched the box"
