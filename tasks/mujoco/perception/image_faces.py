"""The box placed, and its faces identified, from the camera image alone, where the laser has no returns
of it (a face beyond the laser's range).

**Pose from the blobs.** The box stands on the floor, so its pose in the robot frame has three unknowns
(x, y, yaw). Each whole blob of a face's pattern gives four image measurements: its centroid (u, v) and
the semi-axes of its ellipse along v and u (twice its pixels' standard deviations, ``ImageBlob.spread``).
The pose is the (damped) Gauss–Newton least-squares fit of the pinhole projections of the pattern's blob
centres and rims to those measurements: a disc of radius R at distance d is 2 f R / d pixels high (the range), its
centroid gives its bearing, and its width (cos of the incidence as wide as high), the blobs' spacing and
their relative sizes give the yaw. A single blob (the px face) fixes the yaw's size but not its sign: both
signs are fitted.

**Hypotheses.** For each face, each assignment of whole image blobs of the pattern's colours to the
pattern's blobs, in the pattern's left-to-right order (a viewer facing a face sees its tangent run left
to right), with at least one blob assigned (every blob, for a face whose colors no other face has). A
pattern blob left unassigned must lie out of view at the
fitted pose, or be cut by the border there (such a *partial* hypothesis names no face: it makes a view
ambiguous where it puts the box elsewhere, e.g. the py face's big blue blob, its small one beyond the
image border, against the px face's single blue blob; or it adds its blobs where it puts the box at the
same pose, e.g. one blob of a neighbouring face whose other blob is out of view).

**Checks.** A fitted hypothesis holds when

1. the fit's RMS residual is at most ``max_residual`` [px] and its blobs are within ``size_ratio`` of
   the sizes the pose predicts;
2. every image blob is explained: it is one of the hypothesis' blobs, or a blob of a face of the box at
   that pose lies there (its colour, within ``confirm_pixels`` or ``confirm_fraction`` of its image
   radius; one that the image border cuts up to its radius farther);
3. every blob of the box at that pose that would be whole in the image, on a face seen at an incidence
   below ``max_incidence``, is observed;
4. the laser agrees: every beam that would hit the box within the laser's range (less
   ``range_margin``) reads the box's range there within ``range_tolerance``, and every beam that would
   hit it beyond the range (plus ``range_margin``) reads nothing.

**Decision.** The box is placed when the hypotheses that hold all put it at one pose (within
``agreement_distance`` and ``agreement_yaw`` of each other) and one of them shows a face's whole pattern
in view. The pose is then refitted to every blob they explain, the checks are repeated at it, and the
faces whose whole patterns are matched are named. Otherwise the view stays unidentified: no guess.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from models.specs import BOX
from tasks.mujoco.perception.blobs import ImageBlob
from tasks.mujoco.perception.camera import CameraModel
from tasks.mujoco.perception.faces import FACE_HALF_DEPTH, FACE_NORMAL_ANGLE, FACE_PATTERNS, FaceBlob
from tasks.mujoco.perception.laser_lines import LaserModel
from tasks.mujoco.validation import check_integer, check_number

__all__ = ["ImageBox", "ImageFaceConfig", "box_ranges", "identify_from_image", "laser_agrees"]

#: Height of the box centre above the floor [m].
_BOX_CENTRE_HEIGHT = BOX.size[2] / 2
#: The faces that share a blob color with another face (px and py: blue).
_SHARED_COLOR_FACES = frozenset(f for f, pattern in FACE_PATTERNS.items() for g, other in FACE_PATTERNS.items()
                                if g != f and {m.color for m in pattern} & {m.color for m in other})
_HALF = (BOX.size[0] / 2, BOX.size[1] / 2)


@dataclass(frozen=True)
class ImageFaceConfig:
    """Settings of the camera-only face (see the module docstring).

    Attributes:
        max_residual: Largest RMS residual of a fit [px].
        size_ratio: Largest ratio between a blob's measured and predicted semi-axes (either way) [-].
        confirm_pixels: Largest image distance between an image blob and a predicted blob that explains it [px].
        confirm_fraction: The same as a fraction of the predicted blob's image radius (the larger counts) [-].
        max_incidence: Faces seen more obliquely than this need not show their blobs [rad].
        range_tolerance: Largest difference between a beam's reading and the box's predicted range [m].
        range_margin: Beams that would hit the box this near the laser's range may read either [m].
        agreement_distance: Largest distance between the box centres of hypotheses that agree [m].
        agreement_yaw: Largest yaw difference of hypotheses that agree [rad].
        iterations: Gauss–Newton iterations of a fit.
        max_distance: Farthest a blob may lie, by its size, for a hypothesis to be fitted [m].
        spacing_ratio: Largest ratio (either way) between the distance of two blobs placed by their sizes
            and bearings and their distance on the face, for a hypothesis to be fitted [-].
    """

    max_residual: float = 1.0
    size_ratio: float = 1.25
    confirm_pixels: float = 3.0
    confirm_fraction: float = 0.35
    max_incidence: float = math.radians(70.0)
    range_tolerance: float = 0.15
    range_margin: float = 0.15
    agreement_distance: float = 0.1
    agreement_yaw: float = math.radians(8.0)
    iterations: int = 10
    max_distance: float = 4.0
    spacing_ratio: float = 1.6

    def __post_init__(self) -> None:
        check_number("max_residual", self.max_residual, 0.0, low_open=True, unit=" [px]")
        check_number("size_ratio", self.size_ratio, 1.0, low_open=True)
        check_number("confirm_pixels", self.confirm_pixels, 0.0, unit=" [px]")
        check_number("confirm_fraction", self.confirm_fraction, 0.0)
        check_number("max_incidence", self.max_incidence, 0.0, math.pi / 2, low_open=True, unit=" [rad]")
        for name in ("range_tolerance", "range_margin", "agreement_distance"):
            check_number(name, getattr(self, name), 0.0, low_open=True, unit=" [m]")
        check_number("agreement_yaw", self.agreement_yaw, 0.0, math.pi, low_open=True, unit=" [rad]")
        check_integer("iterations", self.iterations, 1)
        check_number("max_distance", self.max_distance, 0.0, low_open=True, unit=" [m]")
        check_number("spacing_ratio", self.spacing_ratio, 1.0, low_open=True)


class ImageBox(NamedTuple):
    """The box placed from the image alone.

    Attributes:
        pose: (3,) box x [m], y [m], yaw [rad] in the robot frame.
        faces: (face, indices into the image blobs of its blobs) of each face whose whole pattern is in view.
        residual: RMS residual of the fit of all the blobs [px].
    """

    pose: np.ndarray
    faces: tuple[tuple[str, tuple[int, ...]], ...]
    residual: float


class _Projected(NamedTuple):
    """The box's blobs at a pose, as the camera would see them (arrays over the blobs of the faces that look
    toward the camera)."""

    face: list[str]
    model: list[FaceBlob]
    uv: np.ndarray  # (k, 2) centre [px]
    axes: np.ndarray  # (k, 2) semi-axes along u, v [px]
    whole: np.ndarray  # (k,) the whole disc inside the image
    centre_in: np.ndarray  # (k,) the centre inside the image
    overlaps: np.ndarray  # (k,) some of the disc inside the image
    incidence: np.ndarray  # (k,) the face's incidence [rad]


def _face_frame(pose: np.ndarray, face: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The face's outward normal (2,), tangent (2,) and centre (2,) of a box at ``pose`` (robot frame)."""
    a = float(pose[2]) + FACE_NORMAL_ANGLE[face]
    n = np.array([math.cos(a), math.sin(a)])
    t = np.array([-n[1], n[0]])
    return n, t, np.asarray(pose[:2], dtype=float) + FACE_HALF_DEPTH[face] * n


def _project_blobs(camera: CameraModel, pose: np.ndarray, pairs, floor_height: float
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centres (k, 2) [px], semi-axes along u and v (k, 2) [px] and whether in front (k,) of the blobs
    ``pairs`` ((face, ``FaceBlob``) each) of a box at ``pose``: ``CameraModel.project`` of each blob's centre
    and four rim points, in plain floats (a fit projects a few blobs some fifty times)."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = camera.rotation.tolist()
    cx, cy, cz = camera.position.tolist()
    f, half_w, half_h = camera.focal, camera.width / 2, camera.height / 2
    x0, y0, yaw = (float(v) for v in pose[:3])
    dz0 = floor_height + _BOX_CENTRE_HEIGHT - cz
    uv, axes, ahead = [], [], []
    for face, m in pairs:
        a = yaw + FACE_NORMAL_ANGLE[face]
        nx, ny = math.cos(a), math.sin(a)
        tx, ty = -ny, nx
        depth_face = FACE_HALF_DEPTH[face]
        px, py, pz = x0 + depth_face * nx + m.s * tx - cx, y0 + depth_face * ny + m.s * ty - cy, dz0 + m.z
        rim = m.radius
        out = []
        in_front = True
        for dx, dy, dz in ((px, py, pz), (px - rim * tx, py - rim * ty, pz), (px + rim * tx, py + rim * ty, pz),
                           (px, py, pz + rim), (px, py, pz - rim)):
            depth = -(dx * r02 + dy * r12 + dz * r22)
            if depth <= 1e-6:
                in_front, depth = False, 1.0
            out.append((half_w + f * (dx * r00 + dy * r10 + dz * r20) / depth,
                        half_h - f * (dx * r01 + dy * r11 + dz * r21) / depth))
        uv.append(out[0])
        axes.append((abs(out[2][0] - out[1][0]) / 2, abs(out[4][1] - out[3][1]) / 2))
        ahead.append(in_front)
    return np.array(uv).reshape(-1, 2), np.array(axes).reshape(-1, 2), np.array(ahead, dtype=bool)


def _project_box(camera: CameraModel, pose: np.ndarray, floor_height: float) -> _Projected:
    """Every blob of the faces of a box at ``pose`` that look toward the camera."""
    names, models, uvs, axes, whole, centre_in, overlaps, incidence = [], [], [], [], [], [], [], []
    for face, pattern in FACE_PATTERNS.items():
        n, _, c = _face_frame(pose, face)
        to_cam = camera.position[:2] - c
        cos_inc = float(n @ to_cam) / max(float(np.linalg.norm(to_cam)), 1e-12)
        if cos_inc <= 0.0:
            continue
        uv, ax, ahead = _project_blobs(camera, pose, [(face, m) for m in pattern], floor_height)
        for k, m in enumerate(pattern):
            names.append(face)
            models.append(m)
            uvs.append(uv[k])
            axes.append(ax[k])
            r = ax[k] + 1.0
            whole.append(bool(ahead[k] and r[0] <= uv[k, 0] <= camera.width - r[0]
                              and r[1] <= uv[k, 1] <= camera.height - r[1]))
            centre_in.append(bool(ahead[k] and 0.0 <= uv[k, 0] <= camera.width and 0.0 <= uv[k, 1] <= camera.height))
            overlaps.append(bool(ahead[k] and -ax[k, 0] <= uv[k, 0] <= camera.width + ax[k, 0]
                                 and -ax[k, 1] <= uv[k, 1] <= camera.height + ax[k, 1]))
            incidence.append(math.acos(min(1.0, cos_inc)))
    return _Projected(names, models, np.array(uvs).reshape(-1, 2), np.array(axes).reshape(-1, 2),
                      np.array(whole, dtype=bool), np.array(centre_in, dtype=bool), np.array(overlaps, dtype=bool),
                      np.array(incidence))


def _measurements(blobs, indices) -> np.ndarray:
    """(k, 4): u, v [px], semi-axes along u and v [px] of the image blobs ``indices``."""
    return np.array([[*blobs[i].centroid, 2.0 * blobs[i].spread[0], 2.0 * blobs[i].spread[1]] for i in indices])


def _residual(camera, pose, pairs, meas, floor_height) -> np.ndarray:
    uv, axes, ahead = _project_blobs(camera, pose, pairs, floor_height)
    if not ahead.all():
        return np.full(meas.size, 1e3)
    return np.hstack([uv, axes]).ravel() - meas.ravel()


def _fit(camera, start: np.ndarray, pairs, meas, floor_height, iterations: int, give_up: float = math.inf
         ) -> tuple[np.ndarray, float]:
    """Damped Gauss–Newton (Levenberg–Marquardt, steps of at most 0.2 m and 0.2 rad) from ``start``: the
    pose and the RMS residual [px]. The damping keeps a direction the blobs hardly fix (the yaw of a lone
    blob seen head-on, whose width changes with the cosine of the yaw) where it started. A fit whose RMS
    residual is still above ``give_up`` [px] after three iterations is abandoned (a wrong hypothesis)."""
    pose = start.astype(float).copy()
    r = _residual(camera, pose, pairs, meas, floor_height)
    for it in range(iterations):
        if it == 3 and float(r @ r) > give_up * give_up * r.size:
            break
        jac = np.empty((r.size, 3))
        for j in range(3):
            d = np.zeros(3)
            d[j] = 1e-4
            jac[:, j] = (_residual(camera, pose + d, pairs, meas, floor_height) - r) / 1e-4
        normal = jac.T @ jac
        step = -np.linalg.solve(normal + (1e-3 * np.trace(normal) / 3.0 + 1e-9) * np.eye(3), jac.T @ r)
        step *= min(1.0, 0.2 / max(float(np.hypot(step[0], step[1])), 1e-12), 0.2 / max(abs(float(step[2])), 1e-12))
        trial = pose + step
        r_trial = _residual(camera, trial, pairs, meas, floor_height)
        cost, cost_trial = float(r @ r), float(r_trial @ r_trial)
        if cost_trial > cost:
            break
        pose, r = trial, r_trial
        if cost_trial > 0.99 * cost or (abs(step[0]) + abs(step[1]) < 1e-5 and abs(step[2]) < 1e-5):
            break  # converged: the last step bought less than 1 % of the cost
    return pose, float(np.sqrt(np.mean(r * r)))


def _starts(camera, blobs, indices, face, models, cfg: ImageFaceConfig) -> list[np.ndarray]:
    """Start poses of a fit: each blob's range from its height and its bearing place it; the face's normal
    points toward the camera turned by ± the incidence its largest blob's width gives, or runs along the
    line through two blobs. None where the ranges rule the hypothesis out: a blob farther than
    ``max_distance``, or two blobs placed farther apart or nearer together than ``spacing_ratio`` times
    their distance on the face."""
    rays = camera.rays(np.array([blobs[i].centroid for i in indices]))
    pts = []
    for i, m, ray in zip(indices, models, rays):
        d = camera.focal * m.radius / max(2.0 * blobs[i].spread[1], 1e-6)
        if d > cfg.max_distance:
            return []
        pts.append(camera.position[:2] + d * ray[:2])
    pts = np.array(pts)
    for j in range(1, len(pts)):
        ratio = float(np.linalg.norm(pts[j] - pts[0])) / abs(models[j].s - models[0].s)
        if not 1.0 / cfg.spacing_ratio <= ratio <= cfg.spacing_ratio:
            return []
    centroid = pts.mean(axis=0)
    facing = camera.position[:2] - centroid
    base = math.atan2(facing[1], facing[0])
    big = max(range(len(indices)), key=lambda k: blobs[indices[k]].spread[1])
    sp = blobs[indices[big]].spread
    turn = math.acos(min(1.0, sp[0] / max(sp[1], 1e-6)))
    normals = [base + turn, base - turn]
    if len(indices) >= 2:
        tangent = pts[-1] - pts[0]  # the models are in left-to-right order: s grows from first to last
        normals.append(math.atan2(-tangent[0], tangent[1]))  # the normal is the tangent turned −90°
    out = []
    for a in normals:
        n = np.array([math.cos(a), math.sin(a)])
        t = np.array([-n[1], n[0]])
        centre = np.mean([p - m.s * t for p, m in zip(pts, models)], axis=0) - FACE_HALF_DEPTH[face] * n
        out.append(np.array([centre[0], centre[1], a - FACE_NORMAL_ANGLE[face]]))
    return out


def box_ranges(laser: LaserModel, pose: np.ndarray) -> np.ndarray:
    """Per beam, the range [m] at which it would meet the footprint of a box at ``pose`` (robot frame); inf
    where it misses."""
    c, s = math.cos(float(pose[2])), math.sin(float(pose[2]))
    rot = np.array([[c, s], [-s, c]])  # robot -> box frame
    o = rot @ (laser.origin - np.asarray(pose[:2], dtype=float))
    d = laser.directions @ rot.T
    with np.errstate(divide="ignore", invalid="ignore"):
        lo = np.full(len(d), -np.inf)
        hi = np.full(len(d), np.inf)
        for k in range(2):
            t1 = (-_HALF[k] - o[k]) / d[:, k]
            t2 = (_HALF[k] - o[k]) / d[:, k]
            parallel = d[:, k] == 0.0
            inside = abs(o[k]) <= _HALF[k]
            t1 = np.where(parallel, -np.inf if inside else np.inf, t1)
            t2 = np.where(parallel, np.inf if inside else -np.inf, t2)
            lo = np.maximum(lo, np.minimum(t1, t2))
            hi = np.minimum(hi, np.maximum(t1, t2))
    return np.where((hi >= lo) & (lo > 0.0), lo, np.inf)


def laser_agrees(laser: LaserModel, ranges: np.ndarray, pose: np.ndarray, cfg: ImageFaceConfig) -> bool:
    """Whether a scan agrees with a box at ``pose`` (robot frame; check 4 of the module docstring): every beam
    that would hit it within the range less ``range_margin`` reads its range within ``range_tolerance``, and
    every beam that would hit it beyond the range plus ``range_margin`` reads nothing."""
    expected = box_ranges(laser, pose)
    reads = np.asarray(ranges, dtype=float) < laser.max_range * (1.0 - 1e-6)
    near = expected < laser.max_range - cfg.range_margin
    far = np.isfinite(expected) & (expected > laser.max_range + cfg.range_margin)
    if np.any(near & (~reads | (np.abs(ranges - expected) > cfg.range_tolerance))):
        return False
    return not np.any(far & reads)


def _explained(blobs, own: dict[int, int], proj: _Projected, cfg: ImageFaceConfig) -> bool:
    """Whether every image blob is explained and every blob that must be seen is (checks 2 and 3); ``own``
    maps the hypothesis' image blobs to their indices in ``proj``."""
    taken = set(own.values())
    explained = set(own)
    for k in range(len(proj.face)):
        if k in taken or not proj.overlaps[k]:
            continue
        r = float(proj.axes[k, 1])
        tol = max(cfg.confirm_pixels, cfg.confirm_fraction * r)
        # A blob whose centre lies beyond the border shows only as a blob the border cuts.
        near = [(float(np.hypot(*(np.asarray(b.centroid) - proj.uv[k]))), i) for i, b in enumerate(blobs)
                if i not in explained and b.color == proj.model[k].color
                and (proj.centre_in[k] or b.touches_border)]
        near = [(d, i) for d, i in near if d <= tol + (r if blobs[i].touches_border else 0.0)]
        if near:
            explained.add(min(near)[1])
        elif proj.whole[k] and proj.incidence[k] < cfg.max_incidence:
            return False
    return len(explained) == len(blobs)


def _hypotheses(blobs):
    """(face, its pattern's blobs in left-to-right order, the image blob assigned to each or None) for every
    assignment of whole image blobs in that order."""
    whole = [i for i, b in enumerate(blobs) if not b.touches_border and b.spread[1] > 0.0]
    for face, pattern in FACE_PATTERNS.items():
        models = sorted(pattern, key=lambda m: m.s)  # s grows left to right for a viewer facing the face
        # A face whose colors no other face has is tried whole only: a part of it could only place the box
        # elsewhere by leaving its other blobs unexplained (no other face has their color).
        partial = [None] if face in _SHARED_COLOR_FACES else []
        options = [partial + [i for i in whole if blobs[i].color == m.color] for m in models]
        for choice in itertools.product(*options):
            chosen = [i for i in choice if i is not None]
            if not chosen or len(set(chosen)) != len(chosen):
                continue
            us = [blobs[i].centroid[0] for i in chosen]
            if any(a >= b for a, b in zip(us, us[1:])):
                continue
            yield face, models, choice


def _hold(blobs, ranges, camera, laser, floor_height, face, pattern, choice, cfg
          ) -> list[tuple[np.ndarray, float, bool]]:
    """The fitted poses of one hypothesis (``pattern``: the face's blobs, ``choice``: the image blob of each
    or None) that pass the checks: (pose, residual, complete)."""
    idx = [i for i in choice if i is not None]
    models = [m for m, i in zip(pattern, choice) if i is not None]
    meas = _measurements(blobs, idx)
    out: list[tuple[np.ndarray, float, bool]] = []
    starts: list[np.ndarray] = []
    for start in _starts(camera, blobs, idx, face, models, cfg):
        if any(np.hypot(*(start[:2] - s[:2])) < 0.02
               and abs(math.remainder(float(start[2] - s[2]), 2 * math.pi)) < 0.02 for s in starts):
            continue  # the same start (a blob seen head-on turns by ±0)
        starts.append(start)
        pose, res = _fit(camera, start, [(face, m) for m in models], meas, floor_height, cfg.iterations,
                         give_up=2.0 * cfg.max_residual)
        if res > cfg.max_residual or any(_close(pose, p, cfg) for p, _, _ in out):
            continue
        proj = _project_box(camera, pose, floor_height)
        own_k = {k: i for k, (f, m) in enumerate(zip(proj.face, proj.model)) if f == face
                 for mm, i in zip(pattern, choice) if i is not None and mm is m}
        if len(own_k) != len(idx):
            continue  # the face looks away at that pose
        if any(not 1.0 / cfg.size_ratio <= 2.0 * blobs[i].spread[1] / proj.axes[k, 1] <= cfg.size_ratio
               for k, i in own_k.items()):
            continue
        missing = [k for k, f in enumerate(proj.face) if f == face and k not in own_k]
        if any(proj.whole[k] for k in missing):
            continue  # an unassigned blob of the pattern would be whole in view (one the border cuts is
            # left to the check that every image blob is explained)
        if not _explained(blobs, {i: k for k, i in own_k.items()}, proj, cfg):
            continue
        if not laser_agrees(laser, ranges, pose, cfg):
            continue
        complete = not missing and all(proj.whole[k] for k in own_k)
        out.append((pose, res, complete))
    return out


def _close(a: np.ndarray, b: np.ndarray, cfg: ImageFaceConfig) -> bool:
    return bool(np.hypot(*(a[:2] - b[:2])) <= cfg.agreement_distance
                and abs(math.remainder(float(a[2] - b[2]), 2 * math.pi)) <= cfg.agreement_yaw)


def identify_from_image(blobs: list[ImageBlob], ranges: np.ndarray, camera: CameraModel, laser: LaserModel,
                        floor_height: float, config: ImageFaceConfig = ImageFaceConfig()) -> ImageBox | None:
    """The box the image alone places, with the faces whose whole patterns it shows; None unless every
    hypothesis that holds puts the box at one pose and one of them is complete (see the module docstring).

    Args:
        blobs: The image's blobs (``blobs.detect_blobs``).
        ranges: (n_beams,) the laser's ranges [m] (they must agree with the box the image puts there).
        camera: The camera's pinhole model in the robot frame.
        laser: The laser's geometry in the robot frame.
        floor_height: Height of the floor in the robot frame [m].
        config: Settings.
    """
    held = []
    for face, pattern, choice in _hypotheses(blobs):
        pairs = [(i, face, m) for m, i in zip(pattern, choice) if i is not None]
        held += [(pairs, pose, res, complete) for pose, res, complete
                 in _hold(blobs, ranges, camera, laser, floor_height, face, pattern, choice, config)]
    if not any(h[3] for h in held) or not all(_close(a[1], b[1], config) for a in held for b in held):
        return None
    # One fit of every blob the hypotheses explain, from the best supported one's pose.
    held.sort(key=lambda h: (-len(h[0]), h[2]))
    pairs: dict[int, tuple[str, FaceBlob]] = {}
    for own, _, _, _ in held:
        for i, face, m in own:
            if i not in pairs and all(m is not mm for _, mm in pairs.values()):
                pairs[i] = (face, m)
    idx = sorted(pairs)
    pose, res = _fit(camera, held[0][1], [pairs[i] for i in idx], _measurements(blobs, idx), floor_height,
                     config.iterations)
    if res > config.max_residual or not _close(pose, held[0][1], config):
        return None
    proj = _project_box(camera, pose, floor_height)
    at = {(f, id(m)): k for k, (f, m) in enumerate(zip(proj.face, proj.model))}
    if any((f, id(m)) not in at for f, m in pairs.values()):
        return None
    if not _explained(blobs, {i: at[(f, id(m))] for i, (f, m) in pairs.items()}, proj, config):
        return None
    if not laser_agrees(laser, ranges, pose, config):
        return None
    faces = []
    for face, pattern in FACE_PATTERNS.items():
        mine = [i for i, (f, _) in pairs.items() if f == face]
        if len(mine) == len(pattern) and all(proj.whole[at[(face, id(m))]] for m in pattern):
            faces.append((face, tuple(sorted(mine))))
    if not faces:
        return None
    return ImageBox(pose, tuple(faces), res)
