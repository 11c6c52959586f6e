"""The Pioneers' chassis meshes, built with trimesh from `models.specs` and written as OBJ assets.

`python -m models.generate` writes each mesh to `models/<robot>/assets/<name>.obj` and takes the chassis
body's inertia from trimesh's mass properties of the body mesh (`body_inertial`). The meshes are visual only
(geom group 2): collision stays with primitives, which the task's ray scene and the bumper contact need.

Every mesh is given in its robot's base frame [m] (x forward, y left, z up from the floor), so its geom needs
no pose: MuJoCo re-centres a mesh on its own centroid and moves the geom frame to match.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
import trimesh

from models import specs as S

OBJ_DIGITS = 6  # [m] to the micrometre: the files stay small and identical from run to run
ARC_SEGMENTS = 12  # facets along a bumper arc


class Inertial(NamedTuple):
    """A body's inertial element: mass [kg], centre of mass (3,) [m], full inertia (3, 3) [kg m^2] about it."""

    mass: float
    pos: tuple[float, float, float]
    inertia: np.ndarray


def convex_prism(polygon_xy: list[tuple[float, float]], z0: float, z1: float) -> trimesh.Trimesh:
    """A watertight prism over a convex polygon (n, 2) [m] in the x-y plane, from height z0 to z1 [m]."""
    pts = [(x, y, z) for z in (z0, z1) for x, y in polygon_xy]
    return trimesh.convex.convex_hull(np.array(pts, dtype=float))


def convex_side_prism(polygon_xz: list[tuple[float, float]], half_width: float) -> trimesh.Trimesh:
    """A watertight prism over a convex side profile (n, 2) [m] in the x-z plane, y from -half_width to +."""
    pts = [(x, y, z) for y in (-half_width, half_width) for x, z in polygon_xz]
    return trimesh.convex.convex_hull(np.array(pts, dtype=float))


def arc_band(
    center_x: float, radius: float, depth: float, half_angle: float, z0: float, z1: float, flip: bool = False
) -> trimesh.Trimesh:
    """A watertight curved bumper: a ring sector about (center_x, 0), outer radius `radius` [m].

    The band spans angles -half_angle..half_angle [rad] about +x (about -x when `flip`), `depth` [m] thick
    radially, from height z0 to z1 [m].
    """
    n = ARC_SEGMENTS
    sign = -1.0 if flip else 1.0
    angles = np.linspace(-half_angle, half_angle, n + 1)
    verts = []
    for r in (radius, radius - depth):
        for z in (z0, z1):
            verts += [(center_x + sign * r * math.cos(a), r * math.sin(a), z) for a in angles]
    verts = np.array(verts)
    m = n + 1
    ob, ot, ib, it = 0, m, 2 * m, 3 * m  # first index of outer-bottom, outer-top, inner-bottom, inner-top
    faces = []
    for k in range(n):
        a, b = k, k + 1
        faces += [(ob + a, ob + b, ot + b), (ob + a, ot + b, ot + a)]  # outer face
        faces += [(ib + a, it + b, ib + b), (ib + a, it + a, it + b)]  # inner face
        faces += [(ot + a, ot + b, it + b), (ot + a, it + b, it + a)]  # top
        faces += [(ob + a, ib + b, ob + b), (ob + a, ib + a, ib + b)]  # bottom
    faces += [(ob, ot, it), (ob, it, ib)]  # end cap at -half_angle
    faces += [(ob + n, it + n, ot + n), (ob + n, ib + n, it + n)]  # end cap at +half_angle
    mesh = trimesh.Trimesh(verts, np.array(faces), process=True)
    if mesh.volume < 0:  # the faces above wind one way; flip them all when the band is mirrored
        mesh.invert()
    return mesh


def _octagon(x0: float, x1: float, half_width: float, chamfer_x: float, chamfer_y: float) -> list:
    """Corners of a rectangle x0..x1 by -half_width..half_width [m] with its four corners cut."""
    w, cx, cy = half_width, chamfer_x, chamfer_y
    return [
        (x1, -w + cy),
        (x1, w - cy),
        (x1 - cx, w),
        (x0 + cx, w),
        (x0, w - cy),
        (x0, -w + cy),
        (x0 + cx, -w),
        (x1 - cx, -w),
    ]


def p3dx_body() -> trimesh.Trimesh:
    """The 3-DX's octagonal body between the wheels, under the deck, bumpers excluded."""
    s = S.PIONEER3DX
    half_len = s.length / 2 - s.bumper_thickness
    x0, x1 = s.body_offset_x - half_len, s.body_offset_x + half_len
    outline = _octagon(x0, x1, s.chassis_width / 2, 0.07, 0.05)
    return convex_prism(outline, s.clearance, s.height - s.top_plate_thickness)


def p3dx_deck() -> trimesh.Trimesh:
    """The 3-DX's octagonal top plate, spanning the wheels."""
    s = S.PIONEER3DX
    half_len = s.length / 2 - s.bumper_thickness
    x0, x1 = s.body_offset_x - half_len, s.body_offset_x + half_len
    outline = _octagon(x0, x1, s.width / 2, 0.1, 0.08)
    return convex_prism(outline, s.height - s.top_plate_thickness, s.height)


def _p3dx_bumper(rear: bool) -> trimesh.Trimesh:
    s = S.PIONEER3DX
    radius = 0.36  # [m] chosen: a gentle arc; its ends sit 4 cm behind the bumper's front face
    half_angle = math.asin(s.bumper_width / 2 / radius)
    face_x = s.body_offset_x - s.length / 2 if rear else s.front_x
    center_x = face_x + radius if rear else face_x - radius
    z0, z1 = s.bumper_z - s.bumper_height / 2, s.bumper_z + s.bumper_height / 2
    return arc_band(center_x, radius, s.bumper_thickness, half_angle, z0, z1, flip=rear)


def p3dx_front_bumper() -> trimesh.Trimesh:
    """The 3-DX's curved front bump ring; its front-most point is the collision bumper's face."""
    return _p3dx_bumper(rear=False)


def p3dx_rear_bumper() -> trimesh.Trimesh:
    """The 3-DX's curved rear bump ring."""
    return _p3dx_bumper(rear=True)


def p3at_body() -> trimesh.Trimesh:
    """The 3-AT's body: a box between the wheels with its nose and tail bevelled below the bumpers."""
    s = S.PIONEER3AT
    half_len = s.length / 2 - s.bumper_thickness
    bottom, top = s.clearance, s.height - s.top_plate_thickness
    bevel_x, bevel_z = 0.05, 0.05  # [m] chosen: the P3-AT's nose slopes up to the bumper
    profile = [
        (-half_len + bevel_x, bottom),
        (half_len - bevel_x, bottom),
        (half_len, bottom + bevel_z),
        (half_len, top),
        (-half_len, top),
        (-half_len, bottom + bevel_z),
    ]
    return convex_side_prism(profile, s.chassis_width / 2)


# Mesh name -> (robot folder, builder). The names are the MJCF mesh asset names and the OBJ file stems.
MESHES: dict[str, tuple[str, Callable[[], trimesh.Trimesh]]] = {
    "p3dx_body": ("pioneer3dx", p3dx_body),
    "p3dx_deck": ("pioneer3dx", p3dx_deck),
    "p3dx_front_bumper": ("pioneer3dx", p3dx_front_bumper),
    "p3dx_rear_bumper": ("pioneer3dx", p3dx_rear_bumper),
    "p3at_body": ("pioneer3at", p3at_body),
}

#: The mesh whose mass properties give each robot's chassis inertia.
BODY_MESH = {"pioneer3dx": "p3dx_body", "pioneer3at": "p3at_body"}


def asset_file(name: str) -> str:
    """A mesh's file, relative to its robot's folder (the MJCF `file` attribute)."""
    return f"assets/{name}.obj"


def obj_text(mesh: trimesh.Trimesh) -> str:
    """The mesh as Wavefront OBJ text: vertices and faces only, no header, so the file is reproducible."""
    text = trimesh.exchange.obj.export_obj(
        mesh, include_normals=False, include_color=False, include_texture=False, digits=OBJ_DIGITS, header=None
    )
    return text if text.endswith("\n") else text + "\n"


def body_inertial(robot: str, mass: float) -> Inertial:
    """Inertia of a robot's chassis: its body mesh as a uniform solid of `mass` [kg] (trimesh mass properties).

    Raises:
        ValueError: the body mesh is not watertight, so it has no well-defined volume.
    """
    mesh = MESHES[BODY_MESH[robot]][1]()
    if not mesh.is_watertight:
        raise ValueError(f"the {robot} body mesh is not watertight; its mass properties are undefined")
    mesh.density = mass / mesh.volume
    props = mesh.mass_properties
    return Inertial(float(props.mass), tuple(float(v) for v in props.center_mass), np.array(props.inertia))
