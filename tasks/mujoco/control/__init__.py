"""Low-level drive controllers of the MuJoCo world: what carries out one decision step.

``wheel_velocity`` turns body twists into wheel commands, ``planner`` finds collision-free paths around the
box, ``approach`` drives each robot whose pushing location changed to its face and docks it,
``synchronization`` starts the pushes together, ``push`` drives into the face, and ``executor`` runs one
decision step (approach, synchronization, push) through the dm_env interface.
"""
