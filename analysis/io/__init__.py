"""Files a run writes and reads back: MCAP recordings (Foxglove schemas) and the recorder of planar rounds."""

from analysis.io.recording import (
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
