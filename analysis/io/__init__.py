"""Files a run writes and reads back: MCAP recordings (Foxglove schemas) and the recorder of planar rounds."""

from analysis.io.recording import (
    ChannelInfo,
    Entity,
    Primitive,
    Recorder,
    RecordingError,
    RecordingInfo,
    RecoveryReport,
    info,
    read_json,
    read_laser_scans,
    read_messages,
    read_metadata,
    read_poses,
    recover,
)

__all__ = [
    "ChannelInfo",
    "Entity",
    "Primitive",
    "Recorder",
    "RecordingError",
    "RecordingInfo",
    "RecoveryReport",
    "info",
    "read_json",
    "read_laser_scans",
    "read_messages",
    "read_metadata",
    "read_poses",
    "recover",
]
