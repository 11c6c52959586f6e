"""Approach contacts between robots: a pair a push left touching is counted only once it has parted."""

import numpy as np
import pytest

from tasks.layout import LayoutStream
from tasks.mujoco.contacts import ContactClassifier, StepContacts
from tasks.mujoco.decision_world import MujocoDecisionWorld


@pytest.fixture(scope="module")
def world():
    return MujocoDecisionWorld(preset="perfect", state="privileged")


def test_robot_robot_contact_counts_after_the_pair_has_parted(world):
    layout = LayoutStream(world.task, 4).next()
    world.reset(np.random.default_rng(0), layout)
    task, physics = world.env.task, world.env.physics
    bx, by, _ = layout.box_pose
    far = -np.sign([bx, by]) * 2.5  # the arena's other side, away from the box
    task.place(physics, obstacles=[], robots=[(far[0], far[1], 0.0), (far[0], far[1] + 0.40, 0.0),
                                              (far[0] - 1.2, far[1] - 1.2, 0.0)])
    classify, contacts = ContactClassifier(world.env), StepContacts(3)
    classify.observe(physics, contacts, [False] * 3)
    assert physics.data.ncon > 0
    assert contacts.robot_robot.tolist() == [False] * 3, "touching since the step began: not an approach hit"
    task.place(physics, robots=[None, (far[0], far[1] + 0.8, 0.0), None])  # apart
    classify.observe(physics, contacts, [False] * 3)
    assert contacts.robot_robot.tolist() == [False] * 3
    task.place(physics, robots=[None, (far[0], far[1] + 0.40, 0.0), None])  # back into robot 0
    classify.observe(physics, contacts, [False] * 3)
    assert contacts.robot_robot.tolist() == [True, True, False]
    assert contacts.counts()["robot_robot"] == 2


def test_peers_touching_while_both_push_are_not_approach_contacts(world):
    layout = LayoutStream(world.task, 4).next()
    world.reset(np.random.default_rng(0), layout)
    task, physics = world.env.task, world.env.physics
    bx, by, _ = layout.box_pose
    far = -np.sign([bx, by]) * 2.5
    task.place(physics, obstacles=[], robots=[(far[0], far[1] + 0.8, 0.0), (far[0], far[1], 0.0),
                                              (far[0] - 1.2, far[1] - 1.2, 0.0)])
    classify, contacts = ContactClassifier(world.env), StepContacts(3)
    classify.observe(physics, contacts, [True] * 3)
    task.place(physics, robots=[(far[0], far[1] + 0.40, 0.0), None, None])
    classify.observe(physics, contacts, [True, True, False])
    assert contacts.robot_robot.tolist() == [False] * 3
    assert contacts.push_robot_robot.tolist() == [True, True, False]
