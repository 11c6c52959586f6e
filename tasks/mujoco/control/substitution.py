"""Substitute pushing locations: where a chosen location has no room for the robot, push from a free one.

The planar world, where the learner trained, ignores the robots' size: it lets a robot push at a face that
stands against a wall or an obstacle. In physics the robot's footprint at that pushing pose would overlap the
wall or the obstacle, so no approach can reach it (measured: most of the decision steps whose movers all gave
up in the paper's experiment). Before the approach, each robot whose chosen location leaves no room (its
footprint at the pushing pose, or on the last ``room_depth`` of the docking leg, within ``margin`` of a wall
or a known obstacle) takes instead, in this order:

1. the location it stands at now, where no robot chose it (it stays and pushes there, with no approach);
2. the free location (chosen by nobody) whose pushing pose lies nearest its own pose estimate and has room.

Where none has room it keeps its choice (the approach then gives up on it). The world reports the
substitution (``info["fell_back"]``) and the location each robot pushed at.
"""

from __future__ import annotations

import math

import numpy as np

from tasks.mujoco.control.geometry import Scene, rectangle

__all__ = ["has_room", "substitute_locations"]


def has_room(pose, footprint, scene: Scene, margin: float, room_depth: float = 0.1) -> bool:
    """Whether the footprint at pushing pose ``pose`` (x, y, yaw) and ``room_depth`` [m] back out along the face
    normal keeps ``margin`` [m] from the scene's walls and discs (0.1 m: the shortest approach distance the
    approach tries, ``ApproachConfig.approach_distances``)."""
    x, y, yaw = (float(v) for v in pose)
    back = (x - room_depth * math.cos(yaw), y - room_depth * math.sin(yaw), yaw)
    return all(scene.rectangle_clearance(rectangle(p, footprint)) >= margin for p in (pose, back))


def substitute_locations(chosen, current, poses, pushing_pose, footprints, scene: Scene, n_locations: int,
                         margin: float) -> tuple[list[int], list[bool]]:
    """The locations the robots push at, and which of them were substituted.

    Args:
        chosen: The location (0..n_locations-1) each robot chose, distinct.
        current: The location each robot stands at now (None where unknown).
        poses: (n, 3) each robot's own pose estimate.
        pushing_pose: ``pushing_pose(robot, location)`` -> (x, y, yaw) for the box estimate.
        footprints: One ``Footprint`` per robot.
        scene: Walls and known obstacles (no box, no robots).
        n_locations: Number of pushing locations.
        margin: Least clearance of a footprint that has room [m].
    """
    out = [int(a) for a in chosen]
    substituted = [False] * len(out)
    for i in range(len(out)):
        if has_room(pushing_pose(i, out[i]), footprints[i], scene, margin):
            continue
        taken = set(out)
        free = [loc for loc in range(n_locations) if loc not in taken]
        here = current[i] if current is not None else None
        ranked = sorted(free, key=lambda loc: (loc != here, float(np.hypot(*(np.asarray(pushing_pose(i, loc))[:2]
                                                                              - np.asarray(poses[i])[:2])))))
        for loc in ranked:
            if has_room(pushing_pose(i, loc), footprints[i], scene, margin):
                out[i], substituted[i] = loc, True
                break
    return out, substituted
