"""Perception: what the robots make of their sensors, never the simulator's ground truth.

``camera`` renders a robot's onboard camera, ``blobs`` finds the box's colored blobs in the image, ``laser_lines``
splits a laser scan into straight segments, ``faces`` tells which box face a segment is from its blob pattern
(``models.specs.BOX_BLOBS``), ``box_estimate`` gives one robot's box pose estimate, ``perceiver`` runs these for
one robot, ``fusion`` merges the team's shared estimates, and ``state_source`` turns them into the decision
level's world state.
"""
