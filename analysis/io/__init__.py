"""Files a run writes and reads back: MCAP recordings (Foxglove schemas) and the recorders of planar and MuJoCo
rounds (:mod:`analysis.io.planar_recording`, :mod:`analysis.io.mujoco_recording`)."""

from analysis.io.recording import (
    ChannelInfo,
    Entity,
    Primitive,
    Recorder,
    RecordingError,
    RecordingInfo,
    RecoveryReport,
    check_new_recording,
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
    "check_new_recording",
    "info",
    "read_json",
    "read_laser_scans",
    "read_messages",
    "read_metadata",
    "read_poses",
    "recover",
]
