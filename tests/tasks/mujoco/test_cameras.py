"""Cameras: the tracking camera follows the box; the clip planes let an onboard camera see the box face it
faces from 0.3 m to the sensing radius, and the overhead and tracking cameras see the whole arena."""

import math

import mujoco
import numpy as np
import pytest

from models.specs import BOX_BLOBS
from tasks.mujoco import make_env

from .helpers import PARKED, scripted_env

_NORMALS = {"px": (1.0, 0.0), "nx": (-1.0, 0.0), "py": (0.0, 1.0), "ny": (0.0, -1.0)}
_COLORS = ("blue", "green", "red", "yellow")
_MIN_PIXELS = 200  # of 160 x 120: a blob in view covers far more, a stray pixel far less


def test_tracking_camera_targets_the_box():
    env = make_env(preset="perfect", seed=1)
    env.reset()
    m = env.physics.model.ptr
    cam = m.camera(env.task.arena.mjcf_model.find("camera", "tracking").full_identifier)
    assert cam.mode[0] == mujoco.mjtCamLight.mjCAMLIGHT_TARGETBODY
    assert m.body(int(cam.targetbodyid[0])).name.endswith("box")


def _color_pixels(image: np.ndarray) -> dict[str, int]:
    """Pixels of each blob color (by hue, so that shading does not matter)."""
    r, g, b = (image[..., k].astype(float) for k in range(3))
    return {"blue": int(np.sum((b > 100) & (b > 2 * r) & (b > 1.5 * g))),
            "green": int(np.sum((g > 80) & (g > 2 * r) & (g > 2 * b))),
            "red": int(np.sum((r > 100) & (r > 3 * g) & (r > 3 * b))),
            "yellow": int(np.sum((r > 100) & (g > 90) & (b < 0.4 * g) & (b < 0.4 * r)))}


@pytest.fixture(scope="module")
def camera_env():
    return scripted_env("perfect")


@pytest.mark.parametrize("distance", [0.3, 0.8, 1.5])
def test_onboard_camera_sees_the_face_it_faces(camera_env, distance):
    """A 3-DX whose camera faces each blob of the box from ``distance`` [m] sees the blob's color and no color
    that only other faces carry (with the near plane at 1.3 m it saw the far face through the box)."""
    task, physics = camera_env.task, camera_env.physics
    camera = task.robots[1].mjcf_model.find("camera", "onboard")
    camera_x = float(camera.pos[0])  # ahead of the robot frame's origin, on its axis
    for blob in BOX_BLOBS:
        nx, ny = _NORMALS[blob.face]
        robots = list(PARKED)
        robots[1] = (blob.center[0] + nx * (distance + camera_x), blob.center[1] + ny * (distance + camera_x),
                     math.atan2(-ny, -nx))
        task.place(physics, box=(0.0, 0.0, 0.0), robots=robots, obstacles=[], goal=(3.0, 3.0))
        seen = _color_pixels(physics.render(height=120, width=160, camera_id=camera.full_identifier))
        own = {b.color for b in BOX_BLOBS if b.face == blob.face}
        assert seen[blob.color] >= _MIN_PIXELS, (blob, distance, seen)
        for color in set(_COLORS) - own:
            assert seen[color] < _MIN_PIXELS / 10, (blob, distance, color, seen)


def test_overhead_and_tracking_cameras_see_the_whole_arena():
    """Every corner of the arena (floor and wall tops) lies between the clip planes of the overhead and
    tracking cameras, and within the overhead camera's field of view."""
    env = scripted_env("perfect")
    m, d = env.physics.model, env.physics.data
    half = env.task.config.definition.arena_size / 2 + 0.1  # the walls' outer faces
    corners = np.array([(sx * half, sy * half, z) for sx in (-1, 1) for sy in (-1, 1) for z in (0.0, 0.5)])
    near, far = m.vis.map.znear * m.stat.extent, m.vis.map.zfar * m.stat.extent
    assert near <= 0.01
    for name in ("overhead", "tracking"):
        cam = env.task.arena.mjcf_model.find("camera", name).full_identifier
        cid = m.camera(cam).id
        rot, pos = d.cam_xmat[cid].reshape(3, 3), d.cam_xpos[cid]
        local = (corners - pos) @ rot  # camera frame: it looks along -z
        depth = -local[:, 2]
        assert np.all((depth > near) & (depth < far)), (name, depth, near, far)
        if name == "overhead":
            tan = math.tan(math.radians(m.cam_fovy[cid]) / 2)
            assert np.all(np.abs(local[:, 1] / depth) <= tan)
            assert np.all(np.abs(local[:, 0] / depth) <= tan * 4 / 3)
        image = env.physics.render(height=120, width=160, camera_id=cam)
        assert image.std() > 5.0  # not blank
