"""MCAP recordings that Foxglove shows: poses as ``foxglove.FrameTransform``, rewards and decisions as JSON.

Messages are JSON-encoded against JSON Schemas named after Foxglove's well-known schemas, which Foxglove's
3D and plot panels understand. Chunks are small (64 KiB), so a recorder killed mid-run loses little: the
complete chunks before it stay readable by a streaming reader.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

FRAME_TRANSFORM_SCHEMA = {
    "type": "object",
    "title": "foxglove.FrameTransform",
    "properties": {
        "timestamp": {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}},
        "parent_frame_id": {"type": "string"},
        "child_frame_id": {"type": "string"},
        "translation": {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}},
        "rotation": {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}},
    },
}


def yaw_quaternion(yaw: float) -> dict[str, float]:
    """Quaternion (x, y, z, w) of a rotation by `yaw` [rad] about z."""
    return {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2), "w": math.cos(yaw / 2)}


class Recorder:
    """Write a run's poses and events to an MCAP file.

    Args:
        path: Output `.mcap` file.
        chunk_size: Bytes per chunk; small chunks lose little when the writer is killed.
    """

    def __init__(self, path: str | Path, chunk_size: int = 64 * 1024) -> None:
        from mcap.writer import Writer

        self.path = Path(path)
        self._file = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        self._writer = Writer(self._file, chunk_size=chunk_size)
        self._writer.start(profile="", library="sqkf-testbed")
        self._tf_schema = self._writer.register_schema(
            "foxglove.FrameTransform", "jsonschema", json.dumps(FRAME_TRANSFORM_SCHEMA).encode())
        self._channels: dict[str, int] = {}
        self._json_schemas: dict[str, int] = {}

    def _channel(self, topic: str, schema_id: int) -> int:
        if topic not in self._channels:
            self._channels[topic] = self._writer.register_channel(topic, "json", schema_id)
        return self._channels[topic]

    def _write(self, topic: str, schema_id: int, t: float, message: dict[str, Any]) -> None:
        ns = int(round(t * 1e9))
        self._writer.add_message(self._channel(topic, schema_id), log_time=ns, publish_time=ns,
                                 data=json.dumps(message).encode())

    def pose(self, t: float, child: str, x: float, y: float, z: float, yaw: float, parent: str = "world") -> None:
        """A planar pose as a FrameTransform on topic ``/tf``."""
        ns = int(round(t * 1e9))
        self._write("/tf", self._tf_schema, t, {
            "timestamp": {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000},
            "parent_frame_id": parent, "child_frame_id": child,
            "translation": {"x": x, "y": y, "z": z}, "rotation": yaw_quaternion(yaw)})

    def event(self, t: float, topic: str, message: dict[str, Any]) -> None:
        """Any JSON message (rewards, decisions, slip ratios) on `topic`."""
        if topic not in self._json_schemas:
            schema = {"type": "object", "title": topic.strip("/").replace("/", "."),
                      "properties": {k: {} for k in message}}
            self._json_schemas[topic] = self._writer.register_schema(
                topic.strip("/").replace("/", "."), "jsonschema", json.dumps(schema).encode())
        self._write(topic, self._json_schemas[topic], t, message)

    def close(self) -> None:
        self._writer.finish()
        self._file.close()

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_messages(path: str | Path) -> list[tuple[str, float, dict[str, Any]]]:
    """(topic, time [s], message) for every message, in log-time order."""
    from mcap.reader import make_reader

    out = []
    with open(path, "rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages(log_time_order=True):
            out.append((channel.topic, message.log_time / 1e9, json.loads(message.data)))
    return out
