"""The planar world: fast quasi-static 2-D box pushing (the paper's training simulator)."""

from tasks.layout import Layout, Obstacle, sample_layout
from tasks.planar.config import PlanarConfig
from tasks.planar.world import PlanarWorld

__all__ = ["Layout", "Obstacle", "PlanarConfig", "PlanarWorld", "sample_layout"]
