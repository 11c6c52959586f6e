"""MJCF models of the testbed: Pioneer 3-DX, Pioneer 3-AT, the pushed box, obstacles and the arena.

`model_path(name)` gives the path of a model's MJCF file; `scene_path(name)` the path of the scene that
shows it. Every number in the models lives in `models.specs`, and `python -m models.generate` writes the
MJCF and the README derivation tables from it. Measuring the models (calibration, pictures) is analysis:
`python -m analysis.tools.model_calibration` and `python -m analysis.tools.model_rendering`.
"""

from __future__ import annotations

import os
from pathlib import Path

# The one place that chooses the headless rendering default (DESIGN §5). Offscreen rendering works without a
# display through EGL (Mesa's software renderer where there is no GPU); a user's own MUJOCO_GL wins. MuJoCo and
# dm_control pick their GL backend when first imported, so every package that renders (tasks.mujoco, analysis,
# the tests) imports `models` before them.
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"

MODELS_DIR = Path(__file__).resolve().parent

_FILES = {
    "pioneer3dx": ("pioneer3dx", "pioneer3dx.xml"),
    "pioneer3at": ("pioneer3at", "pioneer3at.xml"),
    "box": ("box", "box.xml"),
    "bin": ("obstacles", "bin.xml"),
    "crate": ("obstacles", "crate.xml"),
    "arena": ("arena", "arena.xml"),
}

MODEL_NAMES: tuple[str, ...] = tuple(_FILES)

__all__ = ["MODELS_DIR", "MODEL_NAMES", "UnknownModelError", "model_path", "scene_path"]


class UnknownModelError(KeyError):
    """Raised for a model name that is not one of `MODEL_NAMES`."""

    def __str__(self) -> str:  # KeyError would quote the whole message
        return str(self.args[0])


def _lookup(name: str) -> tuple[str, str]:
    try:
        return _FILES[name]
    except KeyError:
        raise UnknownModelError(f"unknown model {name!r}; expected one of: {', '.join(MODEL_NAMES)}") from None


def model_path(name: str) -> Path:
    """Path of a model's own MJCF file, e.g. `model_path("pioneer3dx")` -> models/pioneer3dx/pioneer3dx.xml.

    Raises:
        UnknownModelError: `name` is not one of `MODEL_NAMES`.
    """
    folder, file = _lookup(name)
    return MODELS_DIR / folder / file


def scene_path(name: str) -> Path:
    """Path of the scene.xml that shows a model (bin and crate share models/obstacles/scene.xml).

    Raises:
        UnknownModelError: `name` is not one of `MODEL_NAMES`.
    """
    folder, _ = _lookup(name)
    return MODELS_DIR / folder / "scene.xml"
