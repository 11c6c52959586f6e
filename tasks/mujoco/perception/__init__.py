"""Perception: what the robots make of their sensors, never the simulator's ground truth.

``camera`` renders a robot's onboard camera, ``blobs`` finds the box's colored blobs in the image, ``laser_lines``
splits a laser scan into straight segments, ``faces`` tells which box face a segment is from its blob pattern
(``models.specs.BOX_BLOBS``), ``box_estimate`` gives one robot's box pose estimate, ``perceiver`` runs these for
one robot, ``tracking`` fits the team's estimate from the shared ones and the lasers' view of the known box,
``search`` drives the robots when nobody sees it, ``laser_box`` gives the box from the lasers alone (the
robots' docked start, then face tracking), ``obstacle_map`` turns the laser returns that nothing known
explains into obstacle discs, and ``state_source`` turns all this into the decision level's world state
(the ``perceived`` source; ``tasks.mujoco.state_sources`` holds the laser-only ``sensed`` one).
"""
