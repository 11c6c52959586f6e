"""Push: a robot drives into its face for a set duration at a set speed, following the face, then stops.

The heading is the one the robot had when its push began (from its own pose estimate), held with a small
proportional correction, so a robot that meets the face slightly askew does not swing the box further.
While the robot's laser sees the face, the held heading follows it (``track``): the robot stays square to a
box that turns under the push, and, where a corner shows how far it has slid along the face, it steers back
toward its pushing location by at most ``max_steer``. Holding one world heading instead lets a turning box
slide the robot along its face, off its location and into a peer or round a corner (measured: 0.68 m in one
4 s push of three robots).

A pusher cannot always keep its place: a differential-drive robot pressed against a face that the others
shove along it can only follow the face as fast as ``tan(steer)`` times the face's normal speed (and its flat
bumper pressed on the face holds it square whatever it steers), so a face that slides past a robot pushing it
(the squeezers of a joint action, or a pusher beside one that shoves the box along its face) takes the robot
to its corner. There the bumper meets the box's edge off-centre, the robot turns round the corner (measured:
up to 68° to the face within one push) and drives into the peer on the next face.

With ``guard`` (``ExecutorConfig.push_guard``, off by default) the push ends early for a robot that has lost
its face (``lost``): whose laser shows, on one side of its centre line, less face than ``min_room`` plus what
the face slides in ``lead`` at the rate the last scans show (the robot needs about its speed over the
deceleration limit, 1 s, to stop), that has turned more than ``max_twist`` from the face's normal, or whose
laser has not seen the face for ``blind_time``. It backs straight off by ``release`` (measured along its
heading from its pose estimates) at ``release_speed`` and stands still for the rest of the push; the step's
timing is unchanged. A robot that only stopped, its bumper still on the box, had the passing box's corner
scrape across its bumper and turn it (measured: 19° and 0.17 m off the face line within the push's last
1.6 s). The guard keeps the robots square on their faces, but the robots it stops no longer push: the box
moved about half as far per decision and the paper's experiment succeeded less often (README).
"""

from __future__ import annotations

import math

from sqkf.errors import ConfigError
from tasks.mujoco.control.maneuvers import wrap

__all__ = ["PushController"]

_RATE_WINDOW = 0.5  # the span of scans over which a face's slide rate is measured [s]
_RATE_JUMP = 0.05  # a side's room that changes more than this from one scan to the next starts its rate over [m]


class PushController:
    """One robot's push.

    Args:
        duration: How long the robot drives forward [s].
        speed: Forward speed requested [m/s].
        heading_gain: Turn rate per radian of heading error [1/s].
        lateral_gain: Steering toward the pushing location per metre slid along the face [rad/m].
        max_steer: Largest steering angle off the face's normal toward the pushing location [rad].
        min_room: Least length of face the laser must show on each side of the robot's centre line [m],
            ``lead`` ahead; with less the robot has slid to the face's end and stops.
        lead: How far ahead [s] the face's end is predicted from its slide rate.
        max_twist: Largest angle between the robot's heading and the face's normal it pushes at [rad]; a robot
            turned farther stops.
        blind_time: Longest time the robot pushes without its laser seeing the face [s].
        release: How far a robot that lost its face backs off from it [m].
        release_speed: Its speed backing off [m/s] (> 0 where ``release`` > 0).
        guard: Whether the push ends early for a robot that has lost its face; False: it drives on for the
            whole ``duration`` wherever the face goes (``lost`` stays None).
    """

    def __init__(self, duration: float = 4.0, speed: float = 0.3, heading_gain: float = 1.0,
                 lateral_gain: float = 1.5, max_steer: float = math.radians(12.0), min_room: float = 0.15,
                 lead: float = 1.0, max_twist: float = math.radians(20.0), blind_time: float = 1.0,
                 release: float = 0.1, release_speed: float = 0.2, guard: bool = True):
        for name, value in (("push duration [s]", duration), ("push speed [m/s]", speed),
                            ("push heading_gain [1/s]", heading_gain), ("push lateral_gain [rad/m]", lateral_gain),
                            ("push max_steer [rad]", max_steer), ("push min_room [m]", min_room),
                            ("push lead [s]", lead), ("push max_twist [rad]", max_twist),
                            ("push blind_time [s]", blind_time), ("push release [m]", release),
                            ("push release_speed [m/s]", release_speed)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
                raise ConfigError(f"{name} must be a finite number >= 0, got {value!r}")
        if max_twist < max_steer:
            raise ConfigError(f"push max_twist must be >= max_steer ({max_steer!r} rad), got {max_twist!r}")
        if release > 0.0 and release_speed <= 0.0:
            raise ConfigError(f"push release_speed must be > 0 [m/s] to back off {release!r} m, got {release_speed!r}")
        self.duration = float(duration)
        self.speed = float(speed)
        self.heading_gain = float(heading_gain)
        self.lateral_gain = float(lateral_gain)
        self.max_steer = float(max_steer)
        self.min_room = float(min_room)
        self.lead = float(lead)
        self.max_twist = float(max_twist)
        self.blind_time = float(blind_time)
        self.release = float(release)
        self.release_speed = float(release_speed)
        self.guard = bool(guard)
        self.heading: float | None = None
        self.elapsed = 0.0
        #: Why the push ended early ("face_end", "twist", "blind"), or None.
        self.lost: str | None = None
        self._face: float | None = None
        self._unseen = 0.0
        self._rooms: tuple = ([], [])  # per side, (time [s], room [m]) of the scans in the last _RATE_WINDOW
        self._front: float | None = None  # the farthest the robot has stood along its heading since it lost the face

    @property
    def pushing(self) -> bool:
        """Started and not yet over."""
        return self.heading is not None and self.elapsed < self.duration - 1e-9

    @property
    def done(self) -> bool:
        return self.heading is not None and self.elapsed >= self.duration - 1e-9

    def start(self, pose) -> None:
        """Begin the push from pose estimate (x, y, θ) [m, rad]."""
        self.heading = float(pose[2])
        self.elapsed = 0.0
        self.lost = None
        self._face = None
        self._unseen = 0.0
        self._rooms = ([], [])
        self._front = None

    def track(self, face_direction: float, lateral: float | None = None, room=None) -> None:
        """Follow the face the laser sees: hold ``face_direction`` (the face's inward normal in the world
        [rad]), turned toward the pushing location by ``lateral`` (its offset to the robot's left along the
        face [m]; None where no corner shows it). ``room``: the (right, left) length of face the laser shows
        on each side of the robot's centre line [m], None for a side whose corner it does not see. Ignored
        before the start, after the end and once the face is lost."""
        if not self.pushing or self.lost is not None:
            return
        self._unseen = 0.0
        self._face = float(face_direction)
        if self.guard and room is not None and self._face_ends(room):
            self.lost = "face_end"
            return
        steer = 0.0 if lateral is None else max(-self.max_steer, min(self.max_steer, self.lateral_gain * lateral))
        self.heading = wrap(float(face_direction) + steer)

    def step(self, pose, dt: float) -> tuple[float, float]:
        """The twist (v [m/s], ω [rad/s]) for the next ``dt`` [s]; (0, 0) before the start and after the end;
        once the face is lost, backing straight off by ``release``, then (0, 0)."""
        if not self.pushing:
            return 0.0, 0.0
        self.elapsed += dt
        self._unseen += dt
        if self.guard and self.lost is None:
            if self._unseen > self.blind_time + 1e-9:
                self.lost = "blind"
            elif self._face is not None and abs(wrap(self._face - float(pose[2]))) > self.max_twist:
                self.lost = "twist"
        if self.lost is not None:
            return self._release(pose)
        return self.speed, self.heading_gain * wrap(self.heading - float(pose[2]))

    def _face_ends(self, room) -> bool:
        """Whether the face ends within ``min_room`` of the robot's centre line ``lead`` ahead, from the
        (right, left) ``room`` [m] seen now and the rate each side shrank at over the last ``_RATE_WINDOW``
        (scan to scan, the corners' places jitter by centimetres). A side's history starts over where its
        room jumps by more than ``_RATE_JUMP`` from the last scan that showed it (another corner, or a
        misreading), and a side counts once two scans in a row agree on it: a single scan's corner can be a
        misreading (before ``face_ends`` crossed two adjacent laser dropouts, such a pair read as a corner a
        few centimetres beside a robot that stood on its mark)."""
        t = self.elapsed
        for k, r in enumerate(room):
            if r is None:
                continue
            seen = self._rooms[k]
            if seen and abs(seen[-1][1] - r) > _RATE_JUMP:
                seen.clear()
            seen[:] = [old for old in seen if t - old[0] <= _RATE_WINDOW + 1e-9] + [(t, float(r))]
            if len(seen) < 2:  # not yet confirmed by a second scan
                continue
            t0, r0 = seen[0]
            rate = max(0.0, (r0 - r) / (t - t0)) if t - t0 >= 0.5 * _RATE_WINDOW else 0.0
            if r - rate * self.lead < self.min_room:
                return True
        return False

    def _release(self, pose) -> tuple[float, float]:
        """Back straight off until the robot stands ``release`` behind the farthest point it reached along its
        heading since it lost the face; then stand still."""
        forward = float(pose[0]) * math.cos(self.heading) + float(pose[1]) * math.sin(self.heading)
        self._front = forward if self._front is None else max(self._front, forward)
        if self._front - forward >= self.release - 1e-9:
            return 0.0, 0.0
        return -self.release_speed, 0.0
