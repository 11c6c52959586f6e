"""Blob detection: HSV color segmentation of the box's blob colors, connected components and blob statistics.

**Thresholds.** The hue of each blob color is the hue of its material's rgba in ``models.specs.BOX_BLOBS``
(blue 230°, green 124°, red 0°, yellow 53°); all four materials have saturation ≥ 0.94. Lighting scales a
diffuse color (hue and saturation stay) and adds white specular highlights (saturation falls), so a pixel
counts as a blob color when its saturation is at least ``min_saturation``, its value at least
``min_value`` and its hue within ``hue_tolerance`` of the color's hue. The defaults sit between the blobs
(saturation ≥ 0.94) and every other material of the scene: cardboard 0.31, crate 0.45, robots, bins,
floor and walls below 0.1 (``models.specs``); the nearest hues of two blob colors (red 0°, yellow 53°) are
53° apart. Checked under the scene's lighting on the 50 random views of the detector test
(``tests/tasks/mujoco/perception/test_detector.py``, 160 × 120): the 188,087 blob-colored pixels have
saturation ≥ 0.925 and value ≥ 0.24; every other pixel of value ≥ 0.12 (box, floor, walls, parked robots;
753,548 of them) has saturation ≤ 0.474.

**Components.** ``scipy.ndimage.label`` (8-connectivity) labels each color's mask; the statistics of every
component come from ``numpy.bincount`` over its pixels. Components below ``min_area`` pixels are
dropped (aliased slivers).
"""

from __future__ import annotations

import colorsys
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy import ndimage

from models.specs import BOX_BLOBS
from tasks.mujoco.validation import check_integer, check_number

__all__ = ["BLOB_HUES", "BlobThresholds", "ImageBlob", "color_mask", "detect_blobs", "rgb_to_hsv"]

#: Hue [deg] of each blob color, from its material's rgba.
BLOB_HUES: dict[str, float] = {b.color: 360.0 * colorsys.rgb_to_hsv(*b.rgba[:3])[0] for b in BOX_BLOBS}

_EIGHT = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True)
class BlobThresholds:
    """Segmentation thresholds (see the module docstring).

    Attributes:
        min_saturation: Least HSV saturation of a blob pixel [-].
        min_value: Least HSV value of a blob pixel [-].
        hue_tolerance: Largest hue difference from the color's hue [deg].
        min_area: Least pixels of a blob.
    """

    min_saturation: float = 0.6
    min_value: float = 0.12
    hue_tolerance: float = 20.0
    min_area: int = 6

    def __post_init__(self) -> None:
        check_number("min_saturation", self.min_saturation, 0.0, 1.0)
        check_number("min_value", self.min_value, 0.0, 1.0)
        check_number("hue_tolerance", self.hue_tolerance, 0.0, 26.0, low_open=True, unit=" [deg]")
        check_integer("min_area", self.min_area, 1)


class ImageBlob(NamedTuple):
    """One connected component of one blob color.

    Attributes:
        color: The color's name (a key of ``BLOB_HUES``).
        area: Pixels.
        centroid: (u, v) mean pixel position, u right, v down, pixel centres at +0.5 [px].
        bbox: (u0, v0, u1, v1) pixel bounds, end exclusive [px].
        cut_sides: Whether the blob reaches the left or right border (its u centroid may be biased).
        cut_rows: Whether it reaches the top or bottom border (its u centroid stays unbiased for a disc).
        spread: (σu, σv) standard deviations of its pixels' u and v [px]: twice each is the semi-axis of a
            whole elliptical blob along u and v (a filled ellipse's coordinate variance is a quarter of its
            semi-axis squared), to a fraction of a pixel where its height is a few pixels.
    """

    color: str
    area: int
    centroid: tuple[float, float]
    bbox: tuple[int, int, int, int]
    cut_sides: bool
    cut_rows: bool
    spread: tuple[float, float] = (math.nan, math.nan)

    @property
    def touches_border(self) -> bool:
        """Whether the blob reaches the image border (it may be cut off)."""
        return self.cut_sides or self.cut_rows

    @property
    def height(self) -> int:
        """Vertical extent [px]."""
        return self.bbox[3] - self.bbox[1]

    @property
    def width(self) -> int:
        """Horizontal extent [px]."""
        return self.bbox[2] - self.bbox[0]


def rgb_to_hsv(image: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hue [deg, 0..360), saturation and value [0..1] of an RGB uint8 image (h, w, 3), each (h, w)."""
    rgb = image.astype(np.float32) * (1.0 / 255.0)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    value = np.maximum(np.maximum(r, g), b)
    chroma = value - np.minimum(np.minimum(r, g), b)
    sat = np.where(value > 0, chroma / np.maximum(value, 1e-12), 0.0)
    c = np.maximum(chroma, 1e-12)
    hue = np.where(value == r, ((g - b) / c) % 6.0, np.where(value == g, (b - r) / c + 2.0, (r - g) / c + 4.0))
    return 60.0 * hue, sat, value


def color_mask(hue: np.ndarray, sat: np.ndarray, value: np.ndarray, color: str,
               thresholds: BlobThresholds = BlobThresholds()) -> np.ndarray:
    """Boolean (h, w) mask of the pixels of ``color`` (a key of ``BLOB_HUES``)."""
    diff = np.abs((hue - BLOB_HUES[color] + 180.0) % 360.0 - 180.0)
    return (diff <= thresholds.hue_tolerance) & (sat >= thresholds.min_saturation) & (value >= thresholds.min_value)


def detect_blobs(image: np.ndarray, thresholds: BlobThresholds = BlobThresholds()) -> list[ImageBlob]:
    """The blobs of every blob color in an RGB image.

    Saturation and value are thresholded on the whole image in integer arithmetic; hue is computed for the
    saturated pixels only, and each color's components are labelled in the bounding box of its pixels.

    Args:
        image: (h, w, 3) uint8 RGB, row 0 at the top.
        thresholds: Segmentation thresholds.

    Returns:
        The blobs, by color (``BLOB_HUES`` order), then by label.
    """
    h, w = image.shape[:2]
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    mx = np.maximum(np.maximum(r, g), b)  # element-wise: ~30x faster than a reduction over the last axis
    chroma = mx - np.minimum(np.minimum(r, g), b)  # uint8: max >= min
    strong = (chroma >= np.float32(thresholds.min_saturation) * mx) & (mx >= thresholds.min_value * 255.0)
    vv, uu = np.nonzero(strong)
    blobs: list[ImageBlob] = []
    if not len(vv):
        return blobs
    hue, _, _ = rgb_to_hsv(image[vv, uu][None])
    hue = hue[0]
    for color, ref in BLOB_HUES.items():
        sel = np.abs((hue - ref + 180.0) % 360.0 - 180.0) <= thresholds.hue_tolerance
        if np.count_nonzero(sel) < thresholds.min_area:
            continue
        cv, cu = vv[sel], uu[sel]
        v0, u0 = int(cv.min()), int(cu.min())
        mask = np.zeros((int(cv.max()) - v0 + 1, int(cu.max()) - u0 + 1), dtype=bool)
        mask[cv - v0, cu - u0] = True
        labels, n = ndimage.label(mask, structure=_EIGHT)
        lab = labels[cv - v0, cu - u0]
        area = np.bincount(lab, minlength=n + 1)
        su = np.bincount(lab, cu, minlength=n + 1)
        sv = np.bincount(lab, cv, minlength=n + 1)
        suu = np.bincount(lab, cu * cu, minlength=n + 1)
        svv = np.bincount(lab, cv * cv, minlength=n + 1)
        for k, sl in enumerate(ndimage.find_objects(labels), start=1):
            if sl is None or area[k] < thresholds.min_area:
                continue
            b0, b1, a0, a1 = sl[0].start + v0, sl[0].stop + v0, sl[1].start + u0, sl[1].stop + u0
            mu, mv = su[k] / area[k], sv[k] / area[k]
            spread = (math.sqrt(max(suu[k] / area[k] - mu * mu, 0.0)), math.sqrt(max(svv[k] / area[k] - mv * mv, 0.0)))
            blobs.append(ImageBlob(color, int(area[k]), (mu + 0.5, mv + 0.5), (a0, b0, a1, b1),
                                   bool(a0 == 0 or a1 == w), bool(b0 == 0 or b1 == h), spread))
    return blobs
