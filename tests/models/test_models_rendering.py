"""The offscreen pictures of `python -m analysis.tools.model_rendering`: every scene renders headless, and the
robots' chassis meshes show up in the picture."""

from __future__ import annotations

import mujoco
import numpy as np

from analysis.tools import model_rendering as R
from models import MODELS_DIR


def test_robot_scenes_render_their_chassis_meshes():
    for folder in ("pioneer3dx", "pioneer3at"):
        model = mujoco.MjModel.from_xml_path(str(MODELS_DIR / folder / "scene.xml"))
        image = R.render(model, "render", 160, 120)
        assert image.shape == (120, 160, 3)
        # Hide the meshes: the picture changes, so they are in view.
        bare = model.__copy__()
        bare.geom_rgba[bare.geom_type == mujoco.mjtGeom.mjGEOM_MESH, 3] = 0.0
        changed = np.any(image != R.render(bare, "render", 160, 120), axis=2).mean()
        print(f"\n{folder}: {100 * changed:.1f}% of the pixels show a chassis mesh")
        assert changed > 0.01


def test_testbed_picture_compiles_and_renders():
    image = R.render(R.testbed_model(), "tracking", 160, 120)
    assert image.std() > 5.0
