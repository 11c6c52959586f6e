"""Composer entities built from the MJCF in ``models/``: the arena, the box, the obstacles and the Pioneers,
and the robots' observables."""

from tasks.mujoco.entities.arena import FLOOR_RAY_HIDDEN_GROUP, Arena
from tasks.mujoco.entities.box import Box
from tasks.mujoco.entities.loading import load_model
from tasks.mujoco.entities.observables import PRIVILEGED, RobotObservables
from tasks.mujoco.entities.obstacles import Obstacle
from tasks.mujoco.entities.robot import RAY_GROUP, ROBOT_CLASSES, Pioneer3AT, Pioneer3DX, Robot, RobotReadings

__all__ = [
    "Arena",
    "Box",
    "FLOOR_RAY_HIDDEN_GROUP",
    "Obstacle",
    "PRIVILEGED",
    "Pioneer3AT",
    "Pioneer3DX",
    "RAY_GROUP",
    "ROBOT_CLASSES",
    "Robot",
    "RobotObservables",
    "RobotReadings",
    "load_model",
]
