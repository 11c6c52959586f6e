"""Room for the robots at their pushing locations: the planar world's optional blocked-location rule.

The paper-like planar world treats the robots as points on the box's faces: a robot pushes at its chosen
location even where its body would overlap an obstacle or a wall. Real robots (and the MuJoCo world's) cannot
stand there, and the MuJoCo executor pushes from another location instead
(``tasks.mujoco.control.substitution``). Tables trained without this rule choose such locations: in the paper's
experiment under ``privileged`` state, 802 of the 1,019 decisions of planar-trained sequential Q tables had a
robot pushed from a location it had not chosen, often from the opposite face, which pressed the box onto the
obstacle it was meant to leave. With ``PlanarConfig(robot_room=True)`` the planar world applies the MuJoCo
executor's rule, so that a learner trained in it meets the blocked locations the robots meet.

**Geometry.** Robot i at location a is the rectangle outward of the face from the contact point: along the
face's outward normal from ``STANDOFF`` to ``STANDOFF + length + ROOM_DEPTH``, across it ± width / 2 (the
robot kind's overall length and width, ``models.specs``). The location has room when this rectangle keeps
``MARGIN`` from every obstacle disc and from the arena walls (the MuJoCo executor checks the robot's measured
footprint at its pushing pose and ``ROOM_DEPTH`` back from it with the same margin).

**Substitution** (as ``substitute_locations``): in robot order, a robot whose location has no room takes

1. the location it pushed at in the previous step, where no robot chose it and it has room;
2. else the free location (chosen by nobody) with room whose pushing pose (where the robot stands to push
   there) lies nearest its pushing pose at that previous one (at the chosen one in a round's first step,
   where the planar world has no previous location);

and where no location has room it does not push (``PUSHES_NOT``), its chosen location staying taken (the
MuJoCo executor keeps such a robot's choice).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from models.specs import PIONEER3AT, PIONEER3DX

__all__ = ["MARGIN", "PUSHES_NOT", "ROOM_DEPTH", "STANDOFF", "RobotRoom"]

#: Gap between the bumper and the face at the pushing pose [m] (the MuJoCo task's ``robot_standoff``).
STANDOFF = 0.05
#: How far behind the pushing pose the robot must fit too [m] (``has_room``'s ``room_depth``: the shortest
#: approach distance).
ROOM_DEPTH = 0.1
#: Least clearance of a robot with room [m] (the approach's ``dock_margin``).
MARGIN = 0.03
#: The executed "location" of a robot that found no room anywhere: it does not push in this step.
PUSHES_NOT = -1

_SIZES = {"p3at": (PIONEER3AT.length, PIONEER3AT.width), "p3dx": (PIONEER3DX.length, PIONEER3DX.width)}
#: Robot-frame x of each kind's bumper [m]: its pushing pose stands this plus ``STANDOFF`` off the face.
_FRONTS = {"p3at": PIONEER3AT.front_x, "p3dx": PIONEER3DX.front_x}


class RobotRoom:
    """Which pushing locations have room for each robot, and the substitution of those that have none.

    Args:
        locations: The task's pushing locations (``BoxPushingTask.pushing_locations``).
        robot_kinds: The kind of each robot ("p3at" or "p3dx").
        arena_half: Half the arena's side [m]; the walls run at x, y = ±arena_half.
        box_radius: Radius of the box's circumscribed circle [m].
    """

    def __init__(self, locations, robot_kinds: Sequence[str], arena_half: float, box_radius: float) -> None:
        self._locations = tuple((loc.contact, (-loc.normal[0], -loc.normal[1])) for loc in locations)
        self._n_locations = len(self._locations)
        self._arena_half = float(arena_half)
        # Per robot: (distance of the rectangle's centre from the contact point along the outward normal,
        # half length, half width) [m].
        self._rects = []
        for kind in robot_kinds:
            length, width = _SIZES[kind]
            half = (length + ROOM_DEPTH) / 2
            self._rects.append((STANDOFF + half, half, width / 2))
        # Per robot, per location: the robot's position at its pushing pose, box frame [m] (the executor ranks
        # the free locations by the distance between pushing poses).
        self._stands = tuple(
            tuple((px + ux * (STANDOFF + _FRONTS[kind]), py + uy * (STANDOFF + _FRONTS[kind]))
                  for (px, py), (ux, uy) in self._locations)
            for kind in robot_kinds)
        #: Farthest any robot's rectangle reaches from the box centre, with the margin [m].
        self.reach = box_radius + max(STANDOFF + 2 * r[1] for r in self._rects) + MARGIN

    def has_room(self, robot: int, location: int, pose, discs) -> bool:
        """Whether robot ``robot`` fits at ``location`` of the box at ``pose`` (x, y, yaw) among ``discs``
        ((x, y, r) obstacles) and the walls, with ``MARGIN`` to spare."""
        (px, py), (ux, uy) = self._locations[location]
        centre, hl, hw = self._rects[robot]
        bx, by, yaw = pose
        c, s = math.cos(yaw), math.sin(yaw)
        wx, wy = c * ux - s * uy, s * ux + c * uy  # outward normal, world frame
        cx = bx + c * px - s * py + wx * centre
        cy = by + s * px + c * py + wy * centre
        limit = self._arena_half - MARGIN
        ex, ey = abs(wx) * hl + abs(wy) * hw, abs(wy) * hl + abs(wx) * hw  # the rectangle's half extents on x, y
        if abs(cx) + ex > limit or abs(cy) + ey > limit:
            return False
        for ox, oy, r in discs:
            dx, dy = ox - cx, oy - cy
            along = abs(dx * wx + dy * wy) - hl
            across = abs(-dx * wy + dy * wx) - hw
            gap = math.hypot(max(along, 0.0), max(across, 0.0)) - r if along > 0.0 or across > 0.0 else -r
            if gap < MARGIN:
                return False
        return True

    def substitute(self, chosen: tuple[int, ...], previous: tuple[int, ...] | None, pose, discs
                   ) -> tuple[tuple[int, ...], tuple[bool, ...]]:
        """The locations the robots push at (``PUSHES_NOT`` for a robot with no room anywhere) and which of
        them differ from ``chosen``; ``previous`` is each robot's location in the last step (None at a
        round's start)."""
        out = list(chosen)
        changed = [False] * len(out)
        for i, a in enumerate(chosen):
            if self.has_room(i, a, pose, discs):
                continue
            taken = set(out) | {chosen[j] for j in range(i) if out[j] == PUSHES_NOT}
            free = [loc for loc in range(self._n_locations) if loc not in taken]
            here = previous[i] if previous is not None else a
            stands = self._stands[i]
            ref = stands[here] if 0 <= here < self._n_locations else stands[a]
            free.sort(key=lambda loc: (loc != here, math.hypot(stands[loc][0] - ref[0], stands[loc][1] - ref[1])))
            out[i], changed[i] = PUSHES_NOT, True
            for loc in free:
                if self.has_room(i, loc, pose, discs):
                    out[i] = loc
                    break
        return tuple(out), tuple(changed)
