"""Offscreen rendering of one robot's onboard camera, with its pinhole geometry.

One :class:`OnboardCamera` owns one ``mujoco.Renderer`` (one OpenGL context) for its camera and keeps it for
its whole life: contexts are never rebuilt per frame. Shadows, reflections and the skybox are off unless
asked for (software rendering pays heavily for them), and so is multisampling: with the model's 4
offscreen samples a 320 × 240 frame took 33 ms under Mesa's software renderer, without them 19 ms (shadows
and reflections off in both; the shared 2-core development machine), and samples only smooth the blobs'
edges, which a centroid does not need (the renderer's context is created with ``offsamples`` = ``multisamples``;
the model's own setting is restored at once).

Default resolution: 160 × 120, a quarter of the observable's 320 × 240, at the published VC-C4's 4:3, chosen
for speed (``analysis.benchmarks.perception``); the detector test measures the accuracy at both
(``test_full_resolution_is_as_accurate``). The field of view is the model's (the VC-C4's
47.5° horizontal at its widest zoom). Headless rendering uses ``MUJOCO_GL=egl``, which ``models`` sets
when no display is present.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np

from sqkf.errors import ConfigError
from tasks.mujoco.validation import check_bool, check_integer

__all__ = ["CameraConfig", "CameraModel", "OnboardCamera"]


@dataclass(frozen=True)
class CameraConfig:
    """Rendering settings of the onboard cameras.

    Attributes:
        width: Image width [px].
        height: Image height [px].
        shadows: Render shadows.
        reflections: Render reflections.
        skybox: Render the skybox (off: the sky is black, which is no blob color).
        multisamples: Offscreen multisampling samples (0: none).
    """

    width: int = 160
    height: int = 120
    shadows: bool = False
    reflections: bool = False
    skybox: bool = False
    multisamples: int = 0

    def __post_init__(self) -> None:
        check_integer("width", self.width, 8)
        check_integer("height", self.height, 8)
        check_integer("multisamples", self.multisamples, 0)
        for name in ("shadows", "reflections", "skybox"):
            check_bool(name, getattr(self, name))


class CameraModel(NamedTuple):
    """Pinhole model of an onboard camera, with its pose in the robot frame (x forward, y left, z up).

    Attributes:
        focal: Focal length [px] (square pixels).
        width: Image width [px].
        height: Image height [px].
        position: (3,) camera centre in the robot frame [m].
        rotation: (3, 3) camera-to-robot rotation; MuJoCo cameras look along their −z, x right, y up.
    """

    focal: float
    width: int
    height: int
    position: np.ndarray
    rotation: np.ndarray

    def rays(self, uv: np.ndarray) -> np.ndarray:
        """Unit ray directions (n, 3) in the robot frame through pixel positions ``uv`` (n, 2) (u right,
        v down, pixel centres at +0.5) [px]."""
        uv = np.atleast_2d(np.asarray(uv, dtype=float))
        cam = np.stack([uv[:, 0] - self.width / 2, self.height / 2 - uv[:, 1], np.full(len(uv), -self.focal)], 1)
        rays = cam @ self.rotation.T
        return rays / np.linalg.norm(rays, axis=1, keepdims=True)

    def ray(self, u: float, v: float) -> tuple[float, float, float]:
        """``rays`` for one pixel position, in plain floats (a few blobs cost less so than as arrays)."""
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = self.rotation.tolist()
        x, y, z = u - self.width / 2, self.height / 2 - v, -self.focal
        rx, ry, rz = r00 * x + r01 * y + r02 * z, r10 * x + r11 * y + r12 * z, r20 * x + r21 * y + r22 * z
        norm = math.sqrt(rx * rx + ry * ry + rz * rz)
        return rx / norm, ry / norm, rz / norm

    def project_point(self, x: float, y: float, z: float) -> tuple[float, float, float, float]:
        """``project`` for one robot-frame point [m], in plain floats: (u [px], v [px], depth along the
        optical axis [m], distance from the camera centre [m]); u and v are nan behind the camera."""
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = self.rotation.tolist()
        cx, cy, cz = self.position.tolist()
        dx, dy, dz = x - cx, y - cy, z - cz
        depth = -(dx * r02 + dy * r12 + dz * r22)
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        if depth <= 1e-6:
            return math.nan, math.nan, depth, dist
        return (self.width / 2 + self.focal * (dx * r00 + dy * r10 + dz * r20) / depth,
                self.height / 2 - self.focal * (dx * r01 + dy * r11 + dz * r21) / depth, depth, dist)

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixel positions (n, 2) [px] of robot-frame points (n, 3) [m], and whether each lies in front of
        the camera (n,)."""
        cam = (np.atleast_2d(points) - self.position) @ self.rotation  # robot -> camera frame
        depth = -cam[:, 2]
        ahead = depth > 1e-6
        safe = np.where(ahead, depth, 1.0)
        uv = np.stack([self.width / 2 + self.focal * cam[:, 0] / safe,
                       self.height / 2 - self.focal * cam[:, 1] / safe], 1)
        return uv, ahead


class OnboardCamera:
    """One robot's onboard camera, rendered offscreen by a renderer of its own.

    Args:
        model: The compiled ``mujoco.MjModel``.
        data: The ``mujoco.MjData`` it renders (its camera and root body poses are read at construction
            to fix the camera's pose in the robot frame: the camera is rigidly mounted).
        camera: The camera's full name (e.g. ``"p3dx_1/onboard"``).
        root_body: Id of the robot's root body (its frame is the robot frame).
        config: Rendering settings.

    Raises:
        ConfigError: an unknown camera name, or an image larger than the model's offscreen buffer.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, camera: str, root_body: int,
                 config: CameraConfig = CameraConfig()):
        cam_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if cam_id < 0:
            names = [model.camera(i).name for i in range(model.ncam)]
            raise ConfigError(f"unknown camera {camera!r}; the model has {names}")
        buf = model.vis.global_
        if config.width > buf.offwidth or config.height > buf.offheight:
            raise ConfigError(f"camera image {config.width}x{config.height} exceeds the model's offscreen buffer "
                              f"{buf.offwidth}x{buf.offheight}; choose at most that")
        self.name = camera
        self.config = config
        self._cam_id = cam_id
        samples = int(model.vis.quality.offsamples)
        model.vis.quality.offsamples = config.multisamples
        try:
            self._renderer = mujoco.Renderer(model, config.height, config.width)
        finally:
            model.vis.quality.offsamples = samples
        flags = self._renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = int(config.shadows)
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = int(config.reflections)
        flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = int(config.skybox)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_camlight(model, data)
        root_rot = data.xmat[root_body].reshape(3, 3)
        position = root_rot.T @ (data.cam_xpos[cam_id] - data.xpos[root_body])
        rotation = root_rot.T @ data.cam_xmat[cam_id].reshape(3, 3)
        focal = 0.5 * config.height / math.tan(math.radians(float(model.cam_fovy[cam_id])) / 2)
        #: The camera's pinhole model in the robot frame.
        self.model = CameraModel(focal, config.width, config.height, position, rotation)

    def render(self, data: mujoco.MjData) -> np.ndarray:
        """The camera's RGB image now, (height, width, 3) uint8, row 0 at the top."""
        self._renderer.update_scene(data, camera=self._cam_id)
        return self._renderer.render()

    def close(self) -> None:
        """Free the renderer's context."""
        self._renderer.close()
