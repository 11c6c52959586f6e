"""The pushed box, with its colored blobs (visual only)."""

from __future__ import annotations

from pathlib import Path

from dm_control import composer

from tasks.mujoco.entities.loading import load_model, remove_root_freejoint

__all__ = ["Box"]


class Box(composer.Entity):
    """The pushed box with its colored blobs (visual only)."""

    def _build(self, xml_path: str | Path | None = None):
        self._mjcf_root = load_model("box", xml_path)
        remove_root_freejoint(self._mjcf_root)
        self._body = self._mjcf_root.find("body", "box")
        self._geom = self._mjcf_root.find("geom", "box_geom")

    @property
    def mjcf_model(self):
        return self._mjcf_root

    @property
    def body(self):
        return self._body

    @property
    def geom(self):
        return self._geom


