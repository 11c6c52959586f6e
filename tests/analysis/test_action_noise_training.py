"""Action noise in training: what the world executes and what the learner is told.

The ``action_noise`` condition (`analysis.compare.CONDITIONS`) sets `PlanarConfig.action_noise_probability`:
each robot's chosen location is, with that probability, redrawn uniformly from the locations the other robots
do not take; the draw may give back the robot's own location (one chance in four with three robots and six
locations), so a location actually changes with probability 3p/4. The training loop hands the learner the
executed joint action (``info["actions"]``), never the chosen one.
"""

from __future__ import annotations

import numpy as np

from analysis.config import TrainConfig
from analysis.factory import build_learner, build_world
from analysis.train import play_learning_round
from tasks.layout import LayoutStream
from tasks.planar import PlanarConfig, PlanarWorld
from tests.analysis.learner_spy import LearnerSpy as _Spy


def test_a_robot_changes_location_with_probability_three_quarters_of_p() -> None:
    p = 0.4
    world = PlanarWorld(config=PlanarConfig(action_noise_probability=p))
    rng = np.random.default_rng(3)
    world.reset(rng)
    chosen = (0, 1, 2)
    changed = np.zeros(3)
    steps = 0
    while steps < 4000:
        result = world.step(chosen)
        executed = result.info["actions"]
        assert len(set(executed)) == 3  # no two robots at one location (Ω is empty)
        changed += np.array(executed) != np.array(chosen)
        steps += 1
        if result.terminated or result.truncated:
            world.reset(rng)
    rate = changed / steps
    # binomial standard error at 0.3 over 4000 steps: 0.0072; 4 of them either side
    np.testing.assert_allclose(rate, 0.75 * p, atol=0.03)


class _WorldSpy:
    """A world that records the executed joint action of every step."""

    def __init__(self, world) -> None:
        self._world = world
        self.executed: list[tuple[int, ...]] = []

    def reset(self, rng, layout):
        return self._world.reset(rng, layout)

    def step(self, actions):
        result = self._world.step(actions)
        self.executed.append(tuple(result.info["actions"]))
        return result


def test_the_learner_learns_from_the_executed_actions() -> None:
    config = TrainConfig(learner="sqkf", planar=PlanarConfig(action_noise_probability=0.5))
    world = _WorldSpy(build_world(config))
    rng = np.random.default_rng(0)
    learner = _Spy(build_learner(config, world._world.spec, rng))
    layouts = LayoutStream(config.task, 0)
    for _ in range(5):
        play_learning_round(world, learner, rng, layouts.next())
    assert learner.learned == world.executed
    differ = sum(c != e for c, e in zip(learner.chosen, world.executed))
    assert differ > 0.3 * len(world.executed)  # noise changed many steps, so the test tells the two apart
