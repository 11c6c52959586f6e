"""The ``sensed`` source's box from the lasers alone (the docked start, then face tracking), and the proof
that neither ``sensed`` nor ``perceived`` reads the simulator's box pose."""

import math

import numpy as np
import pytest

from tasks.layout import LayoutStream
from tasks.mujoco.decision_world import MujocoDecisionWorld
from tasks.mujoco.perception.box_estimate import wrap
from tasks.mujoco.perception.laser_box import docked_box
from tasks.mujoco.perception.laser_lines import _mean
from tasks.mujoco.perception.state_source import BoxNotFoundError
from tasks.mujoco.state_sources import SensedState

from ..helpers import PARKED, scripted_env


def _errors(estimate, truth):
    return float(np.hypot(*(np.asarray(estimate[:2]) - truth[:2]))), abs(wrap(float(estimate[2] - truth[2])))


def test_docked_box_inverts_the_pushing_pose():
    env = scripted_env("perfect")
    box = np.array([0.7, -1.2, 2.5])
    for location in range(6):
        robot = env.task.pushing_pose(box, 1, location)
        docked = env.task.pushing_pose((0.0, 0.0, 0.0), 1, location)
        got = docked_box(np.array(robot), docked)
        assert np.allclose(got[:2], box[:2], atol=1e-9) and abs(wrap(got[2] - box[2])) < 1e-9


class _NoBoxPose:
    """Stands in for the task's ground-truth box pose: any call fails the test."""

    def __call__(self, physics):
        raise AssertionError("a robot-side source read the simulator's box pose")


@pytest.mark.parametrize("state", ["sensed", "perceived"])
def test_sources_never_read_the_simulated_box(state, monkeypatch):
    """A round's start and one decision step (all three push the box forward from their start places) under
    ``realistic``, with the task's ``box_pose`` made to fail inside the source's calls: the box estimate
    stays within 10 cm and 3 deg of the truth at the start and 15 cm and 5 deg after the push."""
    world = MujocoDecisionWorld(preset="realistic", state=state)
    task = world.env.task
    true_box = task.box_pose
    layout = LayoutStream(world.task, 0).next()
    rng = np.random.default_rng(3)  # the robots start at (1, 2, 0): the rear face and both right-face places
    # The world itself reads the true box for the reward; only the source is denied it.
    source_box = world.source.box_pose

    def guarded():
        monkeypatch.setattr(task, "box_pose", _NoBoxPose())
        try:
            return source_box()
        finally:
            monkeypatch.setattr(task, "box_pose", true_box)

    observe = world.source.observe

    def guarded_observe(observation, corrections=None):
        monkeypatch.setattr(task, "box_pose", _NoBoxPose())
        try:
            observe(observation, corrections)
        finally:
            monkeypatch.setattr(task, "box_pose", true_box)

    monkeypatch.setattr(world.source, "box_pose", guarded)
    monkeypatch.setattr(world.source, "observe", guarded_observe)
    world.reset(rng, layout)
    pos, yaw = _errors(world.source.box_pose(), true_box(world.env.physics))
    assert all(world.source.confirmed), world.source.confirmed
    assert pos < 0.1 and yaw < math.radians(3.0), (pos, math.degrees(yaw))
    result = world.step(tuple(int(a) for a in task.episode_parameters["pushing_locations"]))  # push at once
    pos, yaw = _errors(world.source.box_pose(), true_box(world.env.physics))
    moved = np.hypot(*(result.info["box_pose"][:2] - np.asarray(layout.box_pose[:2])))
    print(f"\n{state}: box moved {moved:.2f} m; estimate off by {pos * 100:.1f} cm, {math.degrees(yaw):.2f} deg")
    assert moved > 0.3
    assert pos < 0.15 and yaw < math.radians(5.0), (pos, math.degrees(yaw))


def test_sensed_needs_a_confirmed_docked_start():
    """Robots parked away from the box (a scripted layout): no laser confirms a docked start, and the
    sensed source has no box: ``BoxNotFoundError``, never a guess."""
    env = scripted_env("perfect")
    env.task.place(env.physics, box=(0.0, 0.0, 0.0), robots=PARKED, obstacles=[], goal=(3.0, 3.0))
    cfg = env.task.config
    for _ in range(round(cfg.sensing_period / cfg.control_timestep) + 1):
        timestep = env.step([np.zeros(2)] * len(env.action_spec()))
    source = SensedState(env)
    source.reset()
    source.observe(timestep.observation)
    assert source.confirmed == [False] * 3
    with pytest.raises(BoxNotFoundError, match="docked start"):
        source.box_pose()


def test_the_line_fits_mean_is_numpys_bit_for_bit():
    # Sizes across numpy's pairwise-summation blocks, one column and two.
    rng = np.random.default_rng(2)
    for n in (1, 2, 7, 8, 9, 127, 128, 129, 1000):
        values = rng.normal(size=(n, 2)) * 10.0 ** rng.integers(-3, 4, size=(n, 2))
        assert np.array_equal(_mean(values), values.mean(axis=0))
        assert _mean(values[:, 0]) == np.mean(values[:, 0]) and _mean(values[:, 1] ** 2) == np.mean(values[:, 1] ** 2)
