"""Static obstacles without blobs: a bin (cylinder) or a crate (box).

Obstacles are attached without joints (static bodies), and moved between episodes through ``model.body_pos``
of their attachment frames, so that no episode recompiles the model.
"""

from __future__ import annotations

import math
from pathlib import Path

from dm_control import composer

from sqkf.errors import ConfigError
from tasks.mujoco.entities.loading import load_model

__all__ = ["Obstacle"]


class Obstacle(composer.Entity):
    """A static obstacle without blobs: ``kind`` is "bin" (a cylinder) or "crate" (a box)."""

    KINDS = ("bin", "crate")

    def _build(self, kind: str, name: str, xml_path: str | Path | None = None):
        if kind not in self.KINDS:
            raise ConfigError(f"unknown obstacle kind {kind!r}; accepted: {', '.join(self.KINDS)}")
        self.kind = kind
        self._mjcf_root = load_model(kind, xml_path)
        self._mjcf_root.model = name
        self._geom = self._mjcf_root.find("geom", f"{kind}_geom")

    @property
    def mjcf_model(self):
        return self._mjcf_root

    @property
    def geom(self):
        return self._geom

    @property
    def footprint_radius(self) -> float:
        """Radius of the obstacle's circumscribed circle in the floor plane [m]."""
        if self.kind == "bin":
            return float(self._geom.size[0])
        return float(math.hypot(self._geom.size[0], self._geom.size[1]))


