"""A MuJoCo evaluation trial whose robots cannot find the box ends as a failed trial, without raising."""

import types

import numpy as np

from analysis.evaluate import mujoco_trial
from tasks.layout import LayoutStream
from tasks.mujoco.decision_world import MujocoDecisionWorld
from tasks.mujoco.perception.state_source import BoxNotFoundError


class _Fixed:
    def act(self, state):
        del state
        return types.SimpleNamespace(actions=(0, 1, 3))


def test_box_not_found_is_a_failed_trial(monkeypatch):
    world = MujocoDecisionWorld(preset="perfect", state="privileged")

    def box_pose():
        raise BoxNotFoundError("nobody saw the box")

    monkeypatch.setattr(world.source, "box_pose", box_pose)
    layout = LayoutStream(world.task, 11).next()
    row, decisions, path = mujoco_trial(world, _Fixed(), np.random.default_rng(0), layout, 0, False)
    assert row["success"] == 0 and row["decisions"] == 1 and row["completion_time_s"] == 0.0
    assert len(decisions) == 1 and len(path) >= 1
    assert row["failure"] == "box_not_found" and decisions[0]["failure"] == "box_not_found"
    assert decisions[0]["fell_back"] == "0 0 0" and decisions[0]["pushed_at"] == "0 1 3"
