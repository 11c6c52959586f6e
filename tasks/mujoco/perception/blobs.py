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
a time. The statistics of every component come from ``numpy.bincount`` over its pixels. Components below
``min_area`` pixels are dropped (aliased slivers).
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


def _label_sums(lab: np.ndarray, n: int, x: np.ndarray, y: np.ndarray, x_bound: int, y_bound: int
                ) -> tuple[np.ndarray, np.ndarray]:
    """The sums of the integers ``x`` and ``y`` (each ≥ 0, their totals below ``x_bound`` and ``y_bound``)
    over each label 0..n, in one ``bincount`` where they pack exactly into float64 (x + K y with K a power
    of two above ``x_bound``, the packed total below 2**53), else in two."""
    k = 1 << int(x_bound).bit_length()
    if (y_bound + 1) * k < 2 ** 53:
        packed = np.bincount(lab, x + y * float(k), minlength=n + 1)
        sy = np.floor(packed / k)
        return packed - sy * k, sy
    return np.bincount(lab, x, minlength=n + 1), np.bincount(lab, y, minlength=n + 1)


def detect_blobs(image: np.ndarray, thresholds: BlobThresholds = BlobThresholds()) -> list[ImageBlob]:
    """The blobs of every blob color in an RGB image.

    Saturation and value are thresholded on the whole image (``_chroma_table``); the saturated pixels alone
    are classified by color (``_class_table``), and the components of all colors are labelled at once in the
    bounding box of those pixels (a component that holds two colors, where two blobs touch, is split by color).
    Statistics come from ``numpy.bincount`` over the labelled pixels.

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
    vv, uu = np.divmod(flat, w)
    v0, v1 = int(vv[0]), int(vv[-1])  # flat is in raster order
    u0, u1 = int(uu.min()), int(uu.max())
    full = np.zeros(h * w, dtype=bool)
    full[flat] = True
    mask = full.reshape(h, w)[v0:v1 + 1, u0:u1 + 1]  # the colored pixels' bounding box
    cu, cv = uu - u0, vv - v0
    at = cv * mask.shape[1] + cu  # each pixel's index in the box
    labels, n = ndimage.label(mask, structure=_EIGHT)
    lab = np.take(labels.ravel(), at)
    ncls = len(BLOB_HUES) + 1
    counts = np.bincount(lab * ncls + cls, minlength=(n + 1) * ncls).reshape(n + 1, ncls)  # pixels per color
    mixed = np.flatnonzero(np.count_nonzero(counts, axis=1) > 1)
    if len(mixed):  # two colors touch: label their pixels again, one color at a time
        sel = np.isin(lab, mixed)
        for k in np.unique(cls[sel]):
            part = sel & (cls == k)
            sub = np.zeros(mask.shape, dtype=bool)
            sub.ravel()[at[part]] = True
            sub_labels, m = ndimage.label(sub, structure=_EIGHT)
            lab[part] = np.take(sub_labels.ravel(), at[part]) + n
            labels[sub] = sub_labels[sub] + n
            n += m
        counts = np.bincount(lab * ncls + cls, minlength=(n + 1) * ncls).reshape(n + 1, ncls)
    area = counts.sum(axis=1)
    colors = np.argmax(counts, axis=1)
    # ndimage.label numbers components in raster order of their first pixels; relabelled ones come last.
    order = np.arange(n + 1)
    if len(mixed):
        order = np.full(n + 1, len(flat))
        np.minimum.at(order, lab, np.arange(len(flat)))
    su, sv = _label_sums(lab, n, cu, cv, len(flat) * mask.shape[1], len(flat) * mask.shape[0])
    suu, svv = _label_sums(lab, n, cu * cu, cv * cv, len(flat) * mask.shape[1] ** 2, len(flat) * mask.shape[0] ** 2)
    names = list(BLOB_HUES)
    found = []
    for k, sl in enumerate(ndimage.find_objects(labels), start=1):
        if sl is None or area[k] < thresholds.min_area:
            continue
        b0, b1, a0, a1 = sl[0].start + v0, sl[0].stop + v0, sl[1].start + u0, sl[1].stop + u0
        mu, mv = su[k] / area[k], sv[k] / area[k]
        spread = (math.sqrt(max(suu[k] / area[k] - mu * mu, 0.0)), math.sqrt(max(svv[k] / area[k] - mv * mv, 0.0)))
        color = int(colors[k])
        found.append((color, int(order[k]), ImageBlob(names[color - 1], int(area[k]), (mu + u0 + 0.5, mv + v0 + 0.5),
                                                      (a0, b0, a1, b1), bool(a0 == 0 or a1 == w),
                                                      bool(b0 == 0 or b1 == h), spread)))
    found.sort(key=lambda f: (f[0], f[1]))
    return [f[2] for f in found]
