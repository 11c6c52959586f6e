"""MCAP recordings with Foxglove's well-known schemas, written crash-safe, and a reader back to numpy.

**What a recording holds.** Poses as ``foxglove.FrameTransform`` (topic ``/tf`` by default: one transform per
frame and time, parent ``world``), the scene as ``foxglove.SceneUpdate``, laser scans as
``foxglove.LaserScan``, camera images as ``foxglove.CompressedImage`` (PNG), all protobuf-encoded through
``foxglove-schemas-protobuf`` so that Foxglove shows them in its 3D, image and plot panels. Everything else
(decisions, rewards and their terms, filter estimates, the discrete state, slip ratios) goes on JSON channels,
one JSON-Schema titled after the topic per channel. Non-finite floats are written as ``null`` (JSON has no
NaN). Timestamps (log and publish time) are **simulation time** in nanoseconds since the start of the round.

**Metadata.** Two metadata records at the head of the file, written before any message: ``sqkf/run``
(``config`` as JSON, ``seed``, ``project``, ``project_version``, ``python``, ``time``) and ``sqkf/versions``
(the installed versions of numpy, scipy, mujoco, dm-control, mcap and the other libraries that shape a run).

**Crash safety.** Messages go into small chunks (64 KiB by default). :meth:`Recorder.flush` ends the chunk in
progress and writes it out, so after a flush everything recorded so far sits in complete chunks on disk; the
recorders of this package flush once per decision step. A writer killed at any point leaves a file whose
complete chunks :func:`recover` salvages into a valid, indexed MCAP file; only the messages since the last
complete chunk are lost. :func:`info` summarizes a file, complete or not.

**Reading.** :func:`read_messages` decodes every message (protobuf through ``mcap-protobuf-support``'s
decoder, JSON through :mod:`json`); :func:`read_poses`, :func:`read_json`, :func:`read_laser_scans` and
:func:`read_metadata` return numpy arrays and dicts for analysis.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import platform
import struct
import zlib
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from datetime import UTC, datetime
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import IO, Any, NamedTuple

import numpy as np

from sqkf.atomic import atomic_open
from sqkf.errors import ConfigError

#: The 8 bytes every MCAP file starts (and a complete one ends) with.
MCAP_MAGIC = b"\x89MCAP0\r\n"

#: Distribution name of this project, for the ``project_version`` metadata.
PROJECT = "sqkf-testbed"

#: Libraries whose versions go into the ``sqkf/versions`` metadata record.
VERSIONED_LIBRARIES = ("numpy", "scipy", "mujoco", "dm-control", "numba", "mcap", "mcap-protobuf-support",
                       "foxglove-schemas-protobuf", "protobuf", "pettingzoo", "gymnasium")

#: Accepted chunk compressions.
COMPRESSIONS = ("zstd", "lz4", "none")

_NS_PER_S = 1_000_000_000


class RecordingError(ConfigError):
    """A recording file is missing, is not MCAP or is incomplete, or a recorder got a bad argument."""


# ------------------------------------------------------------------------------------------------ helpers

def check_new_recording(path: str | Path, option: str = "--record") -> Path:
    """`path` as a new recording's file, checked before anything runs: a ``.mcap`` name, in an existing
    folder, not yet there (a recording never replaces a file).

    Raises:
        RecordingError: One line naming `option`, what was wrong and what is accepted.
    """
    p = Path(path)
    if p.suffix != ".mcap":
        raise RecordingError(f"{option} must name a new .mcap file, got {str(path)!r} (not .mcap)")
    if not p.parent.is_dir():
        raise RecordingError(f"{option} {str(path)!r}: folder {str(p.parent)!r} does not exist; "
                             "accepted: a new .mcap file in an existing folder")
    if p.exists():
        raise RecordingError(f"{option} {str(path)!r} already exists; accepted: a new .mcap file "
                             "(recordings are never overwritten)")
    return p


def library_versions() -> dict[str, str]:
    """Installed version of each library in :data:`VERSIONED_LIBRARIES` ("not installed" when absent)."""
    out = {}
    for name in VERSIONED_LIBRARIES:
        try:
            out[name] = importlib_metadata.version(name)
        except importlib_metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def project_version() -> str:
    """This project's installed version ("unknown" when it is not installed)."""
    try:
        return importlib_metadata.version(PROJECT)
    except importlib_metadata.PackageNotFoundError:
        return "unknown"


def to_ns(t: float) -> int:
    """Simulation time `t` [s] as integer nanoseconds.

    Raises:
        RecordingError: `t` is not a finite number >= 0.
    """
    if not isinstance(t, (int, float, np.integer, np.floating)) or not math.isfinite(t) or t < 0:
        raise RecordingError(f"time must be a finite number of seconds >= 0, got {t!r}")
    return int(round(float(t) * _NS_PER_S))


def jsonable(value: Any) -> Any:
    """`value` with numpy arrays and scalars as Python lists and numbers, tuples as lists, NaN/inf as None."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if value is None or isinstance(value, str):
        return value
    raise RecordingError(f"cannot write a {type(value).__name__} to a JSON channel; "
                         "accepted: dicts, lists, numbers, strings, bools, None and numpy arrays")


def encode_png(image: np.ndarray) -> bytes:
    """Encode an 8-bit image as PNG (no dependency beyond zlib).

    Args:
        image: uint8 array (H, W) grey, (H, W, 3) RGB or (H, W, 4) RGBA.

    Raises:
        RecordingError: Wrong dtype or shape.
    """
    img = np.asarray(image)
    color_types = {2: 0, 3: {3: 2, 4: 6}}
    if img.dtype != np.uint8 or img.ndim not in (2, 3) or (img.ndim == 3 and img.shape[2] not in (3, 4)) \
            or img.shape[0] < 1 or img.shape[1] < 1:
        raise RecordingError(f"image must be a uint8 array (H, W), (H, W, 3) or (H, W, 4), got {img.dtype} "
                             f"{img.shape}")
    color = color_types[2] if img.ndim == 2 else color_types[3][img.shape[2]]
    h, w = img.shape[:2]
    rows = np.ascontiguousarray(img).reshape(h, -1)
    raw = np.concatenate([np.zeros((h, 1), np.uint8), rows], axis=1).tobytes()  # filter type 0 per row

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    header = struct.pack(">IIBBBBB", w, h, 8, color, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(raw, 6)) \
        + chunk(b"IEND", b"")


def _fg():
    """The Foxglove protobuf message classes (imported on first use: protobuf is slow to import)."""
    from foxglove_schemas_protobuf import (
        Color_pb2,
        CompressedImage_pb2,
        CubePrimitive_pb2,
        CylinderPrimitive_pb2,
        FrameTransform_pb2,
        KeyValuePair_pb2,
        LaserScan_pb2,
        Pose_pb2,
        PoseInFrame_pb2,
        Quaternion_pb2,
        SceneEntity_pb2,
        SceneUpdate_pb2,
        SpherePrimitive_pb2,
        Vector3_pb2,
    )

    return dict(Color=Color_pb2.Color, CompressedImage=CompressedImage_pb2.CompressedImage,
                Cube=CubePrimitive_pb2.CubePrimitive, Cylinder=CylinderPrimitive_pb2.CylinderPrimitive,
                FrameTransform=FrameTransform_pb2.FrameTransform, KeyValuePair=KeyValuePair_pb2.KeyValuePair,
                LaserScan=LaserScan_pb2.LaserScan, Pose=Pose_pb2.Pose, PoseInFrame=PoseInFrame_pb2.PoseInFrame,
                Quaternion=Quaternion_pb2.Quaternion, SceneEntity=SceneEntity_pb2.SceneEntity,
                SceneUpdate=SceneUpdate_pb2.SceneUpdate, Sphere=SpherePrimitive_pb2.SpherePrimitive,
                Vector3=Vector3_pb2.Vector3)


def _timestamp(ns: int):
    from google.protobuf.timestamp_pb2 import Timestamp

    return Timestamp(seconds=ns // _NS_PER_S, nanos=ns % _NS_PER_S)


def _pose(x: float, y: float, z: float, yaw: float):
    fg = _fg()
    return fg["Pose"](position=fg["Vector3"](x=float(x), y=float(y), z=float(z)),
                      orientation=fg["Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)))


def _color(rgba: Sequence[float]):
    r, g, b, a = (float(v) for v in rgba)
    return _fg()["Color"](r=r, g=g, b=b, a=a)


# ------------------------------------------------------------------------------------------------ scene

class Primitive(NamedTuple):
    """One shape of a scene entity, in the entity's frame.

    Attributes:
        shape: "cube", "cylinder" or "sphere".
        pose: (x [m], y [m], z [m], yaw [rad]) of the shape's centre.
        size: (sx, sy, sz) [m]: a cube's edges, a cylinder's diameters and height, a sphere's diameters.
        color: (r, g, b, a) in [0, 1].
    """

    shape: str
    pose: tuple[float, float, float, float]
    size: tuple[float, float, float]
    color: tuple[float, float, float, float]


class Entity(NamedTuple):
    """One ``foxglove.SceneEntity``: shapes drawn in a frame.

    Attributes:
        id: Unique id in its topic; an update with the same id replaces the entity.
        frame_id: The frame the shapes are given in ("world", or a FrameTransform child such as "box").
        primitives: The shapes.
        metadata: Key-value pairs shown with the entity.
    """

    id: str
    frame_id: str
    primitives: tuple[Primitive, ...]
    metadata: tuple[tuple[str, str], ...] = ()


_SHAPES = ("cube", "cylinder", "sphere")


def _scene_entity(ns: int, entity: Entity):
    fg = _fg()
    cubes, cylinders, spheres = [], [], []
    for p in entity.primitives:
        if p.shape not in _SHAPES:
            raise RecordingError(f"unknown shape {p.shape!r} in entity {entity.id!r}; accepted: {_SHAPES}")
        sx, sy, sz = (float(v) for v in p.size)
        kwargs = dict(pose=_pose(*p.pose), size=fg["Vector3"](x=sx, y=sy, z=sz), color=_color(p.color))
        if p.shape == "cube":
            cubes.append(fg["Cube"](**kwargs))
        elif p.shape == "cylinder":
            cylinders.append(fg["Cylinder"](bottom_scale=1.0, top_scale=1.0, **kwargs))
        else:
            spheres.append(fg["Sphere"](**kwargs))
    return fg["SceneEntity"](timestamp=_timestamp(ns), frame_id=entity.frame_id, id=entity.id,
                             frame_locked=entity.frame_id != "world",
                             metadata=[fg["KeyValuePair"](key=k, value=v) for k, v in entity.metadata],
                             cubes=cubes, cylinders=cylinders, spheres=spheres)


# ------------------------------------------------------------------------------------------------ writer

def _config_json(config: Any) -> str:
    if config is None:
        return "null"
    if dataclasses.is_dataclass(config) and not isinstance(config, type):
        config = dataclasses.asdict(config)
    elif hasattr(config, "to_dict"):
        config = config.to_dict()
    if not isinstance(config, Mapping):
        raise RecordingError(f"config must be a mapping, a dataclass or None, got {type(config).__name__}")
    return json.dumps(jsonable(config), sort_keys=True)


class Recorder:
    """Write one run's poses, scene, scans, images and events to an MCAP file as it goes.

    Every method that adds a message takes the simulation time `t` [s] first. Call :meth:`flush` once per
    decision step (it ends the chunk in progress), and :meth:`close` (or use the recorder as a context
    manager) at the end; a file whose writer never closed it is salvaged with :func:`recover`.

    Args:
        path: Output ``.mcap`` file; its folder must exist. An existing file is replaced.
        config: The run's configuration (a mapping, a dataclass or an object with ``to_dict``), stored as JSON
            in the ``sqkf/run`` metadata record.
        seed: The run's seed, stored in the metadata.
        chunk_size: Bytes after which a chunk is closed even without a flush [B], >= 1024.
        compression: Chunk compression, one of :data:`COMPRESSIONS`.

    Raises:
        RecordingError: A bad argument, or the folder does not exist.
    """

    def __init__(self, path: str | Path, *, config: Any = None, seed: int | None = None,
                 chunk_size: int = 64 * 1024, compression: str = "zstd") -> None:
        from mcap.writer import CompressionType, Writer

        if not callable(getattr(Writer, "flush", None)):
            raise RecordingError("the installed mcap has no Writer.flush (it closes a chunk on demand); "
                                 "install mcap>=1.6")
        self.path = Path(path)
        if not self.path.parent.is_dir():
            raise RecordingError(f"folder {str(self.path.parent)!r} of the recording does not exist")
        if not isinstance(chunk_size, int) or isinstance(chunk_size, bool) or chunk_size < 1024:
            raise RecordingError(f"chunk_size must be an integer >= 1024 bytes, got {chunk_size!r}")
        if compression not in COMPRESSIONS:
            raise RecordingError(f"unknown compression {compression!r}; accepted: {COMPRESSIONS}")
        if seed is not None and (not isinstance(seed, (int, np.integer)) or isinstance(seed, bool)):
            raise RecordingError(f"seed must be an integer or None, got {seed!r}")
        config_json = _config_json(config)
        kind = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
        self._file: IO[bytes] = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=kind[compression])
        self._writer.start(profile="", library=f"{PROJECT} {project_version()}")
        self._writer.add_metadata("sqkf/run", {
            "config": config_json, "seed": "null" if seed is None else str(int(seed)), "project": PROJECT,
            "project_version": project_version(), "python": platform.python_version(),
            "time": "simulation time [ns] since the start of the round",
            "created": datetime.now(UTC).isoformat(timespec="seconds")})
        self._writer.add_metadata("sqkf/versions", library_versions())
        self._schemas: dict[str, int] = {}  # schema name -> id
        self._channels: dict[str, tuple[int, str]] = {}  # topic -> (channel id, schema name)
        self._counts: dict[str, int] = {}
        self._closed = False
        self._writer.flush()

    # -------------------------------------------------------------------------------------------- channels
    def _channel(self, topic: str, schema_name: str, encoding: str, schema: Callable[[], bytes]) -> int:
        entry = self._channels.get(topic)
        if entry is not None:
            if entry[1] != schema_name:
                raise RecordingError(f"topic {topic!r} carries {entry[1]}, cannot write a {schema_name} to it")
            return entry[0]
        if not isinstance(topic, str) or not topic.startswith("/"):
            raise RecordingError(f"topic must be a string starting with '/', got {topic!r}")
        key = f"{encoding}:{schema_name}"
        schema_id = self._schemas.get(key)
        if schema_id is None:
            schema_id = self._schemas[key] = self._writer.register_schema(
                schema_name, "protobuf" if encoding == "protobuf" else "jsonschema", schema())
        channel_id = self._writer.register_channel(topic, encoding, schema_id)
        self._channels[topic] = (channel_id, schema_name)
        return channel_id

    def _write(self, topic: str, channel_id: int, ns: int, data: bytes) -> None:
        if self._closed:
            raise RecordingError(f"the recording {str(self.path)!r} is closed")
        self._writer.add_message(channel_id, log_time=ns, data=data, publish_time=ns)
        self._counts[topic] = self._counts.get(topic, 0) + 1

    def _proto(self, topic: str, ns: int, message: Any) -> None:
        from mcap_protobuf.schema import build_file_descriptor_set

        cls = type(message)
        channel = self._channel(topic, cls.DESCRIPTOR.full_name, "protobuf",
                                lambda: build_file_descriptor_set(cls).SerializeToString())
        self._write(topic, channel, ns, message.SerializeToString())

    # -------------------------------------------------------------------------------------------- messages
    def frame_transform(self, t: float, child: str, x: float, y: float, yaw: float, *, z: float = 0.0,
                        parent: str = "world", topic: str = "/tf") -> None:
        """A planar pose as a ``foxglove.FrameTransform``: `child` at (x, y, z) [m], turned `yaw` [rad] about z."""
        ns = to_ns(t)
        fg = _fg()
        q = fg["Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))
        self._proto(topic, ns, fg["FrameTransform"](
            timestamp=_timestamp(ns), parent_frame_id=parent, child_frame_id=child,
            translation=fg["Vector3"](x=float(x), y=float(y), z=float(z)), rotation=q))

    def pose_in_frame(self, t: float, topic: str, x: float, y: float, yaw: float, *, z: float = 0.0,
                      frame: str = "world") -> None:
        """A pose as a ``foxglove.PoseInFrame`` on its own topic (e.g. an estimate shown as an arrow)."""
        ns = to_ns(t)
        self._proto(topic, ns, _fg()["PoseInFrame"](timestamp=_timestamp(ns), frame_id=frame,
                                                    pose=_pose(x, y, z, yaw)))

    def scene_update(self, t: float, entities: Iterable[Entity], *, topic: str = "/scene") -> None:
        """A ``foxglove.SceneUpdate`` adding or replacing `entities`."""
        ns = to_ns(t)
        self._proto(topic, ns, _fg()["SceneUpdate"](entities=[_scene_entity(ns, e) for e in entities]))

    def laser_scan(self, t: float, frame: str, ranges: Sequence[float], start_angle: float, end_angle: float,
                   *, topic: str = "/laser", intensities: Sequence[float] | None = None) -> None:
        """A ``foxglove.LaserScan`` in `frame`: beams evenly from `start_angle` to `end_angle` [rad], ranges [m].

        Beams with no return are written as +inf (Foxglove draws nothing for them).
        """
        ns = to_ns(t)
        r = np.asarray(ranges, dtype=float).ravel()
        if r.size < 1 or not math.isfinite(start_angle) or not math.isfinite(end_angle):
            raise RecordingError(f"a laser scan needs >= 1 range and finite angles, got {r.size} ranges, "
                                 f"angles {start_angle!r}..{end_angle!r}")
        r = np.where(np.isnan(r), np.inf, r)
        extra = {} if intensities is None else {"intensities": [float(v) for v in intensities]}
        self._proto(topic, ns, _fg()["LaserScan"](timestamp=_timestamp(ns), frame_id=frame,
                                                  pose=_pose(0, 0, 0, 0), start_angle=float(start_angle),
                                                  end_angle=float(end_angle), ranges=r.tolist(), **extra))

    def compressed_image(self, t: float, frame: str, image: np.ndarray | bytes, *, topic: str = "/camera",
                         format: str = "png") -> None:
        """A ``foxglove.CompressedImage``: a uint8 array (encoded here as PNG) or already encoded bytes."""
        ns = to_ns(t)
        if isinstance(image, (bytes, bytearray)):
            if format not in ("png", "jpeg", "webp", "avif"):
                raise RecordingError(f"unknown image format {format!r}; accepted: png, jpeg, webp, avif")
            data = bytes(image)
        else:
            data, format = encode_png(image), "png"
        self._proto(topic, ns, _fg()["CompressedImage"](timestamp=_timestamp(ns), frame_id=frame, data=data,
                                                        format=format))

    def json(self, t: float, topic: str, message: Mapping[str, Any]) -> None:
        """A JSON message on `topic` (decisions, rewards, filter estimates, states, slip ratios)."""
        ns = to_ns(t)
        if not isinstance(message, Mapping):
            raise RecordingError(f"a JSON message must be a mapping, got {type(message).__name__}")
        name = topic.strip("/").replace("/", ".") if isinstance(topic, str) else str(topic)
        channel = self._channel(topic, name, "json",
                                lambda: json.dumps({"type": "object", "title": name}).encode())
        self._write(topic, channel, ns, json.dumps(jsonable(message), allow_nan=False).encode())

    # -------------------------------------------------------------------------------------------- file
    @property
    def counts(self) -> dict[str, int]:
        """Messages written so far per topic."""
        return dict(self._counts)

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return sum(self._counts.values())

    def flush(self, fsync: bool = False) -> None:
        """End the chunk in progress and write it out: everything recorded so far survives a killed process.

        Args:
            fsync: Also ask the OS to put the file on disk (survives a power cut too; slower).
        """
        if not self._closed:
            self._writer.flush()
            if fsync:
                os.fsync(self._file.fileno())

    def close(self) -> None:
        """Write the summary and the index and close the file (idempotent)."""
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.finish()
        finally:
            self._file.close()

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ------------------------------------------------------------------------------------------------ salvage

class _Salvage:
    """Records of an MCAP stream up to the first one that is incomplete or corrupt, chunks expanded."""

    def __init__(self, stream: IO[bytes]) -> None:
        self.stream = stream
        self.chunks = 0
        self.complete = False  # the footer was read
        self.stop_reason: str | None = None

    def __iter__(self) -> Iterator[Any]:
        from mcap.exceptions import EndOfFile
        from mcap.records import Chunk, Footer
        from mcap.stream_reader import StreamReader, breakup_chunk

        reader = StreamReader(self.stream, emit_chunks=True, record_size_limit=1 << 30)
        try:
            for record in reader.records:
                if isinstance(record, Chunk):
                    inner = breakup_chunk(record, validate_crc=True)  # a corrupt chunk raises before any yield
                    self.chunks += 1
                    yield from inner
                elif isinstance(record, Footer):
                    self.complete = True
                else:
                    yield record
        except (EndOfFile, struct.error):
            self.stop_reason = "the file ends inside a record"
        except Exception as exc:  # any other failure also ends the salvageable part: a chunk whose CRC or
            # compression is broken, or garbage after the last complete record
            self.stop_reason = f"corrupt record ({type(exc).__name__}: {exc})"


def _check_mcap(path: str | Path) -> Path:
    p = Path(path)
    if not p.is_file():
        raise RecordingError(f"recording {str(p)!r} does not exist or is not a file")
    with open(p, "rb") as f:
        head = f.read(len(MCAP_MAGIC))
    if head != MCAP_MAGIC:
        raise RecordingError(f"{str(p)!r} is not an MCAP file (it does not start with the MCAP magic bytes)")
    return p


class RecoveryReport(NamedTuple):
    """What :func:`recover` salvaged.

    Attributes:
        messages: Messages copied to the new file.
        chunks: Complete chunks read from the source.
        channels: Channels copied.
        metadata: Metadata records copied.
        source_complete: The source had its footer (its writer closed it).
        stop_reason: Why reading stopped before the footer (None for a complete source).
    """

    messages: int
    chunks: int
    channels: int
    metadata: int
    source_complete: bool
    stop_reason: str | None


def recover(src: str | Path, dst: str | Path) -> RecoveryReport:
    """Salvage every complete chunk of `src` (e.g. a file whose writer was killed) into a valid file `dst`.

    Reads `src` with the mcap library's streaming reader up to the first incomplete or corrupt record and
    writes its schemas, channels, messages, metadata and attachments to `dst` with a fresh summary and
    index, so the seeking reader opens it. `dst` is written to a temporary file and renamed, so it is never
    half-written.

    Raises:
        RecordingError: `src` is missing or not MCAP, or `dst` is `src` or lies in a missing folder.
    """
    from mcap.records import Attachment, Channel, Message, Metadata, Schema
    from mcap.writer import Writer

    src = _check_mcap(src)
    dst = Path(dst)
    if dst.resolve() == src.resolve():
        raise RecordingError(f"recover writes a new file: the destination {str(dst)!r} must differ from the source")
    if not dst.parent.is_dir():
        raise RecordingError(f"folder {str(dst.parent)!r} of the recovered file does not exist")
    schemas: dict[int, int] = {0: 0}
    channels: dict[int, int] = {}
    n_messages = n_metadata = 0
    with open(src, "rb") as f, atomic_open(dst, "wb") as out:
        salvage = _Salvage(f)
        writer = Writer(out)
        writer.start(profile="", library=f"{PROJECT} {project_version()} (recovered)")
        for record in salvage:
            if isinstance(record, Schema) and record.id not in schemas:
                schemas[record.id] = writer.register_schema(record.name, record.encoding, record.data)
            elif isinstance(record, Channel) and record.id not in channels and record.schema_id in schemas:
                channels[record.id] = writer.register_channel(record.topic, record.message_encoding,
                                                              schemas[record.schema_id], dict(record.metadata))
            elif isinstance(record, Message) and record.channel_id in channels:
                writer.add_message(channels[record.channel_id], log_time=record.log_time, data=record.data,
                                   publish_time=record.publish_time, sequence=record.sequence)
                n_messages += 1
            elif isinstance(record, Metadata):
                writer.add_metadata(record.name, dict(record.metadata))
                n_metadata += 1
            elif isinstance(record, Attachment):
                writer.add_attachment(record.create_time, record.log_time, record.name, record.media_type,
                                      record.data)
        writer.finish()
    return RecoveryReport(n_messages, salvage.chunks, len(channels), n_metadata, salvage.complete,
                          salvage.stop_reason)


# ------------------------------------------------------------------------------------------------ info

class ChannelInfo(NamedTuple):
    """One channel of a recording: topic, schema name, message encoding and message count."""

    topic: str
    schema: str
    encoding: str
    messages: int


class RecordingInfo(NamedTuple):
    """A summary of a recording.

    Attributes:
        path: The file.
        complete: The file has its footer and summary; False for a file whose writer was killed (the
            numbers then count what :func:`recover` would salvage).
        channels: Per channel, in the order of their ids.
        messages: Messages in all.
        chunks: Chunks.
        start: Earliest message time [s] (simulation time); NaN without messages.
        end: Latest message time [s]; NaN without messages.
        metadata: Names of the metadata records.
    """

    path: Path
    complete: bool
    channels: tuple[ChannelInfo, ...]
    messages: int
    chunks: int
    start: float
    end: float
    metadata: tuple[str, ...]

    @property
    def duration(self) -> float:
        """end − start [s]; 0 without messages."""
        return self.end - self.start if self.messages else 0.0

    def format(self) -> str:
        """A few lines for the terminal."""
        state = "complete" if self.complete else "INCOMPLETE (writer did not finish; `sqkf recording recover`)"
        lines = [f"{self.path}: {state}",
                 f"  {self.messages} messages in {len(self.channels)} channels, {self.chunks} chunks, "
                 f"simulation time {self.start if self.messages else 0:.3f}..{self.end if self.messages else 0:.3f}"
                 f" s (duration {self.duration:.3f} s)",
                 f"  metadata: {', '.join(self.metadata) if self.metadata else '(none)'}"]
        width = max((len(c.topic) for c in self.channels), default=5)
        lines += [f"  {c.topic:<{width}}  {c.messages:>7}  {c.schema} ({c.encoding})" for c in self.channels]
        return "\n".join(lines)


def info(path: str | Path) -> RecordingInfo:
    """Summarize a recording: channels, message counts, chunks, time span and metadata names.

    A complete file is summarized from its summary section; an incomplete one is scanned up to its last
    complete chunk.

    Raises:
        RecordingError: `path` is missing or not MCAP.
    """
    from mcap.records import Channel, Message, Metadata, Schema

    p = _check_mcap(path)
    with open(p, "rb") as f:
        summary = _summary(f)
        if summary is not None and summary.statistics is not None:
            st = summary.statistics
            from mcap.reader import make_reader

            f.seek(0)
            names = tuple(m.name for m in make_reader(f).iter_metadata())
            chans = tuple(ChannelInfo(c.topic, summary.schemas[c.schema_id].name if c.schema_id else "",
                                      c.message_encoding, int(st.channel_message_counts.get(c.id, 0)))
                          for c in sorted(summary.channels.values(), key=lambda c: c.id))
            n = int(st.message_count)
            return RecordingInfo(p, True, chans, n, int(st.chunk_count),
                                 st.message_start_time / _NS_PER_S if n else math.nan,
                                 st.message_end_time / _NS_PER_S if n else math.nan, names)
        f.seek(0)
        salvage = _Salvage(f)
        schemas: dict[int, str] = {}
        channels: dict[int, Channel] = {}
        counts: dict[int, int] = {}
        names_list: list[str] = []
        t0, t1 = math.inf, -math.inf
        for record in salvage:
            if isinstance(record, Schema):
                schemas[record.id] = record.name
            elif isinstance(record, Channel):
                channels.setdefault(record.id, record)
            elif isinstance(record, Message):
                counts[record.channel_id] = counts.get(record.channel_id, 0) + 1
                t0, t1 = min(t0, record.log_time), max(t1, record.log_time)
            elif isinstance(record, Metadata):
                names_list.append(record.name)
    chans = tuple(ChannelInfo(c.topic, schemas.get(c.schema_id, ""), c.message_encoding, counts.get(i, 0))
                  for i, c in sorted(channels.items()))
    n = sum(counts.values())
    return RecordingInfo(p, salvage.complete, chans, n, salvage.chunks, t0 / _NS_PER_S if n else math.nan,
                         t1 / _NS_PER_S if n else math.nan, tuple(names_list))


def _summary(f: IO[bytes]):
    """The summary section of a complete file, or None (no footer, or a file cut short)."""
    from mcap.reader import make_reader

    if _size(f) < 2 * len(MCAP_MAGIC):
        return None
    f.seek(-len(MCAP_MAGIC), 2)
    if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
        return None
    f.seek(0)
    try:
        return make_reader(f).get_summary()
    except Exception:  # a footer that points nowhere: treat the file as incomplete
        return None


def _size(f: IO[bytes]) -> int:
    pos = f.tell()
    f.seek(0, 2)
    size = f.tell()
    f.seek(pos)
    return size


# ------------------------------------------------------------------------------------------------ reader

def _json_decoder_factory():
    from mcap.decoder import DecoderFactory

    class JsonDecoderFactory(DecoderFactory):
        def decoder_for(self, message_encoding, schema):
            return json.loads if message_encoding == "json" else None

    return JsonDecoderFactory()


def read_messages(path: str | Path, topics: str | Iterable[str] | None = None) -> Iterator[tuple[str, float, Any]]:
    """(topic, time [s], decoded message) of every message (on `topics`), in time order.

    Protobuf messages are decoded by ``mcap-protobuf-support``'s decoder (Foxglove message objects), JSON
    ones to dicts. Reads complete files through the seeking reader.

    Raises:
        RecordingError: The file is missing, not MCAP, or incomplete (recover it first).
    """
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    p = _check_mcap(path)
    with open(p, "rb") as f:
        if _summary(f) is None:
            raise RecordingError(f"recording {str(p)!r} is incomplete (its writer did not finish); "
                                 "salvage it first with `sqkf recording recover`")
        f.seek(0)
        reader = make_reader(f, decoder_factories=[DecoderFactory(), _json_decoder_factory()])
        for _schema, channel, message, decoded in reader.iter_decoded_messages(topics=topics, log_time_order=True):
            yield channel.topic, message.log_time / _NS_PER_S, decoded


def read_poses(path: str | Path, frame: str, topic: str = "/tf") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The poses of one frame from the FrameTransforms on `topic`.

    Returns:
        (t (N,) [s], xyz (N, 3) [m], yaw (N,) [rad] in (−π, π]).

    Raises:
        RecordingError: As :func:`read_messages`, or no transform of `frame` on `topic`.
    """
    t, xyz, yaw = [], [], []
    for _topic, time, m in read_messages(path, topic):
        if m.child_frame_id != frame:
            continue
        q = m.rotation
        t.append(time)
        xyz.append((m.translation.x, m.translation.y, m.translation.z))
        yaw.append(math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z)))
    if not t:
        raise RecordingError(f"no transform of frame {frame!r} on topic {topic!r} in {str(path)!r}")
    return np.asarray(t), np.asarray(xyz, dtype=float).reshape(-1, 3), np.asarray(yaw)


def read_json(path: str | Path, topic: str) -> tuple[np.ndarray, list[dict[str, Any]]]:
    """(t (N,) [s], messages) of a JSON topic.

    Raises:
        RecordingError: As :func:`read_messages`, or no message on `topic`.
    """
    t, out = [], []
    for _topic, time, m in read_messages(path, topic):
        if not isinstance(m, dict):
            raise RecordingError(f"topic {topic!r} in {str(path)!r} is not a JSON channel")
        t.append(time)
        out.append(m)
    if not t:
        raise RecordingError(f"no message on topic {topic!r} in {str(path)!r}")
    return np.asarray(t), out


def read_laser_scans(path: str | Path, topic: str = "/laser") -> tuple[np.ndarray, np.ndarray, tuple[float, float]]:
    """(t (N,) [s], ranges (N, beams) [m] (+inf: no return), (start_angle, end_angle) [rad]) of a LaserScan topic.

    Raises:
        RecordingError: As :func:`read_messages`, no scan on `topic`, or scans of different lengths.
    """
    t, ranges, angles = [], [], None
    for _topic, time, m in read_messages(path, topic):
        t.append(time)
        ranges.append(list(m.ranges))
        angles = (m.start_angle, m.end_angle)
    if not t:
        raise RecordingError(f"no laser scan on topic {topic!r} in {str(path)!r}")
    if len({len(r) for r in ranges}) != 1:
        raise RecordingError(f"the scans on {topic!r} have different numbers of beams")
    return np.asarray(t), np.asarray(ranges, dtype=float), angles


def read_metadata(path: str | Path) -> dict[str, dict[str, str]]:
    """Metadata records by name (``sqkf/run``, ``sqkf/versions``), from a complete or an incomplete file.

    Raises:
        RecordingError: The file is missing or not MCAP.
    """
    from mcap.records import Metadata

    p = _check_mcap(path)
    with open(p, "rb") as f:
        return {r.name: dict(r.metadata) for r in _Salvage(f) if isinstance(r, Metadata)}
