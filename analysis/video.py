"""MP4 video from rendered frames, through PyAV (FFmpeg's libraries ship in its wheel)."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import numpy as np

from sqkf.atomic import atomic_open


def write_mp4(frames: Iterable[np.ndarray], path: str | Path, fps: int = 30) -> int:
    """Encode RGB uint8 frames of shape (H, W, 3) as H.264 MP4; returns the number of frames.

    H and W must be even (a yuv420p requirement). The file appears atomically when encoding is done.
    """
    import av

    count = 0
    with atomic_open(path, "wb") as f:
        container = av.open(f, mode="w", format="mp4")
        stream = None
        for frame in frames:
            if stream is None:
                h, w = frame.shape[:2]
                if h % 2 or w % 2:
                    raise ValueError(f"frame size {w}x{h} must be even for yuv420p H.264")
                codec = "libx264" if "libx264" in av.codecs_available else "mpeg4"
                stream = container.add_stream(codec, rate=fps)
                stream.width, stream.height, stream.pix_fmt = w, h, "yuv420p"
                if codec == "libx264":
                    stream.options = {"crf": "23", "preset": "veryfast"}
            for packet in stream.encode(av.VideoFrame.from_ndarray(np.ascontiguousarray(frame), format="rgb24")):
                container.mux(packet)
            count += 1
        if stream is not None:
            for packet in stream.encode():
                container.mux(packet)
        container.close()
    return count
