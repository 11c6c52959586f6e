"""Sliding contact of the planar box with obstacles (discs) and the arena's walls.

The planar world moves the box over a decision step in ``substeps`` equal sub-steps of a circular arc
(:meth:`tasks.planar.world.PlanarWorld._move`). Under ``PlanarConfig.obstacle_contact = "stop"`` the box
stays at the last sub-step that overlaps nothing. Under ``"slide"`` (this module, :func:`slide_move`) it
slides along what it touches, as a box does when its pushers keep pushing it against a rigid, frictionless
obstacle:

1. A sub-step whose end pose would overlap an obstacle or a wall finds the contacts that the end pose
   overlaps, and for each its unit contact normal n at the current (non-overlapping) pose, pointing from
   the obstacle into the box: for a disc, from the disc centre to the closest point of the box rectangle
   (:func:`disc_normal`); for a wall, the wall's inward normal (:func:`wall_normals`).
2. The sub-step's world-frame translation t loses its part that points into the contacts,
   t' = t − min(0, t·n)·n (:func:`slide_translation`), and the rotation is dropped for the rest of the step.
   With several contacts t' is the closest translation to t that points into none of them (t'·n ≥ 0 for
   every n): t itself, t projected on one contact's tangent line, or zero (a wedge: the box stops).
3. The same sub-step is retried with t' and no rotation. If that pose still overlaps anything, the box stops
   at the current pose for the rest of the step; otherwise it moves there and the remaining sub-steps go on
   with t' (a sub-step of t' that meets a new contact is projected again by the same rule).

The box therefore never ends a sub-step overlapping anything (each accepted pose is checked with
:func:`~tasks.planar.physics.box_hits_disc` and :func:`~tasks.planar.physics.box_hits_walls`), and any
contact flags the step as a collision. No point of the box travels farther than under the free arc (the
slide only shortens the translation and drops the rotation), so the obstacles and walls that the world
found within the step's sweep are still all that the box can touch.

Pure functions of floats, free of MuJoCo and of any random state. Lengths in metres, angles in radians.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from tasks.planar.physics import box_hits_disc, box_hits_walls

#: Slack of the contact test t·n ≥ 0 [m], so that a translation along a tangent counts as not entering.
_TOLERANCE = 1e-12


def closest_point_on_box(x: float, y: float, c: float, s: float, a: float, b: float,
                         px: float, py: float) -> tuple[float, float]:
    """The point of the box rectangle (boundary or inside) closest to the point (px, py), world frame [m].

    Args:
        x: Box centre x [m].
        y: Box centre y [m].
        c: cos of the box's yaw.
        s: sin of the box's yaw.
        a: Half the box's extent along its x axis [m].
        b: Half the box's extent along its y axis [m].
        px: The point's x [m].
        py: The point's y [m].

    Returns:
        (qx, qy): the closest point [m]; the point itself when it lies inside the box.
    """
    dx, dy = px - x, py - y
    bx, by = c * dx + s * dy, c * dy - s * dx  # the point in the box frame
    bx = min(max(bx, -a), a)
    by = min(max(by, -b), b)
    return x + c * bx - s * by, y + s * bx + c * by


def disc_normal(x: float, y: float, c: float, s: float, a: float, b: float,
                ox: float, oy: float) -> tuple[float, float]:
    """Unit contact normal of a disc centred at (ox, oy): from the centre to the box's closest point.

    The normal points from the obstacle into the box, the direction in which the box may move away.

    Args:
        x: Box centre x [m].
        y: Box centre y [m].
        c: cos of the box's yaw.
        s: sin of the box's yaw.
        a: Half the box's extent along its x axis [m].
        b: Half the box's extent along its y axis [m].
        ox: Disc centre x [m].
        oy: Disc centre y [m].

    Returns:
        (nx, ny), a unit vector.

    Raises:
        ValueError: the disc centre lies inside the box, where no normal is defined.
    """
    qx, qy = closest_point_on_box(x, y, c, s, a, b, ox, oy)
    nx, ny = qx - ox, qy - oy
    norm = math.hypot(nx, ny)
    if norm == 0.0:
        raise ValueError(f"the disc centre ({ox}, {oy}) lies inside the box at ({x}, {y}); "
                         "a contact normal needs a box that does not cover it")
    return nx / norm, ny / norm


def wall_normals(x: float, y: float, c: float, s: float, a: float, b: float,
                 half_arena: float) -> list[tuple[float, float]]:
    """Inward normals of the walls of the square arena [−half_arena, half_arena]² that the box crosses.

    Args:
        x: Box centre x [m].
        y: Box centre y [m].
        c: cos of the box's yaw.
        s: sin of the box's yaw.
        a: Half the box's extent along its x axis [m].
        b: Half the box's extent along its y axis [m].
        half_arena: Half the arena's side [m].

    Returns:
        Up to two unit normals, e.g. (−1, 0) for the wall at x = +half_arena; empty when the box is inside.
    """
    ex = abs(a * c) + abs(b * s)  # half extents of the box's world-axis bounding box [m]
    ey = abs(a * s) + abs(b * c)
    normals = []
    if x + ex > half_arena:
        normals.append((-1.0, 0.0))
    if x - ex < -half_arena:
        normals.append((1.0, 0.0))
    if y + ey > half_arena:
        normals.append((0.0, -1.0))
    if y - ey < -half_arena:
        normals.append((0.0, 1.0))
    return normals


def slide_translation(tx: float, ty: float, normals: Sequence[tuple[float, float]]) -> tuple[float, float]:
    """The translation closest to (tx, ty) [m] that points into none of the contacts (t'·n ≥ 0 for all n).

    With one contact this is t' = t − min(0, t·n)·n. With several, in the plane, the closest point of the
    cone {t': t'·n ≥ 0 for every n} is t itself, t projected on the tangent line of one contact, or zero.

    Args:
        tx: Translation x [m].
        ty: Translation y [m].
        normals: Unit contact normals, each pointing from an obstacle into the box.

    Returns:
        (tx', ty') [m].
    """

    def admissible(vx: float, vy: float) -> bool:
        return all(vx * nx + vy * ny >= -_TOLERANCE for nx, ny in normals)

    if admissible(tx, ty):
        return tx, ty
    best, best_loss = (0.0, 0.0), math.inf
    for nx, ny in normals:
        into = tx * nx + ty * ny
        if into >= 0.0:
            continue
        vx, vy = tx - into * nx, ty - into * ny
        if abs(into) < best_loss and admissible(vx, vy):
            best, best_loss = (vx, vy), abs(into)
    return best


def overlap_normals(x: float, y: float, c: float, s: float, nx: float, ny: float, nc: float, ns: float,
                    geometry: tuple) -> list[tuple[float, float]]:
    """Contact normals, at the pose (x, y, c, s), of what the box overlaps at the pose (nx, ny, nc, ns).

    Args:
        x: Current box centre x [m] (a pose that overlaps nothing).
        y: Current box centre y [m].
        c: cos of the current yaw.
        s: sin of the current yaw.
        nx: Next box centre x [m].
        ny: Next box centre y [m].
        nc: cos of the next yaw.
        ns: sin of the next yaw.
        geometry: (a, b, half_arena, discs, walls): half extents of the box [m], half the arena's side [m],
            the discs (x, y, radius) [m] near the box, and whether walls may be near.

    Returns:
        One unit normal per disc that the next pose overlaps and per wall that it crosses; empty when it
        overlaps nothing.
    """
    a, b, half, discs, walls = geometry
    normals = []
    if walls and box_hits_walls(nx, ny, nc, ns, a, b, half):
        normals.extend(wall_normals(nx, ny, nc, ns, a, b, half))
    for ox, oy, r in discs:
        if box_hits_disc(nx, ny, nc, ns, a, b, ox, oy, r):
            normals.append(disc_normal(x, y, c, s, a, b, ox, oy))
    return normals


def _overlaps(x: float, y: float, c: float, s: float, geometry: tuple) -> bool:
    a, b, half, discs, walls = geometry
    if walls and box_hits_walls(x, y, c, s, a, b, half):
        return True
    return any(box_hits_disc(x, y, c, s, a, b, ox, oy, r) for ox, oy, r in discs)


def slide_move(substep: tuple[float, float, float], substeps: int, pose: tuple[float, float, float],
               geometry: tuple) -> tuple[float, float, float, bool]:
    """The box's pose after `substeps` sub-steps of `substep`, sliding along contacts (module docstring).

    Args:
        substep: (dx [m], dy [m], dψ [rad]) of one sub-step of the free arc, in the body frame at its start.
        substeps: Number of sub-steps in the decision step.
        pose: Start pose (x [m], y [m], yaw [rad]), which overlaps nothing.
        geometry: (a, b, half_arena, discs, walls) as in :func:`overlap_normals`.

    Returns:
        (x [m], y [m], yaw [rad], collided): the end pose, and whether any sub-step met a contact.
    """
    sx, sy, spsi = substep
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    slide = None  # the world-frame translation per sub-step once a contact has stopped the rotation [m]
    collided = False
    for _ in range(substeps):
        if slide is None:  # the free arc, with the stop model's arithmetic (the same poses, bit for bit)
            nx, ny, nyaw = x + c * sx - s * sy, y + s * sx + c * sy, yaw + spsi
            nc, ns = math.cos(nyaw), math.sin(nyaw)
        else:
            nx, ny, nyaw, nc, ns = x + slide[0], y + slide[1], yaw, c, s
        normals = overlap_normals(x, y, c, s, nx, ny, nc, ns, geometry)
        if normals:
            collided = True
            tx, ty = (c * sx - s * sy, s * sx + c * sy) if slide is None else slide
            tx, ty = slide_translation(tx, ty, normals)
            slide = (tx, ty)
            if tx == 0.0 and ty == 0.0:
                break
            nx, ny, nyaw, nc, ns = x + tx, y + ty, yaw, c, s
            if _overlaps(nx, ny, nc, ns, geometry):
                break
        x, y, yaw, c, s = nx, ny, nyaw, nc, ns
    return x, y, yaw, collided
