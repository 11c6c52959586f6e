"""Perception (to come): what the robots make of their sensors. The camera's blob detection (which box face a
robot sees, from ``models.specs.BOX_BLOBS``), obstacles from laser scans, the box pose estimate, and the
fusion of the team's shared observations into the decision-level state. Code here reads observations only,
never the simulator's ground truth."""
