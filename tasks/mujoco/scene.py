"""The composed scene of the MuJoCo world: the arena with the box, the robots and the obstacle slots.

The box and the robots are attached through frames with free joints (``Arena.add_free_entity``); the
obstacles are static, one pre-built slot per kind and count, parked outside the walls
(``initializer.PARK``) until an episode places them. The model's extent and the cameras' clip planes are set
deliberately (``Arena.set_clip_planes``): the onboard cameras render from 1 cm, and the overhead and tracking
cameras see the whole arena. The tracking camera follows the box.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from tasks.mujoco import entities
from tasks.mujoco.initializer import PARK, PARK_STEP

__all__ = ["Scene", "build_scene"]

_NEAR_CLIP = 0.01  # [m]: an onboard camera renders the box from 0.2 m
_FAR_CLIP_ARENAS = 6.0  # far clip plane, in arena sides: the overhead camera (11 m up) sees the corners


class Scene(NamedTuple):
    """The entities of the world.

    Attributes:
        arena: The arena (the root entity).
        box: The box.
        robots: The robots, in the task definition's order.
        obstacles: The obstacle slots, all bins first, then all crates.
        obstacle_frames: The obstacles' attachment frames (moved through ``model.body_pos``).
    """

    arena: entities.Arena
    box: entities.Box
    robots: list
    obstacles: list
    obstacle_frames: list


def build_scene(config, paths: dict, message_sonar: int) -> Scene:
    """Build the scene of ``config`` (a ``MujocoTaskConfig``) from the models in ``paths`` (by model name,
    default: ``models/``); ``message_sonar`` is the length of the sonar part of a robot's messages."""
    d = config.definition
    arena = entities.Arena(xml_path=paths.get("arena"))
    arena.set_clip_planes(d.arena_size / math.sqrt(2.0), _NEAR_CLIP, _FAR_CLIP_ARENAS * d.arena_size)
    box = entities.Box(xml_path=paths.get("box"))
    arena.add_free_entity(box)
    # The arena's tracking camera follows the scene's centre of mass, which the parked obstacles pull away.
    tracking = arena.mjcf_model.find("camera", "tracking")
    if tracking is not None:
        tracking.mode = "targetbody"
        tracking.target = box.body
    n = len(d.robot_kinds)
    robots = []
    for kind, name in zip(d.robot_kinds, d.robot_names):
        cls = entities.ROBOT_CLASSES[kind]
        robot = cls(name=name, sensing=config.sensing, n_peers=n - 1, message_sonar=message_sonar,
                    xml_path=paths.get(cls.MODEL))
        arena.add_free_entity(robot)
        robots.append(robot)
    obstacles, frames = [], []
    for kind in entities.Obstacle.KINDS:
        for k in range(config.n_obstacle_slots):
            obstacle = entities.Obstacle(kind=kind, name=f"{kind}_{k}", xml_path=paths.get(kind))
            frame = arena.attach(obstacle)
            frame.pos = PARK + len(obstacles) * np.asarray(PARK_STEP)
            obstacles.append(obstacle)
            frames.append(frame)
    return Scene(arena, box, robots, obstacles, frames)
