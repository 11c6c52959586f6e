"""The planar world: fast quasi-static 2-D box pushing (the paper's training simulator)."""

from tasks.planar.config import PlanarConfig
from tasks.planar.layout import Layout, sample_layout
from tasks.planar.world import PlanarWorld

__all__ = ["Layout", "PlanarConfig", "PlanarWorld", "sample_layout"]
