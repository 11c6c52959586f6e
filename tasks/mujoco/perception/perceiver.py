"""One robot's perception: its onboard camera's render, the blobs in it, and the box estimate with its laser.

A :class:`RobotPerceiver` is built once per robot after the model is compiled; it keeps the robot's
camera renderer and the fixed geometry of its camera and laser mounts (read from the model's poses once:
the mounts are rigid). Each ``observe`` renders one image and reads the laser ranges it is given, the
robot's own (noisy) scan; no ground truth enters.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np

from tasks.mujoco.perception.blobs import BlobThresholds, detect_blobs
from tasks.mujoco.perception.box_estimate import BoxObservation, EstimateConfig, estimate_box
from tasks.mujoco.perception.camera import CameraConfig, OnboardCamera
from tasks.mujoco.perception.laser_lines import LaserModel

__all__ = ["RobotPerceiver", "Timing"]


class Timing(NamedTuple):
    """Wall-clock cost of one ``observe`` [s]: the render, the blob detection and the box estimate."""

    render: float
    blobs: float
    estimate: float

    @property
    def detect(self) -> float:
        """The blob detection and the box estimate together [s]."""
        return self.blobs + self.estimate


class RobotPerceiver:
    """The camera and laser perception of one robot.

    Args:
        robot: The ``entities.Robot`` (bound to ``physics``).
        physics: The compiled physics.
        camera: Rendering settings (default ``CameraConfig()``).
        thresholds: Blob segmentation thresholds (default ``BlobThresholds()``).
        estimate: Box estimate settings (default ``EstimateConfig()``).
    """

    def __init__(self, robot, physics, camera: CameraConfig | None = None,
                 thresholds: BlobThresholds | None = None, estimate: EstimateConfig | None = None):
        camera = camera or CameraConfig()
        m, d = physics.model.ptr, physics.data.ptr
        root = int(robot.root_body_id)
        cam_name = robot.mjcf_model.find("camera", "onboard").full_identifier
        self.name = robot.name
        self.camera = OnboardCamera(m, d, cam_name, root, camera)
        site = int(physics.bind(robot.mjcf_model.find("site", "laser")).element_id)
        self.laser = LaserModel.from_site(d, site, root, robot.sensing.laser_beams, robot.sensing.laser_max_range)
        #: Height of the floor in the robot frame [m] (the frame's origin height, negated).
        self.floor_height = -float(d.xpos[root, 2])
        self.thresholds = thresholds or BlobThresholds()
        self.estimate_config = estimate or EstimateConfig()
        #: The last image rendered, (h, w, 3) uint8.
        self.image = np.zeros((camera.height, camera.width, 3), dtype=np.uint8)
        self.timing = Timing(0.0, 0.0, 0.0)

    def observe(self, data, ranges: np.ndarray) -> BoxObservation:
        """Render the camera, detect the blobs and estimate the box in the robot frame.

        Args:
            data: The ``mujoco.MjData`` to render.
            ranges: (n_beams,) the robot's laser ranges [m].
        """
        t0 = time.perf_counter()
        self.image = self.camera.render(data)
        t1 = time.perf_counter()
        blobs = detect_blobs(self.image, self.thresholds)
        t2 = time.perf_counter()
        obs = estimate_box(blobs, ranges, self.camera.model, self.laser, self.floor_height, self.estimate_config)
        self.timing = Timing(t1 - t0, t2 - t1, time.perf_counter() - t2)
        return obs

    def close(self) -> None:
        """Free the camera's renderer."""
        self.camera.close()
