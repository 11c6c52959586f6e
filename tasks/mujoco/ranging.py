"""Laser and sonar range finders cast on demand with ``mujoco.mj_multiRay``.

A scan is cast only when the task asks for it (at the sensing rate), instead of as per-physics-step
``rangefinder`` sensors: hundreds of rays every physics step would dominate the step cost.

The robot's own geoms are left out of every cast. ``mj_multiRay`` takes one excluded body and a geom-group
mask; a robot is several bodies (base, wheels, caster), so during its cast the caster moves its own geoms into
a group that the mask leaves out and restores them afterwards (two small index writes into ``model.geom_group``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np

from sqkf.errors import ConfigError

__all__ = ["fan_directions", "RayCaster", "LASER_FOV", "HIDDEN_GROUP"]

#: Field of view of the SICK LMS-2xx scan on the Pioneers [rad].
LASER_FOV = math.pi

#: Geom group that no cast sees. Geoms of the casting robot sit here during its cast.
HIDDEN_GROUP = 5


def fan_directions(n: int, fov: float, center: float = 0.0) -> np.ndarray:
    """Unit vectors (n, 3) in the sensor's xy plane, spread evenly over ``fov`` [rad] around ``center`` [rad].

    Angles are measured from the sensor's x axis toward its y axis; ``n == 1`` gives the centre direction.
    """
    if n < 1:
        raise ConfigError(f"a ray fan needs at least 1 ray, got {n}")
    angles = np.array([center]) if n == 1 else center + np.linspace(-fov / 2.0, fov / 2.0, n)
    return np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=1)


class RayCaster:
    """Casts a fixed set of rays from one point of a body with a single ``mj_multiRay`` call.

    ``mj_multiRay`` casts from one origin. A laser has one origin anyway. A sonar ring has one transducer per
    site; its rays are cast from the ring's centre instead and each range is shortened by the distance
    from the centre to the transducer along the ray (``offsets``). That is exact for a ray through the
    transducer and off by less than the transducer's lateral offset otherwise, well below a sonar's
    resolution on its wide cone.

    Args:
        model: The compiled model.
        body_id: The body the sensor is mounted on.
        origin: Ray origin in the body frame (3,) [m].
        directions: Unit ray directions in the body frame (n, 3).
        offsets: Distance from the origin to each ray's sensor along the ray (n,) [m]; subtracted from
            the hit distance.
        max_range: Rays that hit nothing within this range (after the offset) read ``max_range`` [m].
        own_geom_ids: Geoms of the casting robot, hidden during the cast.
        visible_groups: Geom groups the rays can hit (collision geoms of the box, obstacles, walls and
            other robots).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        body_id: int,
        origin: np.ndarray,
        directions: np.ndarray,
        offsets: np.ndarray | None,
        max_range: float,
        own_geom_ids: Sequence[int],
        visible_groups: Sequence[int],
    ):
        if not (math.isfinite(max_range) and max_range > 0.0):
            raise ConfigError(f"range finder max_range must be a finite number > 0 [m], got {max_range!r}")
        if HIDDEN_GROUP in visible_groups:
            raise ConfigError(f"geom group {HIDDEN_GROUP} is reserved for hiding the casting robot")
        self._body = int(body_id)
        self._origin = np.asarray(origin, dtype=float)
        self._directions = np.ascontiguousarray(directions, dtype=float)  # (n, 3), body frame
        self.n_rays = self._directions.shape[0]
        self._offsets = np.zeros(self.n_rays) if offsets is None else np.asarray(offsets, dtype=float)
        self.max_range = float(max_range)
        self._cutoff = self.max_range + max(0.0, float(self._offsets.max(initial=0.0)))
        self._own = np.asarray(own_geom_ids, dtype=int)
        self._own_groups = model.geom_group[self._own].copy()
        self._geomgroup = np.zeros(6, dtype=np.uint8)
        self._geomgroup[list(visible_groups)] = 1
        self._vec = np.zeros((self.n_rays, 3))
        self._dist = np.zeros(self.n_rays)
        self.geom_ids = np.zeros(self.n_rays, dtype=np.int32)  # hit geom per ray of the last cast, -1 none
        self._views_of: tuple[int, int] | None = None

    def _views(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        # Views into the model and data arrays, made once: attribute access on MjData costs a wrapper each.
        self._views_of = (id(model), id(data))
        self._xpos = data.xpos[self._body]
        self._xmat = data.xmat[self._body].reshape(3, 3)
        self._geom_group = model.geom_group
        self._flat_vec = self._vec.reshape(-1)

    def cast(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        """True ranges (n,) [m]; ``max_range`` where a ray hits nothing within ``max_range``."""
        if self._views_of != (id(model), id(data)):
            self._views(model, data)
        rot = self._xmat
        pnt = self._xpos + rot @ self._origin
        np.matmul(self._directions, rot.T, out=self._vec)
        groups = self._geom_group
        groups[self._own] = HIDDEN_GROUP
        try:
            mujoco.mj_multiRay(model, data, pnt, self._flat_vec, self._geomgroup, 1, -1,
                               self.geom_ids, self._dist, None, self.n_rays, self._cutoff)
        finally:
            groups[self._own] = self._own_groups
        ranges = self._dist - self._offsets
        miss = (self.geom_ids < 0) | (ranges >= self.max_range)
        self.geom_ids[miss] = -1
        ranges[miss] = self.max_range
        return np.maximum(ranges, 0.0, out=ranges)
