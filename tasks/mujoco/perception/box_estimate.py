"""One robot's box estimate: blob bearings plus the laser's face lines give the box pose in the robot frame,
and the robot's dead-reckoned pose turns it into the world frame.

For each laser segment the blobs whose bearings meet its line (unless they meet another segment's returns)
are matched to the faces' patterns (``faces.identify_face``). A segment that several faces fit is settled
by the faces identified on the other segments (a face shows once, and the poses must agree), else by the
image blobs each fit explains (its own, and those of the neighbouring faces its pose confirms, below)
when one explains strictly the most, or left out.
Where a segment ends at an edge of its object, the line through that end perpendicular to it is also tried
(a box face turning away there whose returns the laser missed: out of range, or too oblique). Where no
face is identified and a segment ends open (nothing beyond, near the range's limit), a face turning away
at a corner not yet seen is tried: pairing an image blob with a pattern's blob places the corner along the
segment, and the face is checked on that line; it counts when all such fits name one face and it shows its
whole pattern of two blobs or more.
An identified face fixes the box: its yaw is the direction of the segment's normal (the face's outward
normal) minus the face's normal angle in the box frame, and its centre lies ``delta`` along the segment
and half the box's depth behind it. With two faces identified (a corner view) the two estimates are
averaged when they agree (within ``agreement_distance`` and ``agreement_yaw``); otherwise the face with
more laser returns wins, and the other is dropped from the observation's faces.

Once the pose is known, each other face that looks toward the camera is identified too when its whole
visible blob pattern appears in the image where the pose puts it (a face at a grazing angle, with too few
laser returns of its own to be matched on its line); it adds no weight to the pose.

A blob that the pose puts at so grazing an angle that its image is narrower than ``sliver_width`` (a pixel)
is below what the camera resolves: a neighbouring face is then confirmed by its other blobs, and a sliver
of it, where seen, may be shorter than the disc.

**From the image alone.** Where no laser segment gives a face (a face beyond the laser's range has no
returns), the image alone may place the box (``image_faces``: the pattern's blobs' positions and sizes
fitted under the camera's pinhole model, checked against every blob and against the laser, which must
read nothing where the box would be beyond its range); such a view has no laser support (``weight`` 1).
Where the faces found leave whole blobs unexplained (a neighbour's blobs farther from where a weak laser
pose puts them than the confirmation allows), the image-only box names their face if it agrees with the
laser's pose; the pose stays the laser's.

No face identified is an explicit "not seen" (``BoxObservation.seen`` False, with the reason): the box is
never guessed from laser returns alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from models.specs import BOX
from tasks.mujoco.perception.blobs import ImageBlob
from tasks.mujoco.perception.camera import CameraModel
from tasks.mujoco.perception.faces import (
    FACE_HALF_DEPTH,
    FACE_HALF_WIDTH,
    FACE_NORMAL_ANGLE,
    FACE_PATTERNS,
    FaceConfig,
    FaceMatch,
    SegmentBlob,
    identify_face,
)
from tasks.mujoco.perception.image_faces import ImageFaceConfig, identify_from_image, laser_agrees
from tasks.mujoco.perception.laser_lines import LaserModel, LineConfig, LineSegment, extract_segments
from tasks.mujoco.validation import check_number

__all__ = ["BoxObservation", "EstimateConfig", "FaceView", "estimate_box", "to_world", "wrap"]

#: Height of the box centre above the floor [m].
_BOX_CENTRE_HEIGHT = BOX.size[2] / 2
_NO_POINTS = np.zeros((0, 2))
_NO_BEAMS = np.zeros(0, dtype=int)


def wrap(angle: float) -> float:
    """``angle`` wrapped to [−π, π) [rad]."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class EstimateConfig:
    """Settings of the box estimate.

    Attributes:
        lines: Laser line extraction.
        faces: Face matching.
        bearing_margin: How far beyond a segment's returns a blob's bearing may meet it and be its alone [m].
        agreement_distance: Largest distance between two faces' centre estimates that are averaged [m].
        agreement_yaw: Largest difference between two faces' yaw estimates that are averaged [rad].
        open_corner_reach: Farthest a corner not seen may lie beyond a segment's open end [m].
        confirm_pixels: Largest image distance [px] between a neighbouring face's blob and where the pose
            puts it, for the face to be confirmed.
        confirm_fraction: The same as a fraction of the blob's image radius (the larger of the two counts).
        sliver_width: A blob whose image the pose puts narrower than this [px] need not be seen.
        image: The camera-only box (``image_faces``), tried where no laser segment gives a face, and where
            whole blobs are left unexplained by the faces found; its laser tolerances also settle a segment
            that several faces fit (``_resolve``). None: neither.
    """

    lines: LineConfig = LineConfig()
    faces: FaceConfig = FaceConfig()
    bearing_margin: float = 0.08
    agreement_distance: float = 0.15
    agreement_yaw: float = math.radians(10.0)
    open_corner_reach: float = 0.5
    confirm_pixels: float = 3.0
    confirm_fraction: float = 0.35
    sliver_width: float = 1.0
    image: ImageFaceConfig | None = ImageFaceConfig()

    def __post_init__(self) -> None:
        check_number("bearing_margin", self.bearing_margin, 0.0, unit=" [m]")
        check_number("agreement_distance", self.agreement_distance, 0.0, low_open=True, unit=" [m]")
        check_number("agreement_yaw", self.agreement_yaw, 0.0, math.pi, low_open=True, unit=" [rad]")
        check_number("open_corner_reach", self.open_corner_reach, 0.0, unit=" [m]")
        check_number("confirm_pixels", self.confirm_pixels, 0.0, unit=" [px]")
        check_number("confirm_fraction", self.confirm_fraction, 0.0)
        check_number("sliver_width", self.sliver_width, 0.0, unit=" [px]")


class FaceView(NamedTuple):
    """A face identified on one laser segment, and the box pose it gives.

    Attributes:
        match: The face match.
        segment: The laser segment.
        pose: (3,) box x [m], y [m], yaw [rad] in the robot frame.
    """

    match: FaceMatch
    segment: LineSegment
    pose: np.ndarray


class BoxObservation(NamedTuple):
    """What one robot makes of one camera image and one laser scan.

    Attributes:
        seen: Whether a face was identified.
        pose: (3,) box x [m], y [m], yaw [rad] in the robot frame; None when not seen.
        faces: The identified faces.
        blobs: The image blobs.
        segments: The laser segments.
        reason: Why the box is not seen ("" when seen).
    """

    seen: bool
    pose: np.ndarray | None
    faces: tuple[FaceView, ...]
    blobs: tuple[ImageBlob, ...]
    segments: tuple[LineSegment, ...]
    reason: str

    @property
    def weight(self) -> int:
        """Laser returns on the identified faces (a measure of the estimate's support); 1 for a box placed
        by the camera alone (no returns), 0 when not seen."""
        if not self.seen:
            return 0
        return max(1, int(sum(len(f.segment.points) for f in self.faces)))


def _in_view(camera: CameraModel, segment: LineSegment, floor_height: float):
    """``in_view(s, z, radius)`` for ``faces.identify_face``: 2 where a disc on the segment's line would be
    fully in the image, 1 where only its centre would be, 0 otherwise (in plain floats: it is called for
    each blob of each hypothesis)."""
    px, py = segment.point.tolist()
    tx, ty = segment.tangent.tolist()
    z0 = floor_height + _BOX_CENTRE_HEIGHT
    f, width, height = camera.focal, camera.width, camera.height

    def in_view(s: float, z: float, radius: float) -> int:
        u, v, depth, dist = camera.project_point(px + s * tx, py + s * ty, z0 + z)
        if depth <= 1e-6:
            return 0
        r = f * radius / dist + 1.0
        if r <= u <= width - r and r <= v <= height - r:
            return 2
        return int(2.0 <= u <= width - 2.0 and 2.0 <= v <= height - 2.0)
    return in_view


def _radius(blob: ImageBlob, dist3: float, cos_incidence: float, focal: float) -> float:
    """A blob's radius [m] from its image height, or from its width where the top or bottom border cuts it
    (a disc on a face seen at incidence θ is cos θ as wide as high); nan where both are cut."""
    if not blob.cut_rows:
        return 0.5 * blob.height * dist3 / focal
    if not blob.cut_sides and cos_incidence > 0.3:
        return 0.5 * blob.width * dist3 / focal / cos_incidence
    return math.nan


def _place_blobs(blobs, camera: CameraModel, segments, margin: float, n_claiming: int | None = None
                 ) -> list[list[SegmentBlob]]:
    """Per segment, the blobs whose bearings meet its line, placed along it; a blob whose bearing meets a
    segment's returns (within ``margin`` [m] of them; the nearest such of the first ``n_claiming``
    segments, those with returns, preferring one whose returns it meets within their span) is that
    segment's alone."""
    per_segment: list[list[SegmentBlob]] = [[] for _ in segments]
    if not blobs or not segments:
        return per_segment
    rays = [camera.ray(*b.centroid) for b in blobs]
    ox, oy = camera.position[:2].tolist()
    # Each line as plain floats (point, normal, tangent): one intersection per blob and segment.
    lines = [(*seg.point.tolist(), *seg.normal.tolist(), *seg.tangent.tolist()) for seg in segments]
    for i, (blob, ray) in enumerate(zip(blobs, rays)):
        horizontal = max(math.hypot(ray[0], ray[1]), 1e-12)
        dx, dy = ray[0] / horizontal, ray[1] / horizontal
        hits = []
        for px, py, nx, ny, tx, ty in lines:  # ``LineSegment.intersect``
            denom = dx * nx + dy * ny
            lam = ((px - ox) * nx + (py - oy) * ny) / denom if abs(denom) >= 1e-9 else 0.0
            hits.append((lam, (ox + lam * dx - px) * tx + (oy + lam * dy - py) * ty, abs(denom)) if lam > 0.0
                        else (math.inf, math.nan, abs(denom)))
        # A bearing that meets a segment's returns beats one that only meets it within the margin beyond them.
        claims = [(not seg.extent[0] <= s <= seg.extent[1], lam, k)
                  for k, ((lam, s, _), seg) in enumerate(zip(hits[:n_claiming], segments[:n_claiming]))
                  if seg.extent[0] - margin <= s <= seg.extent[1] + margin]
        owner = min(claims)[2] if claims else None
        for k, (lam, s, cos_incidence) in enumerate(hits):
            if not math.isfinite(lam) or (owner is not None and k != owner):
                continue
            radius = _radius(blob, lam / horizontal, cos_incidence, camera.focal)
            per_segment[k].append(SegmentBlob(blob.color, s, radius, blob.cut_sides, i))
    return per_segment


def _face_pose(match: FaceMatch, seg: LineSegment) -> np.ndarray:
    centre = seg.point + match.delta * seg.tangent - FACE_HALF_DEPTH[match.face] * seg.normal
    yaw = wrap(math.atan2(seg.normal[1], seg.normal[0]) - FACE_NORMAL_ANGLE[match.face])
    return np.array([centre[0], centre[1], yaw])


def _combine(views: list[FaceView], cfg: EstimateConfig) -> tuple[np.ndarray, list[FaceView]]:
    """The pose from the views that agree with the best supported one, and those views."""
    best = max(views, key=lambda v: len(v.segment.points))
    bx, by, byaw = best.pose.tolist()
    agree = [v for v in views if math.hypot(float(v.pose[0]) - bx, float(v.pose[1]) - by) <= cfg.agreement_distance
             and abs(wrap(float(v.pose[2]) - byaw)) <= cfg.agreement_yaw]
    # One view per face: a face seen on its returns and on a corner line counts once, by its returns.
    by_face: dict[str, FaceView] = {}
    for v in agree:
        if v.match.face not in by_face or len(v.segment.points) > len(by_face[v.match.face].segment.points):
            by_face[v.match.face] = v
    agree = list(by_face.values())
    w = [float(len(v.segment.points)) for v in agree]
    total = sum(w)
    x = sum(wi * float(v.pose[0]) for wi, v in zip(w, agree)) / total
    y = sum(wi * float(v.pose[1]) for wi, v in zip(w, agree)) / total
    ref = float(best.pose[2])
    yaw = ref + sum(wi * wrap(float(v.pose[2]) - ref) for wi, v in zip(w, agree)) / total
    return np.array([x, y, wrap(yaw)]), agree


def _resolve(open_: list, views: list[FaceView], blobs, camera: CameraModel, floor_height: float,
             cfg: EstimateConfig, laser: LaserModel, ranges: np.ndarray) -> list[FaceView]:
    """Segments that several faces fit, settled by the faces identified on other segments (a face shows
    once, and a neighbour's pose must agree), else by the laser (where some fits put the box where the
    scan agrees with it, ``image_faces.laser_agrees``, the others are dropped: e.g. a longer face that
    would go on where the laser reads nothing within its range), else by the blobs each fit explains: its
    own and those of the neighbouring faces its pose confirms (``_confirm_neighbours``); the fit that
    explains strictly the most wins."""
    out = []
    for seg, matches in open_:
        fits = [FaceView(m, seg, _face_pose(m, seg)) for m in matches]
        if views:
            fits = [f for f in fits if all(v.match.face != f.match.face for v in views) and all(
                np.hypot(*(v.pose[:2] - f.pose[:2])) <= cfg.agreement_distance
                and abs(wrap(v.pose[2] - f.pose[2])) <= cfg.agreement_yaw for v in views)]
        if len(fits) > 1 and cfg.image is not None:
            fits = [f for f in fits if laser_agrees(laser, ranges, f.pose, cfg.image)] or fits
        if len(fits) > 1:
            explained = [len(f.match.matched) + sum(len(n.match.matched) for n in
                                                    _confirm_neighbours(f.pose, [f], blobs, camera, floor_height, cfg))
                         for f in fits]
            best = max(explained)
            fits = [f for f, e in zip(fits, explained) if e == best]
        if len(fits) == 1:
            out.append(fits[0])
    return out


def _corner_line(seg: LineSegment, end: int, at: float) -> LineSegment:
    """The line of a box face turning away from ``seg`` at its end ``end`` (0: s0, 1: s1), perpendicular
    to it through the point ``at`` along its tangent [m]; its extent is the corner alone."""
    corner = seg.point + at * seg.tangent
    normal = (1.0 if end == 1 else -1.0) * seg.tangent
    edges = (True, False) if end == 1 else (False, True)
    return LineSegment(corner, normal, np.array([-normal[1], normal[0]]), (0.0, 0.0), corner[None, :],
                       seg.beams[:0], 0.0, edges)


def _corner_segments(segments: list[LineSegment], origin: np.ndarray) -> list[LineSegment]:
    """At each edge of a segment, the line of a box face turning away from it there (a face beyond the
    laser's range, or too oblique for its returns), when that face would look toward the laser."""
    out = []
    for seg in segments:
        for end in (0, 1):
            if seg.edges[end]:
                line = _corner_line(seg, end, seg.extent[end])
                if line.normal @ (origin - line.point) > 0.0:
                    out.append(line)
    return out


def _open_corner_views(seg: LineSegment, blobs, camera: CameraModel, floor_height: float,
                       cfg: EstimateConfig) -> list[FaceView]:
    """At the open ends of ``seg`` (the object may go on unseen), a face turning away at a corner not yet
    seen: each pairing of an image blob with a blob of a face's pattern places the corner along ``seg``
    (the blob's bearing meets the face's line there), and the face is checked on that line."""
    views = []
    if not blobs:
        return views
    rays = camera.rays(np.array([b.centroid for b in blobs]))
    origin = camera.position[:2]
    for end in (0, 1):
        if not seg.open_ends[end]:
            continue
        sign = 1.0 if end == 1 else -1.0
        tv = np.array([-seg.tangent[1], seg.tangent[0]]) * sign  # the turning face's tangent
        for face, pattern in FACE_PATTERNS.items():
            for j, blob in enumerate(blobs):
                if blob.cut_sides:
                    continue
                d = rays[j, :2] / max(np.linalg.norm(rays[j, :2]), 1e-12)
                for model in (m for m in pattern if m.color == blob.color):
                    sv = model.s + FACE_HALF_WIDTH[face] * sign  # from the corner, along tv
                    # origin + lam d = point + c t + sv tv: solve for (lam, c).
                    a = np.array([[d[0], -seg.tangent[0]], [d[1], -seg.tangent[1]]])
                    if abs(np.linalg.det(a)) < 1e-9:
                        continue
                    lam, c = np.linalg.solve(a, seg.point + sv * tv - origin)
                    beyond = (c - seg.extent[1]) if end == 1 else (seg.extent[0] - c)
                    if lam <= 0.0 or not 0.0 <= beyond <= cfg.open_corner_reach:
                        continue
                    line = _corner_line(seg, end, float(c))
                    if line.normal @ (origin - line.point) <= 0.0:
                        continue
                    placed = _place_blobs(blobs, camera, [line], 0.0)[0]
                    for m in identify_face(placed, line.extent, line.edges, _in_view(camera, line, floor_height),
                                           cfg.faces):
                        # The corner is a guess: only a whole pattern of two blobs or more counts.
                        if m.face == face and m.complete and len(m.matched) >= 2:
                            views.append(FaceView(m, seg, _face_pose(m, line)))
    return views


def estimate_box(blobs: list[ImageBlob], ranges: np.ndarray, camera: CameraModel, laser: LaserModel,
                 floor_height: float, config: EstimateConfig = EstimateConfig()) -> BoxObservation:
    """The box pose in the robot frame from one image's blobs and one laser scan.

    Args:
        blobs: The image's blobs (``blobs.detect_blobs``).
        ranges: (n_beams,) laser ranges [m].
        camera: The camera's pinhole model in the robot frame.
        laser: The laser's geometry in the robot frame.
        floor_height: Height of the floor in the robot frame [m].
        config: Settings.
    """
    points, beams = laser.points(ranges)
    segments = extract_segments(points, beams, laser.origin, config.lines, len(laser.directions), laser.max_range)
    if not blobs:
        return BoxObservation(False, None, (), tuple(blobs), tuple(segments), "no blob in the image")
    lines = segments + _corner_segments(segments, laser.origin)
    placed = _place_blobs(blobs, camera, lines, config.bearing_margin, len(segments))
    views, open_ = [], []
    for seg, seg_blobs in zip(lines, placed):
        if not seg_blobs:
            continue
        matches = identify_face(seg_blobs, seg.extent, seg.edges, _in_view(camera, seg, floor_height),
                                config.faces)
        if len(matches) == 1:
            views.append(FaceView(matches[0], seg, _face_pose(matches[0], seg)))
        elif matches:
            open_.append((seg, matches))
    views += _resolve(open_, views, blobs, camera, floor_height, config, laser, ranges)
    if not views:
        corner_views = [v for seg in segments for v in _open_corner_views(seg, blobs, camera, floor_height, config)]
        distinct = {(v.match.face, round(v.pose[0], 1), round(v.pose[1], 1)) for v in corner_views}
        if corner_views and len({k[0] for k in distinct}) == 1:
            views = corner_views[:1]
    if not views and config.image is not None:
        found = identify_from_image(blobs, ranges, camera, laser, floor_height, config.image)
        if found is not None:
            agree = [FaceView(FaceMatch(face, 0.0, matched, True), _face_line(found.pose, face), found.pose)
                     for face, matched in found.faces]
            agree += _confirm_neighbours(found.pose, agree, blobs, camera, floor_height, config)
            return BoxObservation(True, found.pose, tuple(agree), tuple(blobs), tuple(segments), "")
    if not views:
        reason = ("no blob on a laser segment" if not any(placed) else "no face pattern fits the blobs")
        return BoxObservation(False, None, (), tuple(blobs), tuple(segments), reason)
    pose, agree = _combine(views, config)
    agree += _confirm_neighbours(pose, agree, blobs, camera, floor_height, config)
    agree += _image_neighbours(pose, agree, blobs, ranges, camera, laser, floor_height, config)
    return BoxObservation(True, pose, tuple(agree), tuple(blobs), tuple(segments), "")


def _image_neighbours(pose: np.ndarray, views: list[FaceView], blobs, ranges, camera: CameraModel, laser: LaserModel,
                      floor_height: float, cfg: EstimateConfig) -> list[FaceView]:
    """Where whole image blobs are left unexplained by the faces found, the faces of the box that the image
    alone places (``image_faces``) if it puts the box where the laser lines do (within the agreement
    gates): the laser's pose may be too far off for ``_confirm_neighbours`` (a face line of a few returns
    near the range's limit). The pose stays the laser's."""
    used = {i for v in views for i in v.match.matched}
    if cfg.image is None or all(i in used or b.touches_border for i, b in enumerate(blobs)):
        return []
    found = identify_from_image(blobs, ranges, camera, laser, floor_height, cfg.image)
    if found is None or np.hypot(*(found.pose[:2] - pose[:2])) > cfg.agreement_distance \
            or abs(wrap(float(found.pose[2] - pose[2]))) > cfg.agreement_yaw:
        return []
    known = {v.match.face for v in views}
    return [FaceView(FaceMatch(face, 0.0, matched, True), _face_line(pose, face), pose.copy())
            for face, matched in found.faces if face not in known]


def _face_line(pose: np.ndarray, face: str) -> LineSegment:
    """The line of ``face`` of a box at ``pose`` (robot frame), centred on the face, with no returns."""
    a = float(pose[2]) + FACE_NORMAL_ANGLE[face]
    c, s = math.cos(a), math.sin(a)
    depth, half = FACE_HALF_DEPTH[face], FACE_HALF_WIDTH[face]
    return LineSegment(np.array([float(pose[0]) + depth * c, float(pose[1]) + depth * s]), np.array([c, s]),
                       np.array([-s, c]), (-half, half), _NO_POINTS, _NO_BEAMS, 0.0)


def _confirm_neighbours(pose: np.ndarray, views: list[FaceView], blobs, camera: CameraModel, floor_height: float,
                        cfg: EstimateConfig) -> list[FaceView]:
    """The other faces in view whose whole visible pattern appears where the box pose puts it: each of the
    face's blobs whose centre projects into the image is matched by an image blob of its color (not one of
    the identified faces' blobs) within ``confirm_pixels`` (or ``confirm_fraction`` of its image radius, the
    larger; a blob cut by the border may lie up to its radius farther) and of its image size within the
    face matching's ``size_ratio``. A blob that the pose puts at so grazing an angle that its image is
    narrower than ``sliver_width`` is below what the camera resolves: it need not be seen, and where it is,
    only a few rows of it may be (its height may fall short of the predicted one). These faces are
    identified by their pattern; the pose stays the one the laser lines gave (a face seen at a grazing
    angle has too few returns of its own)."""
    known = {v.match.face for v in views}
    used = {i for v in views for i in v.match.matched}
    out = []
    ratio = cfg.faces.size_ratio
    for face in FACE_PATTERNS:
        if face in known:
            continue
        line = _face_line(pose, face)
        if line.normal @ (camera.position[:2] - line.point) <= 0.0:
            continue  # it faces away from the camera
        in_view = _in_view(camera, line, floor_height)
        matched, complete = [], True
        for model in FACE_PATTERNS[face]:
            visible = in_view(model.s, model.z, model.radius)
            complete = complete and visible == 2
            if not visible:
                continue
            x, y = (line.point + model.s * line.tangent).tolist()
            u, v, _, dist = camera.project_point(x, y, floor_height + _BOX_CENTRE_HEIGHT + model.z)
            r_px = camera.focal * model.radius / dist
            to_cam = camera.position[:2] - (x, y)
            thin = 2.0 * r_px * float(line.normal @ to_cam) / math.hypot(*to_cam) < cfg.sliver_width
            tol = max(cfg.confirm_pixels, cfg.confirm_fraction * r_px)
            near = [(math.hypot(b.centroid[0] - u, b.centroid[1] - v), i) for i, b in enumerate(blobs)
                    if b.color == model.color and i not in used and i not in matched
                    and (b.cut_rows or (0.0 if thin else 1.0 / ratio) <= 0.5 * b.height / r_px <= ratio)]
            near = [(d, i) for d, i in near if d <= tol + (r_px if blobs[i].touches_border else 0.0)]
            if near:
                matched.append(min(near)[1])
            elif not thin:
                matched = []
                break
        if matched:
            out.append(FaceView(FaceMatch(face, 0.0, tuple(sorted(matched)), complete), line, pose.copy()))
    return out


def to_world(pose_in_robot: np.ndarray, robot_pose: np.ndarray) -> np.ndarray:
    """A pose (x [m], y [m], yaw [rad]) in the frame of a robot at ``robot_pose`` (x, y, θ) in the world."""
    x, y, th = (float(v) for v in robot_pose)
    c, s = math.cos(th), math.sin(th)
    px, py, pyaw = (float(v) for v in pose_in_robot)
    return np.array([x + c * px - s * py, y + s * px + c * py, wrap(th + pyaw)])
