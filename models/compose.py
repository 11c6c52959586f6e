"""Composes several models into one world with `mujoco.MjSpec`, for calibration, tests and benchmarks.

The dm_control composer task builds its own world; this module is the lightweight equivalent for scripts that
only need physics. Every attached model gets the prefix `<label>/`, as dm_control's attach would give it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco

from models import model_path


@dataclass(frozen=True)
class Placement:
    """Where to put one model in the world.

    Attributes:
        name: a model name accepted by `models.model_path` ("pioneer3dx", "box", ...).
        x: position of the model's origin [m].
        y: position of the model's origin [m].
        yaw: heading about +z [rad].
        label: prefix of the attached names (`<label>/...`); defaults to `<name><index>`.
    """

    name: str
    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    label: str | None = None


def yaw_quat(yaw: float) -> list[float]:
    """Quaternion (w, x, y, z) of a rotation by `yaw` [rad] about +z."""
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


def compose(placements: list[Placement], base: str = "arena") -> mujoco.MjSpec:
    """A spec of `base` (the arena by default) with each placement attached at its pose.

    Args:
        placements: models to attach, in order.
        base: the model the others are attached to; its options and floor are the world's.

    Returns:
        The spec; call `.compile()` for an `MjModel`. Labels are `placement.label` or `<name><index>`.
    """
    spec = mujoco.MjSpec.from_file(str(model_path(base)))
    for i, place in enumerate(placements):
        child = mujoco.MjSpec.from_file(str(model_path(place.name)))
        frame = spec.worldbody.add_frame(pos=[place.x, place.y, 0.0], quat=yaw_quat(place.yaw))
        frame.attach_body(child.worldbody.first_body(), f"{place.label or f'{place.name}{i}'}/", "")
    return spec
