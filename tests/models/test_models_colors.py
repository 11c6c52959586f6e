"""Blob colours survive the scene lighting: HSV segmentation of an onboard render finds each face's pattern,
and nothing else in view (box, robots, obstacles, arena) is saturated enough to pass for a blob."""

from __future__ import annotations

import math
from collections import Counter

import matplotlib.colors  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from scipy import ndimage  # noqa: E402

from models import specs as S  # noqa: E402
from models.compose import Placement, compose  # noqa: E402

SATURATION_MIN = 0.6  # blob pixels render near 0.9; the most saturated neutral part (robot red) near 0.48
VALUE_MIN = 0.3
HUES = {"red": (0.95, 0.04), "yellow": (0.1, 0.2), "green": (0.25, 0.45), "blue": (0.55, 0.72)}
VIEWS = {
    "px": (2.4, 0.0, math.pi),
    "nx": (-2.4, 0.0, 0.0),
    "py": (0.0, 2.0, -math.pi / 2),
    "ny": (0.0, -2.0, math.pi / 2),
}


def _render(placements, camera: str, width: int = 320, height: int = 240) -> np.ndarray:
    model = compose(placements).compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with mujoco.Renderer(model, height, width) as renderer:
        renderer.update_scene(data, camera=camera)
        return renderer.render()


def _hue_name(hue: float) -> str | None:
    for name, (lo, hi) in HUES.items():
        if (lo <= hue <= hi) if lo < hi else (hue >= lo or hue <= hi):
            return name
    return None


def _segment(image: np.ndarray) -> tuple[Counter, float]:
    hsv = matplotlib.colors.rgb_to_hsv(image / 255.0)
    mask = (hsv[..., 1] > SATURATION_MIN) & (hsv[..., 2] > VALUE_MIN)
    labels, count = ndimage.label(mask)
    found = Counter()
    for k in range(1, count + 1):
        region = labels == k
        if region.sum() < 30:
            continue
        found[_hue_name(float(np.median(hsv[..., 0][region])))] += 1
    return found, float(hsv[..., 1][~mask].max())


@pytest.mark.parametrize("face", sorted(VIEWS))
def test_onboard_camera_tells_the_faces_apart(face):
    x, y, yaw = VIEWS[face]
    image = _render([Placement("box", label="box"), Placement("pioneer3dx", x, y, yaw, label="r")], "r/onboard")
    found, neutral_saturation = _segment(image)
    expected = Counter(b.color for b in S.BOX_BLOBS if b.face == face)
    print(
        f"\nface {face}: found {dict(found)}, expected {dict(expected)}, max neutral saturation "
        f"{neutral_saturation:.2f}"
    )
    assert found == expected


def test_robots_and_obstacles_never_look_like_blobs():
    placements = [
        Placement("pioneer3dx", 0.0, 0.0, 0.0, label="r"),
        Placement("pioneer3dx", 1.5, 0.4, 2.5),
        Placement("pioneer3at", 1.8, -0.5, 1.0),
        Placement("bin", 2.5, 1.2),
        Placement("crate", 2.6, -1.0, 0.5),
    ]
    image = _render(placements, "r/onboard")
    found, neutral_saturation = _segment(image)
    print(f"\nrobots and obstacles: saturated regions {dict(found)}, max saturation {neutral_saturation:.2f}")
    assert not found
