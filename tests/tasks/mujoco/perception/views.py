"""Shared helpers of the perception tests: a scripted env, random views of the box, and the ground truth of
what the camera sees (test-side only: the perception code never reads it)."""

from __future__ import annotations

import math

import numpy as np

from models.specs import BOX, BOX_BLOBS
from tasks.mujoco.perception.faces import FACE_NORMAL_ANGLE
from tasks.mujoco.perception.perceiver import RobotPerceiver

from ..helpers import PARKED

#: The robot that looks (a 3-DX).
LOOKER = 1
_HALF = (BOX.size[0] / 2, BOX.size[1] / 2)


def box_distance(point, box) -> float:
    """Distance [m] from a point (x, y) to the box's footprint rectangle at ``box`` (x, y, yaw)."""
    c, s = math.cos(box[2]), math.sin(box[2])
    dx, dy = point[0] - box[0], point[1] - box[1]
    bx, by = c * dx + s * dy, -s * dx + c * dy
    return math.hypot(max(abs(bx) - _HALF[0], 0.0), max(abs(by) - _HALF[1], 0.0))


def robot_at_distance(box, direction: float, distance: float, bearing: float):
    """The pose (x, y, yaw) of a robot on the ray from the box centre along ``direction`` [rad] whose origin
    lies ``distance`` [m] from the box, looking at the box centre turned by ``bearing`` [rad]."""
    u = np.array([math.cos(direction), math.sin(direction)])
    lo, hi = 0.0, 10.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if box_distance(np.asarray(box[:2]) + mid * u, box) < distance:
            lo = mid
        else:
            hi = mid
    x, y = np.asarray(box[:2]) + hi * u
    return (float(x), float(y), math.atan2(-u[1], -u[0]) + bearing)


def place_view(env, box, robot_pose, obstacles=()):
    """Place the box and the looking robot (the others parked), cast the lasers; the observation's laser."""
    robots = list(PARKED)
    robots[LOOKER] = robot_pose
    env.task.place(env.physics, box=box, robots=robots, obstacles=list(obstacles), goal=(3.0, 3.0))
    env.task.sensors.scan(env.physics.data.ptr, True, False)
    return np.array(env.task.robots[LOOKER].readings.laser)


def relative_pose(pose, robot_pose) -> np.ndarray:
    """``pose`` (x, y, yaw) in the frame of a robot at ``robot_pose``."""
    x, y, th = robot_pose
    c, s = math.cos(th), math.sin(th)
    dx, dy = pose[0] - x, pose[1] - y
    return np.array([c * dx + s * dy, -s * dx + c * dy, pose[2] - th])


def fully_visible_faces(perceiver: RobotPerceiver, box, robot_pose) -> set[str]:
    """The faces all of whose blob discs lie fully inside the image and face the camera (ground truth)."""
    cam = perceiver.camera.model
    rel = relative_pose(box, robot_pose)
    c, s = math.cos(rel[2]), math.sin(rel[2])
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    centre = np.array([rel[0], rel[1], perceiver.floor_height + BOX.size[2] / 2])
    faces = set()
    for face, angle in FACE_NORMAL_ANGLE.items():
        normal = rot @ np.array([math.cos(angle), math.sin(angle), 0.0])
        ok = True
        for blob in (b for b in BOX_BLOBS if b.face == face):
            p = centre + rot @ np.asarray(blob.center)
            if normal @ (cam.position - p) <= 0.0:
                ok = False
                break
            side = np.cross(normal, [0.0, 0.0, 1.0])
            t = np.linspace(0.0, 2.0 * math.pi, 16, endpoint=False)
            rim = p + blob.radius * (np.cos(t)[:, None] * side + np.sin(t)[:, None] * np.array([0.0, 0.0, 1.0]))
            uv, ahead = cam.project(rim)
            ok = bool(ahead.all() and (uv[:, 0] >= 0.5).all() and (uv[:, 0] <= cam.width - 0.5).all()
                      and (uv[:, 1] >= 0.5).all() and (uv[:, 1] <= cam.height - 0.5).all())
            if not ok:
                break
        if ok:
            faces.add(face)
    return faces


def miss_cause(perceiver: RobotPerceiver, box, robot_pose, obs) -> str:
    """One line on why the fully visible faces of a view were not identified (ground truth, for the record):
    per face, its edges' distances from the laser, its incidence and the width of its narrowest blob's image;
    and what the detector said."""
    cam = perceiver.camera.model
    rel = relative_pose(box, robot_pose)
    origin = perceiver.laser.origin
    parts = []
    for face in sorted(fully_visible_faces(perceiver, box, robot_pose)):
        a = rel[2] + FACE_NORMAL_ANGLE[face]
        n = np.array([math.cos(a), math.sin(a)])
        t = np.array([-n[1], n[0]])
        long = face in ("py", "ny")
        centre = rel[:2] + n * _HALF[1 if long else 0]
        ends = [float(np.linalg.norm(centre + e * _HALF[0 if long else 1] * t - origin)) for e in (-1, 1)]
        to_cam = cam.position[:2] - centre
        cos_inc = float(n @ to_cam) / float(np.linalg.norm(to_cam))
        widths = []
        c, s = math.cos(rel[2]), math.sin(rel[2])
        for blob in (b for b in BOX_BLOBS if b.face == face):
            x, y = blob.center[0], blob.center[1]
            p = np.array([rel[0] + c * x - s * y, rel[1] + s * x + c * y])
            widths.append(2 * cam.focal * blob.radius * cos_inc / float(np.linalg.norm(p - cam.position[:2])))
        parts.append(f"{face}: laser {min(ends):.2f}-{max(ends):.2f} m, incidence "
                     f"{math.degrees(math.acos(cos_inc)):.0f} deg, narrowest blob {min(widths):.1f} px")
    said = f"seen {sorted(f.match.face for f in obs.faces)}" if obs.seen else f"not seen ({obs.reason})"
    return "; ".join(parts) + f"; {said}"


def facing_faces(box, robot_pose) -> set[str]:
    """The faces whose outward normals point to the robot's side (ground truth)."""
    out = set()
    for face, angle in FACE_NORMAL_ANGLE.items():
        a = box[2] + angle
        n = np.array([math.cos(a), math.sin(a)])
        centre = np.array(box[:2]) + n * (_HALF[0] if face in ("px", "nx") else _HALF[1])
        if n @ (np.array(robot_pose[:2]) - centre) > 0.0:
            out.add(face)
    return out
