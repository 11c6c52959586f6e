"""Which box face: the blob pattern (colors, sizes, arrangement along the face) seen on one laser segment.

Each face's pattern comes from ``models.specs.BOX_BLOBS``: px one big blue; nx two green; py a big and a
small blue; ny a red and a yellow. A blob's place on its face is its coordinate ``s`` along the face's
tangent (the outward normal turned +90°, which runs left to right for a viewer facing the face) from the
face's centre.

**Matching.** The camera gives each blob's bearing; where that ray meets the face's line (from the laser)
gives the blob's ``s`` along the segment, and its image height gives its radius. A hypothesis is a face
and the place ``delta`` of its centre along the segment, anchored by pairing one observed blob with one of
the face's blobs of the same color and size. The hypothesis holds when

1. every blob of the face whose centre would be in view is observed there (same color, within
   ``position_tolerance`` along the face, a radius within ``size_ratio`` of the model's),
2. every blob observed on the segment is one of the face's (a blob cut by the image border only needs its
   color and position to fit, within its radius), and
3. the laser's returns of the segment lie on the face (within ``extent_tolerance`` of its edges), and
   where the segment ends at an edge of the object (a corner, or a jump to something farther or nothing),
   the face's edge is there.

Blobs whose bearings meet the segment's line closer to the face's edges than the smallest blob's radius
(less the tolerance), or beyond them, belong to a neighbouring face whose laser line was perhaps not seen,
and are left to it.

A segment that ends at an edge of its object also anchors a hypothesis there (the face's edge at the
segment's), which holds where the image border cuts every blob (a cut blob's bearing, biased, anchors
nothing): conditions 1 to 3 still apply, so the face's blobs must still be seen where it puts them.

The face is identified when the hypotheses that hold all name one face at one place, or when one of them
matches strictly more blobs than any other; otherwise the view is ambiguous: the face is left unidentified
rather than guessed, unless the other faces in view settle it (``box_estimate``).
The match is *complete* when all the face's blobs are fully in view.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

from models.specs import BOX, BOX_BLOBS
from tasks.mujoco.validation import check_number

__all__ = ["FACES", "FACE_NORMAL_ANGLE", "FACE_HALF_WIDTH", "FACE_HALF_DEPTH", "FACE_PATTERNS", "FaceBlob",
           "FaceConfig", "FaceMatch", "SegmentBlob", "identify_face"]

FACES = ("px", "nx", "py", "ny")
#: Direction of each face's outward normal in the box frame [rad].
FACE_NORMAL_ANGLE = {"px": 0.0, "nx": math.pi, "py": math.pi / 2, "ny": -math.pi / 2}
#: Half of each face's width along its tangent [m].
FACE_HALF_WIDTH = {"px": BOX.size[1] / 2, "nx": BOX.size[1] / 2, "py": BOX.size[0] / 2, "ny": BOX.size[0] / 2}
#: Distance from each face to the box centre [m].
FACE_HALF_DEPTH = {"px": BOX.size[0] / 2, "nx": BOX.size[0] / 2, "py": BOX.size[1] / 2, "ny": BOX.size[1] / 2}


class FaceBlob(NamedTuple):
    """A blob of a face's pattern.

    Attributes:
        color: Color name.
        s: Coordinate along the face's tangent from its centre [m].
        z: Height of its centre above the box centre [m].
        radius: Radius [m].
    """

    color: str
    s: float
    z: float
    radius: float


def _patterns() -> dict[str, tuple[FaceBlob, ...]]:
    out = {}
    for face in FACES:
        a = FACE_NORMAL_ANGLE[face]
        tangent = (-math.sin(a), math.cos(a))
        out[face] = tuple(FaceBlob(b.color, b.center[0] * tangent[0] + b.center[1] * tangent[1], b.center[2],
                                   b.radius) for b in BOX_BLOBS if b.face == face)
    return out


#: Each face's blobs, from ``models.specs.BOX_BLOBS``.
FACE_PATTERNS: dict[str, tuple[FaceBlob, ...]] = _patterns()
_SMALLEST_RADIUS = min(b.radius for b in BOX_BLOBS)


class SegmentBlob(NamedTuple):
    """An image blob placed on a laser segment.

    Attributes:
        color: Color name.
        s: Where its bearing meets the segment's line, along the tangent from the segment's point [m].
        radius: Radius from its image size and range [m] (nan where the border leaves no full extent).
        cut: Whether the left or right image border cuts it (its bearing, so ``s``, may be biased).
        index: Its index in the list of image blobs.
    """

    color: str
    s: float
    radius: float
    cut: bool
    index: int


@dataclass(frozen=True)
class FaceConfig:
    """Matching tolerances (see the module docstring).

    Attributes:
        position_tolerance: Largest distance along the face between a blob and its model [m].
        size_ratio: Largest ratio between a blob's radius and its model's (either way) [-].
        extent_tolerance: How far the laser's returns may reach beyond the face's edges [m].
    """

    position_tolerance: float = 0.06
    size_ratio: float = 1.45
    extent_tolerance: float = 0.06

    def __post_init__(self) -> None:
        check_number("position_tolerance", self.position_tolerance, 0.0, low_open=True, unit=" [m]")
        check_number("size_ratio", self.size_ratio, 1.0, low_open=True)
        check_number("extent_tolerance", self.extent_tolerance, 0.0, unit=" [m]")


class FaceMatch(NamedTuple):
    """An identified face.

    Attributes:
        face: px, nx, py or ny.
        delta: Where the face's centre lies along the segment's tangent from the segment's point [m].
        matched: Indices (into the image blobs) of the blobs matched to the face's pattern.
        complete: Whether every blob of the face was fully in view.
    """

    face: str
    delta: float
    matched: tuple[int, ...]
    complete: bool


def _size_fits(radius: float, model: float, ratio: float) -> bool:
    return math.isnan(radius) or 1.0 / ratio <= radius / model <= ratio


def _check(face: str, delta: float, blobs: Sequence[SegmentBlob], extent: tuple[float, float],
           edges: tuple[bool, bool], in_view: Callable[[float, float, float], int],
           cfg: FaceConfig, anchored: bool = False) -> FaceMatch | None:
    """The match of ``face`` centred at ``delta``, or None where it does not hold; ``anchored``: ``delta``
    comes from the segment's edges (it then stands where no uncut blob refines it)."""
    half = FACE_HALF_WIDTH[face]
    tol = cfg.extent_tolerance
    lo, hi = delta - half, delta + half
    if extent[0] < lo - tol or extent[1] > hi + tol:
        return None
    if (edges[0] and abs(extent[0] - lo) > tol) or (edges[1] and abs(extent[1] - hi) > tol):
        return None
    # A blob of the face lies at least its radius inside the face's edges; blobs beyond that (up to the
    # tolerance) lie on a neighbouring face (its laser line perhaps not seen).
    inner = _SMALLEST_RADIUS - cfg.position_tolerance
    blobs = [b for b in blobs if lo + inner <= b.s <= hi - inner]
    used: set[int] = set()
    offsets = []
    complete = True
    for model in FACE_PATTERNS[face]:
        at = delta + model.s
        near = [b for b in blobs if b.color == model.color and b.index not in used
                and abs(b.s - at) <= (cfg.position_tolerance + (model.radius if b.cut else 0.0))
                and _size_fits(b.radius, model.radius, cfg.size_ratio)]
        visible = in_view(at, model.z, model.radius)
        complete = complete and visible == 2
        if not near:
            if visible:
                return None
            continue
        best = min(near, key=lambda b: abs(b.s - at))
        used.add(best.index)
        if not best.cut:
            offsets.append(best.s - model.s)
    if len(used) != len(blobs) or not used or (not offsets and not anchored):
        return None
    return FaceMatch(face, sum(offsets) / len(offsets) if offsets else delta, tuple(sorted(used)), complete)


def identify_face(blobs: Sequence[SegmentBlob], extent: tuple[float, float], edges: tuple[bool, bool],
                  in_view: Callable[[float, float, float], int],
                  config: FaceConfig = FaceConfig()) -> list[FaceMatch]:
    """The faces (and places) whose patterns fit the blobs on one laser segment: one for an identified face,
    none, or several for an ambiguous view (``box_estimate`` may settle it with the other segments).

    Args:
        blobs: The image blobs whose bearings meet the segment.
        extent: (s0, s1) the segment's returns along its tangent [m].
        edges: (at s0, at s1) whether the object ends there (``laser_lines.LineSegment.edges``): the face's
            edge must then lie there.
        in_view: ``in_view(s, z, radius)``: 2 where a disc of ``radius`` [m] centred at ``s`` along the
            segment and ``z`` above the box centre [m] would be fully in the image, 1 where its centre
            would be (it must then be observed, perhaps cut), 0 where it would be out of view.
        config: Tolerances.
    """
    matches: list[FaceMatch] = []

    def consider(match: FaceMatch | None) -> None:
        if match is not None and not any(m.face == match.face and abs(m.delta - match.delta)
                                         < config.position_tolerance for m in matches):
            matches.append(match)

    for face in FACES:
        for blob in blobs:
            if blob.cut:
                continue
            for model in FACE_PATTERNS[face]:
                if model.color != blob.color or not _size_fits(blob.radius, model.radius, config.size_ratio):
                    continue
                consider(_check(face, blob.s - model.s, blobs, extent, edges, in_view, config))
        # A segment that ends at an edge of its object places the face by that edge: this holds where the
        # image border cuts every blob (their bearings are then too biased to anchor the face).
        half = FACE_HALF_WIDTH[face]
        for delta in [extent[0] + half] * edges[0] + [extent[1] - half] * edges[1]:
            consider(_check(face, delta, blobs, extent, edges, in_view, config, anchored=True))
    # Where one hypothesis explains strictly more of the blobs than every other, it wins: the others would
    # leave one of the face's own blobs to a neighbouring face by coincidence.
    most = max((len(m.matched) for m in matches), default=0)
    best = [m for m in matches if len(m.matched) == most]
    return best if len(best) == 1 else matches
