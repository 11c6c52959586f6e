"""Who touches what during a decision step of the MuJoCo world, read from MuJoCo's contact list.

The decision-level world reads ``physics.data.contact`` once per control step (after the step's last
physics substep), not per substep: a per-substep hook would disable the environment's batched stepping
(``environment.BoxPushingEnvironment``) and cost more than the physics. A contact shorter than one control
step (0.1 s) can be missed; pushes and collisions of a 12 kg box last longer than that.

The counts serve two purposes: the box's collision with an obstacle or a wall enters the global reward
(``tasks.reward``); the robots' contacts during the approach (robot–robot, robot–box before pushing,
robot–obstacle) are for analysis only.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["ContactClassifier", "StepContacts"]


class StepContacts:
    """Contacts seen during one decision step (per robot where it is an array).

    Attributes:
        box_obstacle: The box touched an obstacle.
        box_wall: The box touched a wall.
        robot_robot: (n,) robot i touched a peer while one of the two had not begun its push, after the two
            had been clear of each other in this step (two robots that a push left side by side, touching,
            are not counted until they have parted).
        push_robot_robot: (n,) robot i touched a peer while both pushed (the box turned them together).
        robot_box: (n,) robot i touched the box before its push began, after having been clear of it in
            this step (a robot still resting against the face it pushed last is not counted; the world also
            drops robots that kept their place).
        robot_obstacle: (n,) robot i touched an obstacle.
    """

    def __init__(self, n: int) -> None:
        self.box_obstacle = False
        self.box_wall = False
        self.robot_robot = np.zeros(n, dtype=bool)
        self.push_robot_robot = np.zeros(n, dtype=bool)
        self.robot_box = np.zeros(n, dtype=bool)
        self.robot_obstacle = np.zeros(n, dtype=bool)
        self._clear_of_box = np.zeros(n, dtype=bool)
        self._pair_clear = np.zeros((n, n), dtype=bool)

    @property
    def box_collision(self) -> bool:
        """The box hit an obstacle or a wall (the reward's collision term)."""
        return self.box_obstacle or self.box_wall

    def counts(self) -> dict[str, int]:
        """Robots that touched a peer, the box before pushing, an obstacle (the approach collisions), and a peer
        while both pushed (``push_robot_robot``, not an approach collision)."""
        return {"robot_robot": int(self.robot_robot.sum()), "robot_box": int(self.robot_box.sum()),
                "robot_obstacle": int(self.robot_obstacle.sum()),
                "push_robot_robot": int(self.push_robot_robot.sum())}


class ContactClassifier:
    """Maps the geoms of a compiled BoxPushing scene to robots, the box, obstacles and walls.

    Args:
        env: The MuJoCo world's environment (compiled).
    """

    def __init__(self, env) -> None:
        task, physics = env.task, env.physics
        ngeom = physics.model.ptr.ngeom
        self.n = len(task.robots)
        self.owner = np.full(ngeom, -1, dtype=np.int64)  # robot index per geom, -1 for others
        for i, rb in enumerate(task.robots):
            self.owner[np.atleast_1d(physics.bind(rb.mjcf_model.find_all("geom")).element_id)] = i
        self.is_box = np.zeros(ngeom, dtype=bool)
        self.is_box[np.atleast_1d(physics.bind(task.box.mjcf_model.find_all("geom")).element_id)] = True
        self.is_obstacle = np.zeros(ngeom, dtype=bool)
        for o in task.obstacles:
            self.is_obstacle[np.atleast_1d(physics.bind(o.mjcf_model.find_all("geom")).element_id)] = True
        self.is_wall = np.zeros(ngeom, dtype=bool)
        self.is_wall[np.atleast_1d(physics.bind(task.arena.walls).element_id)] = True
        # Every recorded contact joins two of these (a wheel on the floor joins none): the rest are skipped.
        self._relevant = (self.owner >= 0) | self.is_box | self.is_obstacle | self.is_wall

    def observe(self, physics, contacts: StepContacts, pushing) -> None:
        """Add the contacts present now to `contacts`; `pushing` (n,) bool says which robots push already."""
        d = physics.data.ptr
        n = d.ncon
        box_obstacle, box_wall = _classify(
            np.ascontiguousarray(d.contact.geom1[:n]), np.ascontiguousarray(d.contact.geom2[:n]), self._relevant,
            self.owner, self.is_box, self.is_obstacle, self.is_wall, np.asarray(pushing, dtype=bool).reshape(self.n),
            contacts.robot_robot, contacts.push_robot_robot, contacts.robot_box, contacts.robot_obstacle,
            contacts._clear_of_box, contacts._pair_clear)
        contacts.box_obstacle |= box_obstacle
        contacts.box_wall |= box_wall


@njit(cache=True)
def _classify(g1, g2, relevant, owner, is_box, is_obstacle, is_wall, pushing, robot_robot, push_robot_robot,
              robot_box, robot_obstacle, clear_of_box, pair_clear):
    """One control step's contacts (geom pairs ``g1``, ``g2``) into the flags of ``StepContacts`` (changed in
    place; the pair and box clearances read as they stood before this step). Returns (box touched an obstacle,
    box touched a wall)."""
    n = robot_robot.shape[0]
    touching_box = np.zeros(n, dtype=np.bool_)
    touching_pairs = np.zeros((n, n), dtype=np.bool_)
    box_obstacle = box_wall = False
    for k in range(g1.shape[0]):
        a, b = g1[k], g2[k]
        if not (relevant[a] and relevant[b]):
            continue  # a wheel on the floor and the like
        box_obstacle |= (is_box[a] and is_obstacle[b]) or (is_box[b] and is_obstacle[a])
        box_wall |= (is_box[a] and is_wall[b]) or (is_box[b] and is_wall[a])
        oa, ob = owner[a], owner[b]
        if oa >= 0 and ob >= 0 and oa != ob:
            touching_pairs[oa, ob] = touching_pairs[ob, oa] = True
            if pushing[oa] and pushing[ob]:
                push_robot_robot[oa] = push_robot_robot[ob] = True
            elif pair_clear[oa, ob]:
                robot_robot[oa] = robot_robot[ob] = True
        for own, other in ((oa, b), (ob, a)):  # robot–box, robot–obstacle
            if own >= 0:
                touching_box[own] |= is_box[other]
                robot_obstacle[own] |= is_obstacle[other]
    for i in range(n):
        robot_box[i] |= touching_box[i] and clear_of_box[i] and not pushing[i]
        clear_of_box[i] |= not touching_box[i]
        for j in range(n):
            pair_clear[i, j] |= not touching_pairs[i, j]
    return box_obstacle, box_wall
