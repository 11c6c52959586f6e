"""Randomized physics parameters move the world exactly as a model compiled with those values does."""

import re

import numpy as np
import pytest

import models
from tasks.box_task import BoxPushingTask
from tasks.mujoco import Randomization, make_env

from .helpers import PARKED

_MASS, _FRICTION = 14.0, 0.5


def _box_model(tmp_path, mass: float, friction: float) -> str:
    """The box model with its mass (inertia scaled with it) and sliding friction changed in the MJCF."""
    xml = open(models.model_path("box")).read()
    inertial = re.search(r'mass="([\d.]+)" diaginertia="([\d. ]+)"', xml)
    nominal = float(inertial.group(1))
    inertia = " ".join(f"{float(v) * mass / nominal:.10g}" for v in inertial.group(2).split())
    xml = xml.replace(inertial.group(0), f'mass="{mass:g}" diaginertia="{inertia}"')
    xml = re.sub(r'(class="box_collision">\s*<!--[^>]*-->\s*<geom [^>]*friction=")([\d.]+)', rf"\g<1>{friction:g}",
                 xml)
    path = tmp_path / "box.xml"
    path.write_text(xml)
    return str(path)


def _push(model_paths=None) -> tuple[np.ndarray, np.ndarray]:
    """The 3-AT pushes the box for 3 s from a fixed start; the box pose and the model's derived masses."""
    env = make_env("perfect", seed=0, model_paths=model_paths, definition=BoxPushingTask(obstacle_count_range=(0, 0)),
                   obstacle_slots=1, randomization=Randomization.nominal(box_mass=_MASS, box_friction=_FRICTION))
    env.reset()
    task, physics = env.task, env.physics
    robots = list(PARKED)
    robots[0] = task.pushing_pose((0.0, 0.0, 0.0), 0, 4)  # behind the short face, pushing along +x
    task.place(physics, box=(0.0, 0.0, 0.0), robots=robots, obstacles=[], goal=(3.5, 0.0))
    top = float(env.action_spec()[0].maximum)
    stop = np.zeros(2)
    for _ in range(30):
        env.step([np.full(2, top), stop, stop])
    box = task.box_pose(physics)
    m = physics.model
    body = physics.bind(task.box.body).element_id
    return box, np.array([m.body_subtreemass[body], *m.body_invweight0[body]])


def test_randomized_mass_and_friction_move_as_a_compiled_model(tmp_path):
    randomized, derived = _push()
    compiled, compiled_derived = _push({"box": _box_model(tmp_path, _MASS, _FRICTION)})
    assert np.linalg.norm(compiled[:2]) > 0.3  # the push moved the box
    np.testing.assert_allclose(derived, compiled_derived, rtol=1e-9)  # body_subtreemass, body_invweight0
    np.testing.assert_allclose(randomized[:2], compiled[:2], atol=1e-3)
    assert randomized[2] == pytest.approx(compiled[2], abs=1e-3)
