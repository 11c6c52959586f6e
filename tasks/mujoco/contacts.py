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
        g1, g2 = d.contact.geom1[:n], d.contact.geom2[:n]
        keep = self._relevant[g1] & self._relevant[g2]
        if not keep.any():
            # Nothing touches: every robot is clear of the box and of each peer, and nothing is added.
            contacts._clear_of_box[:] = True
            contacts._pair_clear[:] = True
            return
        touching_box = np.zeros(self.n, dtype=bool)
        touching_pairs = np.zeros((self.n, self.n), dtype=bool)
        g1, g2 = g1[keep], g2[keep]
        if len(g1):
            box1, box2 = self.is_box[g1], self.is_box[g2]
            obs1, obs2 = self.is_obstacle[g1], self.is_obstacle[g2]
            wall1, wall2 = self.is_wall[g1], self.is_wall[g2]
            contacts.box_obstacle |= bool(np.any((box1 & obs2) | (box2 & obs1)))
            contacts.box_wall |= bool(np.any((box1 & wall2) | (box2 & wall1)))
            o1, o2 = self.owner[g1], self.owner[g2]
            pushing = np.asarray(pushing, dtype=bool)
            both = (o1 >= 0) & (o2 >= 0) & (o1 != o2)
            pushed = both.copy()
            pushed[both] = pushing[o1[both]] & pushing[o2[both]]
            approach = both & ~pushed
            touching_pairs[o1[both], o2[both]] = True
            touching_pairs[o2[both], o1[both]] = True
            approach[approach] = contacts._pair_clear[o1[approach], o2[approach]]
            for kind, mask in ((contacts.robot_robot, approach), (contacts.push_robot_robot, pushed)):
                kind[o1[mask]] = True
                kind[o2[mask]] = True
            for own, other_box, other_obs in ((o1, box2, obs2), (o2, box1, obs1)):  # robot–box, robot–obstacle
                mine = own >= 0
                touching_box[own[mine & other_box]] = True
                contacts.robot_obstacle[own[mine & other_obs]] = True
        newly = touching_box & contacts._clear_of_box & ~np.asarray(pushing, dtype=bool)
        contacts.robot_box |= newly
        contacts._clear_of_box |= ~touching_box
        contacts._pair_clear |= ~touching_pairs
