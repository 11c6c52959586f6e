import math

import numpy as np
import pytest

from analysis.recording import Recorder, read_messages, yaw_quaternion
from analysis.video import write_mp4


def test_mcap_round_trip(tmp_path):
    path = tmp_path / "run.mcap"
    with Recorder(path) as rec:
        for k in range(5):
            rec.pose(0.1 * k, "box", x=float(k), y=0.0, z=0.25, yaw=0.1 * k)
            rec.event(0.1 * k, "/reward", {"global": float(k), "terms": {"progress": 1.0}})
    msgs = read_messages(path)
    assert [m[0] for m in msgs].count("/tf") == 5
    tf = [m for m in msgs if m[0] == "/tf"][-1][2]
    assert tf["child_frame_id"] == "box" and tf["translation"]["x"] == 4.0
    q = tf["rotation"]
    assert math.isclose(2 * math.atan2(q["z"], q["w"]), 0.4)
    assert [m[2]["global"] for m in msgs if m[0] == "/reward"] == [0.0, 1.0, 2.0, 3.0, 4.0]


def test_yaw_quaternion_is_unit():
    q = yaw_quaternion(1.3)
    assert math.isclose(sum(v * v for v in q.values()), 1.0)


def test_mp4_has_all_frames(tmp_path):
    import av

    frames = [np.full((48, 64, 3), 10 * k, np.uint8) for k in range(12)]
    path = tmp_path / "v.mp4"
    assert write_mp4(frames, path, fps=12) == 12
    with av.open(str(path)) as c:
        decoded = list(c.decode(video=0))
    assert len(decoded) == 12
    assert decoded[0].width == 64 and decoded[0].height == 48


def test_mp4_odd_size_is_rejected_and_leaves_no_file(tmp_path):
    path = tmp_path / "v.mp4"
    with pytest.raises(ValueError, match="must be even"):
        write_mp4([np.zeros((47, 64, 3), np.uint8)], path)
    assert not path.exists() and not list(tmp_path.iterdir())
