"""The walled arena: floor, walls, the goal marker (a mocap body) and the overhead and tracking cameras.

The floor's collision geom moves to geom group 4 so that range finders (which see group 3 only) never return
the floor; the change is invisible in renders.
"""

from __future__ import annotations

from pathlib import Path

from dm_control import composer

from tasks.mujoco.entities.loading import load_model

__all__ = ["Arena", "FLOOR_RAY_HIDDEN_GROUP"]

#: Geom group the floor's collision geom is moved to so that rays skip it.
FLOOR_RAY_HIDDEN_GROUP = 4


class Arena(composer.Entity):
    """The walled arena with the floor, the goal marker (a mocap body) and the overhead/tracking cameras."""

    def _build(self, xml_path: str | Path | None = None):
        self._mjcf_root = load_model("arena", xml_path)
        self._floor = self._mjcf_root.find("geom", "floor")
        self._floor.group = FLOOR_RAY_HIDDEN_GROUP
        self._goal = self._mjcf_root.find("body", "goal")
        self._walls = [self._mjcf_root.find("geom", f"wall_{s}") for s in ("px", "nx", "py", "ny")]

    @property
    def mjcf_model(self):
        return self._mjcf_root

    @property
    def floor(self):
        return self._floor

    @property
    def goal(self):
        return self._goal

    @property
    def walls(self):
        return self._walls

    def add_free_entity(self, entity: composer.Entity):
        """Attach ``entity`` through a frame with a free joint; return the frame."""
        frame = self.attach(entity)
        frame.add("freejoint")
        return frame


    def set_clip_planes(self, extent: float, near: float, far: float) -> None:
        """Set the model's extent and the cameras' clip planes deliberately.

        MuJoCo's clip planes are ``znear`` and ``zfar`` times the model's extent, which the compiler would
        otherwise take from everything in the model, the parked obstacles 40 m away included (an extent of
        about 130 m: a near plane at 1.3 m, through which an onboard camera sees the far side of the box).

        Args:
            extent: The model's extent [m] (the arena's half diagonal is a good choice).
            near: Near clip distance of every camera [m].
            far: Far clip distance of every camera [m].
        """
        self._mjcf_root.statistic.extent = extent
        self._mjcf_root.statistic.center = (0.0, 0.0, 0.0)
        self._mjcf_root.visual.map.znear = near / extent
        self._mjcf_root.visual.map.zfar = far / extent
