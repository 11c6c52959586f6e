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

**Colors.** The hue of a pixel depends only on its channel differences r − g and g − b, so each pixel's blob
color is read from a table over those (``_class_table``, built once per tolerance, indexed linearly in
r, g, b) rather than computed; the hue is evaluated there in float64 (``rgb_to_hsv`` works in float32,
which can differ only for a hue within 1e-4° of a window's edge; the same blobs on the 300 detector views).

**Components.** ``scipy.ndimage.label`` (8-connectivity) labels the pixels of all blob colors at once, in
their bounding box; a component that holds two colors (two blobs touching) is labelled again one color at
a time. Each component's statistics come from its row and column pixel counts within its bounding box
(``scipy.ndimage.find_objects``), in integers. Components below ``min_area`` pixels are dropped (aliased
slivers).
"""

from __future__ import annotations

import colorsys
import functools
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


@functools.lru_cache(maxsize=8)
def _chroma_table(min_saturation: float, min_value: float) -> np.ndarray:
    """(256,) uint8: for each maximum channel value, the least chroma of a saturated pixel, i.e. the least
    chroma c with c ≥ ``min_saturation`` × max (in float32), or 255 (never reached below a maximum of
    255) where the maximum is below ``min_value`` × 255. A table instead of the float32 product of the
    whole image: the same pixels, with one lookup and one comparison."""
    mx = np.arange(256)
    chroma = np.arange(256, dtype=np.float32)
    ok = chroma[None, :] >= np.float32(min_saturation) * mx[:, None].astype(np.float32)
    least = np.where(ok.any(axis=1), ok.argmax(axis=1), 255)
    return np.where(mx >= min_value * 255.0, least, 255).astype(np.uint8)


#: Weights of (r, g, b) in a pixel's index into ``_class_table``: 511 (r − g) + (g − b) + 255 · 512.
_INDEX_WEIGHTS = np.array([511, -510, -1], dtype=np.int32)
_INDEX_OFFSET = 255 * 512


@functools.lru_cache(maxsize=8)
def _class_table(tolerance: float) -> np.ndarray:
    """The blob color (index into ``BLOB_HUES`` + 1; 0: none) of every hue, tabulated by the two channel
    differences that fix it, d1 = r − g and d2 = g − b (each −255..255), at index
    ``(d1 + 255) * 511 + d2 + 255``: linear in (r, g, b) (``_INDEX_WEIGHTS``). The hue is ``rgb_to_hsv``'s
    (the first maximum channel names the sector) in float64. The colors' hue windows do not overlap (their
    hues are at least 53° apart, the tolerance at most 26°)."""
    d1, d2 = np.meshgrid(np.arange(-255, 256), np.arange(-255, 256), indexing="ij")
    d3 = -d1 - d2  # b - r
    chroma = np.maximum(np.maximum(np.abs(d1), np.abs(d2)), np.abs(d3))  # max - min
    c = np.maximum(chroma, 1e-12)
    r_max = (d1 >= 0) & (d3 <= 0)  # r >= g and r >= b
    g_max = ~r_max & (d2 >= 0) & (d1 <= 0)  # g >= b and g >= r
    hue = 60.0 * np.where(r_max, (d2 / c) % 6.0, np.where(g_max, d3 / c + 2.0, d1 / c + 4.0))
    table = np.zeros(hue.shape, dtype=np.int8)
    for k, ref in enumerate(BLOB_HUES.values(), start=1):
        table[np.abs((hue - ref + 180.0) % 360.0 - 180.0) <= tolerance] = k
    return table.ravel()


def _classify(pixels: np.ndarray, tolerance: float) -> np.ndarray:
    """The blob color (``_class_table``) of RGB pixels (n, 3) uint8."""
    return _class_table(float(tolerance)).take(pixels.astype(np.int32) @ _INDEX_WEIGHTS + _INDEX_OFFSET)


def _blob(own: np.ndarray, color: int, top: int, left: int, h: int, w: int) -> tuple[int, int, ImageBlob]:
    """(color index, raster index of the first pixel, the blob) of the component ``own`` (its pixels, a
    boolean array over its bounding box, whose top-left pixel is (``left``, ``top``)) of an h x w image; the
    statistics come from its row and column counts, in integers."""
    rows, cols = own.sum(axis=1), own.sum(axis=0)
    vs, us = np.arange(top, top + len(rows)), np.arange(left, left + len(cols))
    area = int(rows.sum())
    su, sv, suu, svv = int(cols @ us), int(rows @ vs), int(cols @ (us * us)), int(rows @ (vs * vs))
    mu, mv = su / area, sv / area
    spread = (math.sqrt(max(suu / area - mu * mu, 0.0)), math.sqrt(max(svv / area - mv * mv, 0.0)))
    first = int(np.argmax(own))  # row-major: the first pixel in raster order
    bottom, right = top + len(rows), left + len(cols)
    return color, (top + first // len(cols)) * w + left + first % len(cols), ImageBlob(
        list(BLOB_HUES)[color - 1], area, (mu + 0.5, mv + 0.5), (left, top, right, bottom),
        left == 0 or right == w, top == 0 or bottom == h, spread)


def detect_blobs(image: np.ndarray, thresholds: BlobThresholds = BlobThresholds()) -> list[ImageBlob]:
    """The blobs of every blob color in an RGB image.

    Saturation and value are thresholded on the whole image (``_chroma_table``); the saturated pixels alone
    are classified by color (``_class_table``), and the components of all colors are labelled at once in the
    bounding box of those pixels (a component that holds two colors, where two blobs touch, is split by
    color). Each component's statistics come from its row and column counts.

    Args:
        image: (h, w, 3) uint8 RGB, row 0 at the top.
        thresholds: Segmentation thresholds.

    Returns:
        The blobs, by color (``BLOB_HUES`` order), then by label (raster order of their first pixel).
    """
    h, w = image.shape[:2]
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    mx = np.maximum(np.maximum(r, g), b)  # element-wise: ~30x faster than a reduction over the last axis
    chroma = mx - np.minimum(np.minimum(r, g), b)  # uint8: max >= min
    strong = chroma >= _chroma_table(thresholds.min_saturation, thresholds.min_value).take(mx)
    flat = np.flatnonzero(strong)
    if len(flat) < thresholds.min_area:
        return []
    cls = _classify(np.take(image.reshape(-1, 3), flat, axis=0), thresholds.hue_tolerance)
    keep = np.flatnonzero(cls)
    flat, cls = flat[keep], cls[keep]
    if len(flat) < thresholds.min_area:
        return []
    colors = np.zeros(h * w, dtype=np.int8)
    colors[flat] = cls
    colors = colors.reshape(h, w)
    v0, v1 = int(flat[0]) // w, int(flat[-1]) // w + 1  # flat is in raster order
    used = np.flatnonzero(colors[v0:v1].any(axis=0))
    u0, u1 = int(used[0]), int(used[-1]) + 1
    box = colors[v0:v1, u0:u1]  # the colored pixels' bounding box
    labels, n = ndimage.label(box, structure=_EIGHT)
    area = np.bincount(labels.ravel(), minlength=n + 1)
    found: list[tuple[int, int, ImageBlob]] = []
    for k, sl in enumerate(ndimage.find_objects(labels), start=1):
        if sl is None or area[k] < thresholds.min_area:
            continue
        own = labels[sl] == k
        inside = box[sl]
        shades = inside[own]
        if shades.min() == shades.max():
            found.append(_blob(own, int(shades[0]), sl[0].start + v0, sl[1].start + u0, h, w))
            continue
        # Two colors touch: label this component's pixels again, one color at a time.
        for color in np.unique(shades):
            parts, _ = ndimage.label(own & (inside == color), structure=_EIGHT)
            for j, part in enumerate(ndimage.find_objects(parts), start=1):
                piece = parts[part] == j
                if np.count_nonzero(piece) >= thresholds.min_area:
                    found.append(_blob(piece, int(color), sl[0].start + part[0].start + v0,
                                       sl[1].start + part[1].start + u0, h, w))
    found.sort(key=lambda f: (f[0], f[1]))
    return [f[2] for f in found]
