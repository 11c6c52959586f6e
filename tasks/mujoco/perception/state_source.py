"""The ``perceived`` world-state source: the box pose from the robots' cameras and lasers, obstacles from
the laser returns that neither the perceived box, a peer nor a wall explains.

Interface (``tasks.mujoco.state_sources.WorldStateSource``): ``reset()`` after each ``env.reset()``,
``observe(observation, corrections)`` after each control step (``corrections``: the drive controllers'
shifts of the robots' position estimates from relocalizing at their faces, applied to the poses used),
``box_pose()`` (3,) and ``obstacles()`` (k, 3) discs (x [m], y [m], radius [m]), all in the world frame.

- **Box.** A round starts as the ``sensed`` source's does: the robots' docked start, confirmed by their
  lasers (``laser_box``), gives the first estimate. ``box_pose()`` perceives when the simulation time
  moved since the last perception (so once per decision, and between decisions every ``refresh`` of
  simulated time): each robot renders its onboard camera, detects the blobs and estimates the box with
  its own laser scan (``perceiver.RobotPerceiver``), puts the estimate into the world frame from its
  dead-reckoned pose and shares it. Every robot's laser measures the faces of the last team estimate that
  it finds (``tracking``), which is all a robot too close to see the blobs (docked, pushing) has. The
  team's estimate is the least-squares fit of both, with the last estimate as a weak prior; where the
  lasers found faces, a shared estimate outside half the tracking gates of the last one is left out (one
  robot's localization error: its wheels slip while it pushes). When nobody sees or
  tracks the box, the last team estimate stands; when the box was never seen this round (the robots did
  not start docked), the robots search (``search``, bounded by ``SearchConfig.max_time``) and, failing
  that, ``BoxNotFoundError`` is raised: the round fails.
- **Obstacles.** As the ``sensed`` source (``obstacle_map``), with the perceived box.

Only the robots' observations (laser, pose estimate, peers' shared poses) and renders of their cameras
enter; the simulator's ground truth does not.
"""

from __future__ import annotations

import math

import numpy as np

from tasks.mujoco.perception.box_estimate import BoxObservation, to_world, wrap
from tasks.mujoco.perception.camera import CameraConfig
from tasks.mujoco.perception.perceiver import RobotPerceiver
from tasks.mujoco.perception.search import SearchConfig, search_command
from tasks.mujoco.perception.tracking import TrackingConfig, fit_box, track_faces
from tasks.mujoco.state_sources import SensedState
from tasks.mujoco.validation import check_number

__all__ = ["BoxNotFoundError", "PerceivedState"]


class BoxNotFoundError(RuntimeError):
    """The robots have no estimate of the box: nobody saw it within the search's time bound (``perceived``),
    or no robot's laser confirmed its docked start (``sensed``). The round fails: whoever runs rounds
    (the decision world's caller) catches it and ends the round as failed."""


class PerceivedState(SensedState):
    """Box pose from camera blobs and laser lines, obstacles from the unexplained laser returns.

    Args:
        env: The MuJoCo world's environment (compiled).
        camera: Rendering settings (default ``CameraConfig()``).
        search: The search's settings (default ``SearchConfig()``).
        refresh: Between decisions, the robots look with their cameras again after this much simulated
            time [s].
        tracking: Laser tracking of the known box (default ``TrackingConfig()``).
        laser_refresh: Between decisions, the lasers re-fit the box after this much simulated time, so that
            a pushed box stays tracked and its returns are told from obstacles [s].
    """

    name = "perceived"

    def __init__(self, env, camera: CameraConfig | None = None, search: SearchConfig | None = None,
                 refresh: float = 1.0, tracking: TrackingConfig | None = None, laser_refresh: float = 0.5) -> None:
        check_number("refresh", refresh, 0.0, low_open=True, unit=" [s]")
        task, physics = env.task, env.physics
        self.perceivers = [RobotPerceiver(rb, physics, camera) for rb in task.robots]
        self.search_config = search or SearchConfig()
        self.camera_refresh = float(refresh)
        super().__init__(env, tracking=tracking, refresh=laser_refresh)

    def reset(self) -> None:
        super().reset()
        #: Each robot's last observation (``box_estimate.BoxObservation``) and its world-frame estimate.
        self.views: list[BoxObservation | None] = [None] * len(self.perceivers)
        self.shared: list[np.ndarray | None] = [None] * len(self.perceivers)
        #: Simulated time the robots spent searching this round [s].
        self.search_time = 0.0
        self._perceived_at = -math.inf

    def _look(self) -> bool:
        """Between decisions: the lasers' tracking, and every ``refresh`` the cameras too."""
        if self._now() - self._perceived_at >= self.camera_refresh:
            return self.perceive()
        return super()._look()

    def perceive(self) -> bool:
        """Every robot looks now; returns whether any saw the box or tracked it with its laser (the team
        estimate is then updated, ``tracking.fit_box``)."""
        data = self.env.physics.data.ptr
        self._looked_at = self._perceived_at = self._now()
        obs = self._observation
        views, lines, own = [], [], []
        for i, perceiver in enumerate(self.perceivers):
            pose = self._pose(i)
            view = perceiver.observe(data, np.asarray(obs[i]["laser"], dtype=float))
            self.views[i] = view
            self.shared[i] = None
            if view.seen:
                self.shared[i] = to_world(view.pose, pose)
                views.append((self.shared[i], float(view.weight)))
            own.append(track_faces(list(view.segments), self._estimate, pose, self.tracking)
                       if self._estimate is not None else [])
            lines += own[-1]
        self.tracked = len(lines)
        if lines:
            # The lasers hold the box where the team had it: a camera view far from there is one robot's
            # own localization error (its wheels slip while it pushes), not the box's motion.
            views = [v for v in views if self._agrees(v[0])]
        if not views and not lines:
            return False
        self._estimate = fit_box(self._estimate, views, lines, self.tracking)
        self._align(own)
        return True

    def _agrees(self, pose: np.ndarray) -> bool:
        """Whether a shared estimate lies within half the tracking gates of the team's last estimate."""
        cfg = self.tracking
        return bool(np.hypot(*(pose[:2] - self._estimate[:2])) <= 0.5 * cfg.max_offset
                    and abs(wrap(float(pose[2] - self._estimate[2]))) <= 0.5 * cfg.max_angle)

    def search(self) -> bool:
        """Rotate, then wander, until some robot sees the box or ``max_time`` runs out; returns whether it
        was found. Steps the environment (its observations go through ``observe``)."""
        env, cfg = self.env, self.search_config
        robots = env.task.robots
        dt = float(env.control_timestep())
        elapsed = 0.0
        while elapsed < cfg.max_time:
            if self.perceive():
                return True
            for _ in range(max(1, round(0.5 / dt))):  # look every 0.5 s
                actions = [search_command(elapsed, np.asarray(o["laser"], dtype=float), rb.wheel_radius,
                                          rb.track_width, cfg) for o, rb in zip(self._observation, robots)]
                self.observe(env.step(actions).observation, self._corrections)
                elapsed += dt
                self.search_time += dt
        return self.perceive()

    def box_pose(self) -> np.ndarray:
        """The team's box estimate (x [m], y [m], yaw [rad]), perceived anew when time moved.

        Raises:
            BoxNotFoundError: the box was never seen this round and the search ran out of time.
        """
        if self._observation is None:
            raise RuntimeError("observe() the round's first observation before asking for the box pose")
        if self._now() != self._perceived_at:
            self.perceive()
        if self._estimate is None:
            if not self.search():
                raise BoxNotFoundError(f"nobody saw the box within the {self.search_config.max_time:g} s search")
        return self._estimate.copy()

    def close(self) -> None:
        """Free the cameras' renderers."""
        for perceiver in self.perceivers:
            perceiver.close()
