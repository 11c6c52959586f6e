"""Docking onto a box face with the laser: the face's distance and direction relative to the robot.

The dead-reckoned pose drifts by about a centimetre per metre driven, and a compass bias turns that into a
sideways error; a robot that docked on dead reckoning alone could touch the face or stop short. So during the
final, straight leg the robot measures the face it drives at: the laser beams within ``window`` of straight
ahead that hit something closer than the maximum range are fitted with a line (least squares, twice, the
second time without the points more than ``outlier`` from the first line: a peer's bumper beside the face),
then refitted with every beam of the scan within ``outlier`` of that line, for a long baseline.
The line gives the perpendicular distance from the robot's origin to the face and the direction of the face's
normal in the robot's frame. The face's ends give the robot's place along the face: walking out from the
straight-ahead beam over the beams on the line, the run of face points ends either at a corner (the next two
beams read at least 10 cm beyond the face's line, or nothing) or where something stands in front of the face
or just behind its edge (a peer docked beside it; no end is taken there). A corner, with the known offset of the pushing
location from that end of the face, places the contact point in the robot's frame. The docking leg is
re-aimed on each fresh scan (``Leg.retarget``): distance and direction from the line, the sideways place
from a corner where one is seen.
"""

from __future__ import annotations

import math
import warnings
from typing import NamedTuple

import numpy as np

__all__ = ["FaceFix", "LaserMount", "dock_target", "face_ends", "fit_face", "laser_mount", "line_fit"]

_CORNER_DEPTH = 0.1  # beams past a corner read at least this far behind the face's line, or nothing [m]


class LaserMount(NamedTuple):
    """Where a robot's laser sits and how it reads.

    Attributes:
        x: Robot frame x of the laser [m].
        y: Robot frame y of the laser [m].
        yaw: Laser heading in the robot frame [rad].
        max_range: Range read where nothing is hit [m].
    """

    x: float
    y: float
    yaw: float
    max_range: float

    def beam_angles(self, count: int) -> np.ndarray:
        """The robot-frame bearing of each of a scan's `count` beams, spread over 180° [rad] (read-only)."""
        return self.beam_fan(count)[0]

    def beam_fan(self, count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``beam_angles(count)`` with their cosines and sines (each (count,), read-only), kept per laser
        heading and beam count: every fresh scan of every robot reads them (docking, wall fixes), and numpy's
        cosine and sine give each element the same value whether taken of the whole fan or of a subset."""
        key = (self.yaw, int(count))
        fan = _FANS.get(key)
        if fan is None:
            angles = self.yaw + np.linspace(-math.pi / 2, math.pi / 2, count)
            fan = (angles, np.cos(angles), np.sin(angles))
            for a in fan:
                a.setflags(write=False)
            if len(_FANS) >= _MAX_FANS:
                _FANS.clear()  # mounts whose headings vary from episode to episode: the memo stays small
            _FANS[key] = fan
        return fan


def line_fit(u: np.ndarray, v: np.ndarray) -> tuple[float, float]:
    """``np.polyfit(u, v, 1)``: (slope, intercept) of the least-squares line v = intercept + slope · u, by
    polyfit's own steps (the Vandermonde columns scaled to unit norm, LAPACK's least squares, the scale undone)
    without its argument checks, so each value is polyfit's to the last bit. Warns as polyfit does where the
    fit is rank-deficient."""
    u, v = np.asarray(u) + 0.0, np.asarray(v) + 0.0
    if u.ndim != 1 or v.shape != u.shape or not len(u):
        raise ValueError(f"line_fit needs two 1-D arrays of the same non-zero length, got {u.shape} and {v.shape}")
    lhs = np.empty((len(u), 2))  # np.vander(u, 2)
    lhs[:, 0] = u
    lhs[:, 1] = 1.0
    scale = np.sqrt((lhs * lhs).sum(axis=0))
    lhs /= scale
    c, _, rank, _ = np.linalg.lstsq(lhs, v, len(u) * np.finfo(float).eps)
    c = (c.T / scale).T
    if rank != 2:
        warnings.warn("Polyfit may be poorly conditioned", np.exceptions.RankWarning, stacklevel=2)
    return c[0], c[1]


def _median(x: np.ndarray) -> float:
    """``np.median`` of a 1-D array without NaN: the middle order statistic, or the mean of the two middle ones
    (their sum halved, as numpy's mean of two computes it)."""
    n = len(x)
    s = np.partition(x, [(n - 1) // 2, n // 2])
    return s[n // 2] if n % 2 else (s[n // 2 - 1] + s[n // 2]) / 2.0


#: Most (heading, beam count) fans kept at once.
_MAX_FANS = 64
#: ``LaserMount.beam_fan`` of each (laser heading [rad], beam count).
_FANS: dict[tuple[float, int], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


class FaceFix(NamedTuple):
    """A face seen by the laser, in the robot's frame.

    Attributes:
        distance: Perpendicular distance from the robot's origin to the face's line [m].
        normal: Direction of the face's inward normal (from the robot toward the face) in the robot's
            frame [rad]; 0 when the robot faces the face squarely.
        points: Beams the fit used.
        offset: The line as x = offset + slope · y in the robot's frame [m].
        slope: See ``offset`` [-].
    """

    distance: float
    normal: float
    points: int
    offset: float = 0.0
    slope: float = 0.0


def laser_mount(physics, robot, max_range: float) -> LaserMount:
    """The laser mount of ``robot`` (an entity of the task) from its ``laser`` site."""
    site = physics.bind(robot.mjcf_model.find("site", "laser"))
    x, y, yaw = robot.true_pose(physics)
    dx, dy = np.asarray(site.xpos[:2]) - (x, y)
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.asarray(site.xmat).reshape(3, 3)
    return LaserMount(float(c * dx + s * dy), float(-s * dx + c * dy),
                      float(math.remainder(math.atan2(rot[1, 0], rot[0, 0]) - yaw, 2 * math.pi)), float(max_range))


def fit_face(ranges, mount: LaserMount, window: float = math.radians(30.0), outlier: float = 0.02,
             min_points: int = 8) -> FaceFix | None:
    """Fit the face ahead of the robot in one laser scan.

    Args:
        ranges: (n_beams,) ranges [m], right (−90°) to left (+90°).
        mount: The laser's mount.
        window: Half-width of the cone ahead that is fitted [rad].
        outlier: Points farther than this from the first fit are dropped before the second [m].
        min_points: Fewer beams on the face than this give no fix.

    Returns:
        The face, or None where too few beams hit it.
    """
    r = np.asarray(ranges, dtype=float)
    angles, cos, sin = mount.beam_fan(len(r))
    keep = (np.abs(angles) <= window) & (r < mount.max_range - 1e-3) & np.isfinite(r)
    if keep.sum() < min_points:
        return None
    x = mount.x + r[keep] * cos[keep]
    y = mount.y + r[keep] * sin[keep]
    # The face as x = a + b y; the nearest points ahead first, so that a far wall cannot win.
    near = x <= _median(x) + 0.1  # x holds no NaN: its beams are finite
    x, y = x[near], y[near]
    for _ in range(2):
        if len(x) < min_points:
            return None
        b, a = line_fit(y, x)
        resid = np.abs(x - (a + b * y)) / math.sqrt(1 + b * b)
        good = resid <= outlier
        x, y = x[good], y[good]
    if len(x) < min_points:
        return None
    b, a = line_fit(y, x)
    # Then every beam of the scan on that line, for a longer baseline (a better direction near the face).
    hit = (r < mount.max_range - 1e-3) & np.isfinite(r)
    x_all = mount.x + r[hit] * cos[hit]
    y_all = mount.y + r[hit] * sin[hit]
    for _ in range(2):
        on = np.abs(x_all - (a + b * y_all)) / math.sqrt(1 + b * b) <= outlier
        if on.sum() >= min_points:
            b, a = line_fit(y_all[on], x_all[on])
    return FaceFix(float(a / math.sqrt(1 + b * b)), float(-math.atan(b)), int(len(x)), float(a), float(b))


def face_ends(ranges, mount: LaserMount, fix: FaceFix, outlier: float = 0.025) -> tuple:
    """The face's right and left ends (robot frame points (2,) [m] on the face's line, or None where the end
    is not a corner or not seen), from the scan ``ranges`` and its face ``fix``.

    A corner is where the face's beams end and the next two beams lie clearly beyond the face's line: a
    return behind it, or no return. Two beams without a return are also what two adjacent dropouts inside the
    face look like (the ``realistic`` preset drops 1 % of the beams, so a scan of 181 beams shows such a pair
    every few scans): the walk along the face crosses a gap of one beam, or of two beams without a return
    where the face goes on after them, and where neither of the two beams past the face's last one is a
    return a third one past them must be beyond the line too (three dropouts in a row: about one scan in 10⁴
    at 1 %)."""
    r = np.asarray(ranges, dtype=float)
    angles, cos, sin = mount.beam_fan(len(r))
    x, y = mount.x + r * cos, mount.y + r * sin
    norm = math.sqrt(1 + fix.slope ** 2)
    hit = r < mount.max_range - 1e-3
    resid = (x - (fix.offset + fix.slope * y)) / norm  # > 0: beyond the face's line
    on = hit & (np.abs(resid) <= outlier)
    beyond = ~hit | (resid > _CORNER_DEPTH)  # clearly behind the face's line: past its corner
    centre = int(np.argmin(np.abs(angles)))
    n = len(r)
    ends = []
    for step in (-1, 1):  # right (negative angles), then left
        k, last = centre, None
        while 0 <= k < n:
            if on[k]:
                last = k
            elif not (0 <= k + step < n and on[k + step]) and not (  # a gap of more than one beam, unless
                    not hit[k] and 0 <= k + 2 * step < n and not hit[k + step] and on[k + 2 * step]):  # 2 dropouts
                break
            k += step
        if last is None or not (0 <= last + step < len(r) and 0 <= last + 2 * step < len(r)):
            ends.append(None)
            continue
        corner = beyond[last + step] and beyond[last + 2 * step]
        if corner and not (hit[last + step] or hit[last + 2 * step]):  # two dropouts in a row, or open space
            third = last + 3 * step
            corner = 0 <= third < len(r) and bool(beyond[third])
        if not corner:
            ends.append(None)
            continue
        # The corner lies between the last beam on the face and the next one: take the middle, on the line.
        d = np.array([math.cos(angles[last + step]), math.sin(angles[last + step])])
        denom = d[0] - fix.slope * d[1]
        p_last = np.array([x[last], y[last]])
        if abs(denom) > 1e-6:
            t = (fix.offset + fix.slope * mount.y - mount.x) / denom
            p_next = np.array([mount.x, mount.y]) + t * d
            p = 0.5 * (p_last + p_next) if np.linalg.norm(p_next - p_last) < 0.1 else p_last
        else:
            p = p_last
        ends.append(p)
    return ends[0], ends[1]


def dock_target(fix: FaceFix, ends, face_span, stand_off: float, both: float | None = None,
                nearest: bool = False):
    """Where the robot should stop, in its own frame, from what its laser sees.

    Args:
        fix: The face's line.
        ends: (right, left) ends of the face from ``face_ends``.
        face_span: (right, left) offsets [m] of the face's ends from the pushing location's contact point,
            along the face toward the robot's left (right < 0 < left).
        stand_off: Distance from the robot's origin to the face at the pushing pose [m] (front + gap).
        both: If given, a sideways place needs both corners, and their contact points within this [m].
        nearest: With ``both``, take the contact point of the corner seen nearer straight ahead instead of
            the mean of the two (a corner far out to the side is read at a grazing angle, between beams that
            stand several centimetres apart on the face).

    Returns:
        (target (2,) robot frame [m] or None where no corner was seen, the push direction in the robot's
        frame [rad], the distance left to the face line minus ``stand_off`` [m]).
    """
    n = np.array([math.cos(fix.normal), math.sin(fix.normal)])
    tangent = np.array([-n[1], n[0]])  # toward the robot's left along the face
    contacts = [end - span * tangent for end, span in zip(ends, face_span) if end is not None]
    left = fix.distance - stand_off
    if both is not None and (len(contacts) < 2 or np.linalg.norm(contacts[0] - contacts[1]) > both):
        contacts = []
    if not contacts:
        return None, fix.normal, left
    if nearest and both is not None:
        bearings = [abs(math.atan2(end[1], end[0])) for end in ends]
        contact = contacts[int(np.argmin(bearings))]
    else:
        contact = np.mean(contacts, axis=0)
    # The contact point projected on the face's line, then back off along the normal.
    contact = contact + (fix.distance - float(contact @ n)) * n
    return contact - stand_off * n, fix.normal, left
