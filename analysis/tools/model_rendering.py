"""Renders each model's picture into its folder: `python -m analysis.tools.model_rendering`.

Writes models/<folder>/<folder>.png from the scene's `render` camera. The arena picture shows the whole
testbed (three robots, the box, two obstacles) from the arena's `tracking` camera. Rendering is offscreen;
MUJOCO_GL defaults to egl (Mesa's software renderer works headless) when no display is set.
"""

from __future__ import annotations

import argparse
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.image  # noqa: E402
import mujoco  # noqa: E402

from models import MODELS_DIR  # noqa: E402
from models.compose import Placement, compose  # noqa: E402

WIDTH, HEIGHT = 800, 600
SCENES = ("pioneer3dx", "pioneer3at", "box", "obstacles")


def testbed_model() -> mujoco.MjModel:
    """The arena with two 3-DX and a 3-AT behind the box's long face, a bin and a crate."""
    return compose(
        [
            Placement("box", 0.0, 0.5, 0.3),
            Placement("pioneer3dx", -0.55, -0.4, math.pi / 2 + 0.3),
            Placement("pioneer3at", 0.2, -0.6, math.pi / 2 + 0.3),
            Placement("pioneer3dx", 1.0, -0.1, math.pi / 2 + 0.3),
            Placement("bin", -1.8, 1.6),
            Placement("crate", 1.8, 2.0, 0.4),
        ]
    ).compile()


def render(model: mujoco.MjModel, camera: str, width: int = WIDTH, height: int = HEIGHT):
    """An RGB image (height, width, 3) of the model at its initial pose, from `camera`."""
    data = mujoco.MjData(model)
    if model.nkey:
        mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    with mujoco.Renderer(model, height, width) as renderer:
        renderer.update_scene(data, camera=camera)
        return renderer.render()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.parse_args(argv)
    for folder in SCENES:
        model = mujoco.MjModel.from_xml_path(str(MODELS_DIR / folder / "scene.xml"))
        path = MODELS_DIR / folder / f"{folder}.png"
        matplotlib.image.imsave(path, render(model, "render"))
        print(f"wrote {path.relative_to(MODELS_DIR.parent)}")
    path = MODELS_DIR / "arena" / "arena.png"
    matplotlib.image.imsave(path, render(testbed_model(), "tracking", 1024, 768))
    print(f"wrote {path.relative_to(MODELS_DIR.parent)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
