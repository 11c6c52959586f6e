"""Laser and sonar range finders, their geometry (``SensingConfig``), cast on demand with ``mujoco.mj_multiRay``.

A scan is cast only when the task asks for it (at the sensing rate), instead of as per-physics-step
``rangefinder`` sensors: hundreds of rays every physics step would dominate the step cost.

The robot's own geoms are left out of every cast. ``mj_multiRay`` takes one excluded body and a geom-group
mask; a robot is several bodies (base, wheels, caster), so its geoms are told apart by geom group:

- With a ``RayScene`` (what the task uses), rays are cast in a small model of their own that holds only the
  ray-visible geoms of the world, copied from the compiled model with their types and sizes, all in its
  world body, with each robot's geoms in a geom group of their own. Before a cast the scene copies the geoms'
  current world poses from the simulation (two array copies), and a robot's cast masks out its own group.
  ``mj_multiRay`` loops over every body and geom of the model it is given, for every ray; the scene has one
  body and only the geoms rays can hit, which about halves the cost of a scan, and the ranges are the same
  (the same ray-geom intersections on the same poses).
- Without a scene, the rays are cast in the compiled model itself, and during a cast the caster moves the
  robot's own geoms into a group that the mask leaves out and restores them afterwards (two small index
  writes into ``model.geom_group``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from sqkf.errors import ConfigError
from tasks.box_task import BoxPushingTask
from tasks.mujoco.validation import check_integer, check_number

__all__ = ["fan_directions", "hit_returns", "hit_ranges", "RayCaster", "TeamRayCaster", "RayScene", "LASER_FOV",
           "HIDDEN_GROUP", "SensingConfig", "DEFAULT_SENSING_RADIUS"]

#: The task's sensing radius (the paper's "the sensors are assumed to only detect objects within a radius of
#: 1.5 m"), from the shared task definition [m].
DEFAULT_SENSING_RADIUS = float(BoxPushingTask.sensing_radius)


@dataclass(frozen=True)
class SensingConfig:
    """Range-finder geometry.

    Attributes:
        laser_beams: Beams of one 180° laser scan (SICK LMS-2xx at 1° resolution: 181).
        laser_max_range: Laser detection radius [m]; the paper's 1.5 m by default.
        sonar_max_range: Sonar detection radius [m].
        sonar_cone_deg: Full width of a sonar cone [deg] (Polaroid transducers: about 30°).
        sonar_rays: Rays cast across one sonar cone; the sonar reads the nearest.
    """

    laser_beams: int = 181
    laser_max_range: float = DEFAULT_SENSING_RADIUS
    sonar_max_range: float = DEFAULT_SENSING_RADIUS
    sonar_cone_deg: float = 30.0
    sonar_rays: int = 5

    def __post_init__(self) -> None:
        for name in ("laser_beams", "sonar_rays"):
            check_integer(name, getattr(self, name), 1)
        for name in ("laser_max_range", "sonar_max_range"):
            check_number(name, getattr(self, name), 0.0, low_open=True, unit=" [m]")
        check_number("sonar_cone_deg", self.sonar_cone_deg, 0.0, 180.0, low_open=True, high_open=True,
                     unit=" [deg]")


#: Field of view of the SICK LMS-2xx scan on the Pioneers [rad].
LASER_FOV = math.pi

#: Geom group that no cast sees. Geoms of the casting robot sit here during its cast.
HIDDEN_GROUP = 5

_NGROUP = mujoco.mjNGROUP
#: Geom types a ``RayScene`` can copy (their ray intersection needs nothing beyond type, size and pose).
_PRIMITIVES = {int(t) for t in (mujoco.mjtGeom.mjGEOM_PLANE, mujoco.mjtGeom.mjGEOM_SPHERE,
                                mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_ELLIPSOID,
                                mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_BOX)}
#: Half-size of the bounding box given to the scene's world body [m]: every geom lies inside it.
_SCENE_EXTENT = 1e6
#: Static boxes longer than this are cut into pieces no longer than it in a ``RayScene`` [m] (see there).
PIECE_LENGTH = 2.5


def fan_directions(n: int, fov: float, center: float = 0.0) -> np.ndarray:
    """Unit vectors (n, 3) in the sensor's xy plane, spread evenly over ``fov`` [rad] around ``center`` [rad].

    Angles are measured from the sensor's x axis toward its y axis; ``n == 1`` gives the centre direction.
    """
    if n < 1:
        raise ConfigError(f"a ray fan needs at least 1 ray, got {n}")
    angles = np.array([center]) if n == 1 else center + np.linspace(-fov / 2.0, fov / 2.0, n)
    return np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=1)


class RayScene:
    """The ray-visible geoms of a compiled model, copied into a model of their own for fast casts.

    Build it with ``RayScene.build``, which returns None where the scene cannot stand in for the model
    (a visible geom that is not a primitive, such as a mesh or a height field).

    Args:
        model: The compiled model.
        visible_groups: Geom groups the rays can hit.
        owners: Per sensor-carrying robot, the ids of its geoms (hidden from its own casts).
    """

    def __init__(self, model: mujoco.MjModel, visible_groups: Sequence[int], owners: Sequence[Sequence[int]],
                 piece_length: float | None = PIECE_LENGTH):
        self.visible_groups = tuple(int(g) for g in visible_groups)
        visible = np.flatnonzero(np.isin(model.geom_group, self.visible_groups))
        if not np.all(np.isin(model.geom_type[visible], list(_PRIMITIVES))):
            raise ConfigError("a RayScene copies primitive geoms only (no meshes, height fields or SDFs)")
        if piece_length is not None and not (math.isfinite(piece_length) and piece_length > 0.0):
            raise ConfigError(f"piece_length must be a finite number > 0 [m] or None, got {piece_length!r}")
        # Scene geoms: the moving ones first, then the static ones (welded to the world), each static box
        # longer than piece_length cut into pieces along its long sides.
        static = model.body_weldid[model.geom_bodyid[visible]] == 0
        moving_source = visible[~static]
        entries = []  # (source geom, offset of the piece centre in the geom frame, half-sizes)
        for g in visible[static]:
            size = model.geom_size[g].copy()
            if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_BOX or piece_length is None:
                entries.append((int(g), np.zeros(3), size))
                continue
            counts = [max(1, math.ceil(2.0 * h / piece_length)) for h in size]
            half = size / counts
            for index in np.ndindex(*counts):
                offset = -size + half * (2 * np.array(index) + 1)
                entries.append((int(g), offset, half))
        source = np.concatenate([moving_source, [e[0] for e in entries]]).astype(np.int32)
        #: Geom id in the compiled model of each scene geom (a piece of a static box names its box).
        self.source = source
        self.n_moving = len(moving_source)
        self._moving_source = moving_source.astype(np.int32)
        self._static_source = source[self.n_moving:]
        self._piece_offsets = np.array([e[1] for e in entries]).reshape(-1, 3)
        # Scene geom groups: 0 for geoms no robot owns, 1.. for each robot's own geoms (while groups last).
        self.own_groups = len(owners) <= _NGROUP - 1
        groups = np.zeros(len(source), dtype=int)
        self._owned: list[np.ndarray] = []
        for k, own in enumerate(owners):
            members = np.flatnonzero(np.isin(source, np.asarray(own, dtype=int)))
            self._owned.append(members)
            if self.own_groups:
                groups[members] = k + 1
        names = {int(t): mujoco.mjtGeom(t).name[len("mjGEOM_"):].lower() for t in _PRIMITIVES}
        geoms = "".join(f'<geom type="{names[int(t)]}" size="1 1 1" group="{g}"/>'
                        for t, g in zip(model.geom_type[source], groups))
        self.model = mujoco.MjModel.from_xml_string(f"<mujoco><worldbody>{geoms}</worldbody></mujoco>")
        m = self.model
        # Exact copies of what the intersections use; the poses come from the simulation.
        n = self.n_moving
        m.geom_size[:n] = model.geom_size[moving_source]
        m.geom_aabb[:n] = model.geom_aabb[moving_source]
        m.geom_rbound[:n] = model.geom_rbound[moving_source]
        for k, (g, _, half) in enumerate(entries, start=n):
            whole = np.array_equal(half, model.geom_size[g])
            m.geom_size[k] = model.geom_size[g] if whole else half
            m.geom_aabb[k] = model.geom_aabb[g] if whole else np.concatenate([np.zeros(3), half])
            m.geom_rbound[k] = model.geom_rbound[g] if whole else float(np.linalg.norm(half))
        # The world body's bounding volume must hold the geoms wherever they move.
        m.bvh_aabb[:] = [0.0, 0.0, 0.0, _SCENE_EXTENT, _SCENE_EXTENT, _SCENE_EXTENT]
        self.data = mujoco.MjData(m)
        self._xpos = self.data.geom_xpos
        self._xmat = self.data.geom_xmat
        self._moving_xpos, self._moving_xmat = self._xpos[:n], self._xmat[:n]
        self._views_of: tuple[int, int] | None = None
        self._synced_key = None
        self._static_synced = False

    @classmethod
    def build(cls, model: mujoco.MjModel, visible_groups: Sequence[int], owners: Sequence[Sequence[int]],
              piece_length: float | None = PIECE_LENGTH) -> RayScene | None:
        """A scene for ``model``, or None where some visible geom is not a primitive."""
        visible = np.isin(model.geom_group, [int(g) for g in visible_groups])
        if not np.all(np.isin(model.geom_type[visible], list(_PRIMITIVES))):
            return None
        return cls(model, visible_groups, owners, piece_length)

    def mask(self, owner: int | None) -> np.ndarray:
        """The geom-group mask of a cast by robot ``owner`` (None: a sensor no robot carries)."""
        mask = np.zeros(_NGROUP, dtype=np.uint8)
        mask[0] = 1
        if self.own_groups:
            mask[1:1 + len(self._owned)] = 1
            if owner is not None:
                mask[1 + owner] = 0
        return mask

    def owned(self, owner: int | None) -> np.ndarray:
        """Scene geoms of ``owner`` that its casts must hide by hand (none where owners have groups)."""
        if owner is None or self.own_groups:
            return np.zeros(0, dtype=int)
        return self._owned[owner]

    def sync(self, data: mujoco.MjData, key=None) -> None:
        """Copy the current world poses of the scene's geoms from the simulation.

        With a ``key`` (the caller's name for the simulation state, such as its time), nothing is copied when
        the last sync had the same key, and the static geoms only at the first sync after ``invalidate`` (they
        move only when the model is changed in place, after which the caller invalidates). Without a key
        every pose is copied.
        """
        if key is not None and key == self._synced_key and self._views_of == (id(data),):
            return
        if self._views_of != (id(data),):
            self._views_of = (id(data),)
            self._data_xpos = data.geom_xpos
            self._data_xmat = data.geom_xmat
            self._static_synced = False
        self._data_xpos.take(self._moving_source, axis=0, out=self._moving_xpos)
        self._data_xmat.take(self._moving_source, axis=0, out=self._moving_xmat)
        if key is None or not self._static_synced:
            self._sync_static()
        self._synced_key = key

    def _sync_static(self) -> None:
        n = self.n_moving
        rot = self._data_xmat[self._static_source].reshape(-1, 3, 3)
        # A piece's centre: its box's centre plus the piece's offset, turned into the world frame.
        self._xpos[n:] = self._data_xpos[self._static_source] + np.einsum("kij,kj->ki", rot, self._piece_offsets)
        self._xmat[n:] = rot.reshape(-1, 9)
        self._static_synced = True

    def invalidate(self) -> None:
        """Make the next sync copy every pose whatever its key (after the state changed in place)."""
        self._synced_key = None
        self._static_synced = False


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
        scene: Optional ``RayScene`` of ``model`` to cast in (same visible groups).
        owner: The casting robot's index among the scene's owners (its geoms are then ``own_geom_ids``).
        origin_site: Optional site at ``origin`` on ``body_id``: its world position (``data.site_xpos``,
            which the kinematics computes anyway) is then the rays' origin.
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
        scene: RayScene | None = None,
        owner: int | None = None,
        origin_site: int | None = None,
    ):
        if not (math.isfinite(max_range) and max_range > 0.0):
            raise ConfigError(f"range finder max_range must be a finite number > 0 [m], got {max_range!r}")
        if HIDDEN_GROUP in visible_groups:
            raise ConfigError(f"geom group {HIDDEN_GROUP} is reserved for hiding the casting robot")
        if scene is not None and scene.visible_groups != tuple(int(g) for g in visible_groups):
            raise ConfigError("a RayCaster's scene must show the caster's visible groups")
        self._body = int(body_id)
        self._origin = np.asarray(origin, dtype=float)
        self._directions = np.ascontiguousarray(directions, dtype=float)  # (n, 3), body frame
        self.n_rays = self._directions.shape[0]
        self._offsets = np.zeros(self.n_rays) if offsets is None else np.asarray(offsets, dtype=float)
        self.max_range = float(max_range)
        self._cutoff = self.max_range + max(0.0, float(self._offsets.max(initial=0.0)))
        self._scene = scene
        self._origin_site = origin_site
        self._no_offsets = not np.any(self._offsets)
        if scene is None:
            self._own = np.asarray(own_geom_ids, dtype=int)
            self._own_groups = model.geom_group[self._own].copy()
            self._geomgroup = np.zeros(_NGROUP, dtype=np.uint8)
            self._geomgroup[list(visible_groups)] = 1
        else:
            self._own = scene.owned(owner)
            self._own_groups = scene.model.geom_group[self._own].copy()
            self._geomgroup = scene.mask(owner)
        self._vec = np.zeros((self.n_rays, 3))
        self._flat_vec = self._vec.reshape(-1)
        self._dist = np.zeros(self.n_rays)
        self._hit = np.full(self.n_rays, -1, dtype=np.int32)  # geom per ray in the cast model, -1 none
        self._geom_ids: np.ndarray | None = None
        self._views_of: tuple[int, int] | None = None

    def _views(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        # Views into the model and data arrays, made once: attribute access on MjData costs a wrapper each.
        self._views_of = (id(model), id(data))
        self._xpos = data.xpos[self._body]
        self._rot_t = data.xmat[self._body].reshape(3, 3).T
        self._site_xpos = None if self._origin_site is None else data.site_xpos[self._origin_site]
        if self._scene is None:
            self._cast_model, self._cast_data = model, data
        else:
            self._cast_model, self._cast_data = self._scene.model, self._scene.data
        self._geom_group = self._cast_model.geom_group

    @property
    def geom_ids(self) -> np.ndarray:
        """Hit geom per ray of the last cast (ids in the compiled model), -1 where nothing is hit in range."""
        if self._geom_ids is None:
            miss = (self._hit < 0) | (self._dist - self._offsets >= self.max_range)
            ids = self._hit if self._scene is None else self._scene.source[np.maximum(self._hit, 0)]
            self._geom_ids = np.where(miss, -1, ids).astype(np.int32)
        return self._geom_ids

    def use_buffers(self, vec: np.ndarray, dist: np.ndarray, hit: np.ndarray) -> None:
        """Cast into the given arrays (views into a ``TeamRayCaster``'s buffers): ray vectors (n, 3), hit
        distances (n,) and hit geoms (n,) int32."""
        if vec.shape != (self.n_rays, 3) or dist.shape != (self.n_rays,) or hit.shape != (self.n_rays,):
            raise ValueError(f"buffers for {self.n_rays} rays expected")
        if not (vec.flags.c_contiguous and dist.flags.c_contiguous and hit.flags.c_contiguous):
            raise ValueError("ray buffers must be C-contiguous")
        self._vec, self._dist, self._hit = vec, dist, hit
        self._flat_vec = vec.reshape(-1)

    def cast_raw(self, model: mujoco.MjModel, data: mujoco.MjData, sync_key=None, sync: bool = True) -> None:
        """Cast the rays, leaving the raw hit distances (-1: no hit) and hit geoms in the buffers.

        ``sync_key`` is passed to the scene's ``RayScene.sync`` (None: copy the poses); ``sync=False`` skips
        the sync (the caller synced the scene for this state)."""
        if self._views_of != (id(model), id(data)):
            self._views(model, data)
        rot_t = self._rot_t
        if self._site_xpos is None:
            pnt = self._origin @ rot_t
            pnt += self._xpos
        else:
            pnt = self._site_xpos
        np.matmul(self._directions, rot_t, out=self._vec)
        if sync and self._scene is not None:
            self._scene.sync(data, sync_key)
        own = self._own
        if len(own):
            self._geom_group[own] = HIDDEN_GROUP
        try:
            mujoco.mj_multiRay(self._cast_model, self._cast_data, pnt, self._flat_vec, self._geomgroup, 1, -1,
                               self._hit, self._dist, None, self.n_rays, self._cutoff)
        finally:
            if len(own):
                self._geom_group[own] = self._own_groups
        self._geom_ids = None

    def cast(self, model: mujoco.MjModel, data: mujoco.MjData, sync_key=None) -> np.ndarray:
        """True ranges (n,) [m]; ``max_range`` where a ray hits nothing within ``max_range``.

        ``sync_key`` is passed to the scene's ``RayScene.sync`` (None: copy the poses)."""
        self.cast_raw(model, data, sync_key)
        return hit_ranges(self._dist, None if self._no_offsets else self._offsets, self.max_range)


def hit_returns(dist: np.ndarray, offsets: np.ndarray | None, max_range: float) -> np.ndarray:
    """Returns (n,) [m], a new array, from ``mj_multiRay``'s hit distances (n,) (-1: no hit): the distance less
    the ray's ``offsets`` (None: none), at least 0, and ``inf`` where nothing is hit within ``max_range``."""
    if offsets is None:  # hits lie at distances >= 0
        out = np.where(dist < 0.0, np.inf, dist)
        np.copyto(out, np.inf, where=out >= max_range)
        return out
    out = np.subtract(dist, offsets)
    miss = dist < 0.0
    miss |= out >= max_range
    np.copyto(out, np.inf, where=miss)
    return np.maximum(out, 0.0, out=out)


def hit_ranges(dist: np.ndarray, offsets: np.ndarray | None, max_range: float) -> np.ndarray:
    """Ranges (n,) [m], a new array: ``hit_returns`` with ``max_range`` where nothing is hit within it."""
    out = hit_returns(dist, offsets, max_range)
    return np.minimum(out, max_range, out=out)


class TeamRayCaster:
    """Casts the rays of several ``RayCaster`` (one sensor kind on every robot of a team) into one set of
    buffers, so that the ranges of all of them come out of one round of array operations.

    The casters share one scene (or none) and one maximum range. Each still casts from its own origin with
    its own ``mj_multiRay`` call (one origin per call); the team syncs the scene once per cast. The member
    casters write into views of the team's buffers from then on, and their own ``cast`` still works.

    Args:
        casters: The sensors, in team order.
    """

    def __init__(self, casters: Sequence[RayCaster]):
        casters = list(casters)
        if not casters:
            raise ConfigError("a TeamRayCaster needs at least one RayCaster")
        scenes = {id(c._scene) for c in casters}
        ranges = {c.max_range for c in casters}
        if len(scenes) != 1 or len(ranges) != 1:
            raise ConfigError("the casters of a TeamRayCaster must share one scene and one max_range")
        self.casters = casters
        self.max_range = casters[0].max_range
        self._scene = casters[0]._scene
        counts = [c.n_rays for c in casters]
        bounds = np.concatenate([[0], np.cumsum(counts)]).astype(int)
        #: Each caster's slice of the team's rays.
        self.slices = [slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:])]
        self.n_rays = int(bounds[-1])
        self._vec = np.zeros((self.n_rays, 3))
        self._dist = np.zeros(self.n_rays)
        self._hit = np.full(self.n_rays, -1, dtype=np.int32)
        for c, sl in zip(casters, self.slices):
            c.use_buffers(self._vec[sl], self._dist[sl], self._hit[sl])
        offsets = np.concatenate([c._offsets for c in casters])
        self._offsets = offsets if np.any(offsets) else None

    def cast_raw(self, model: mujoco.MjModel, data: mujoco.MjData, sync_key=None) -> np.ndarray:
        """Cast every caster's rays; the raw hit distances of all rays (n_rays,), -1 where nothing is hit (the
        team's buffer, rewritten by the next cast); ``sync_key`` as in ``RayCaster.cast``."""
        if self._scene is not None:
            self._scene.sync(data, sync_key)
        for caster in self.casters:
            caster.cast_raw(model, data, sync=False)
        return self._dist

    @property
    def offsets(self) -> np.ndarray | None:
        """Per ray, the distance from the cast origin to its sensor [m] (None: all zero)."""
        return self._offsets

    def cast(self, model: mujoco.MjModel, data: mujoco.MjData, sync_key=None) -> np.ndarray:
        """True ranges of all casters' rays, concatenated in team order (n_rays,) [m] (see ``RayCaster.cast``)."""
        return hit_ranges(self.cast_raw(model, data, sync_key), self._offsets, self.max_range)
