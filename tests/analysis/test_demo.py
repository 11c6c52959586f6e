"""The README's main job, on a tiny budget: every promised file appears and is readable."""

import json

import av

from analysis.recording import read_messages
from tests.analysis.test_cli import sqkf


def test_demo_writes_figures_video_and_recording(tmp_path):
    out = tmp_path / "demo"
    proc = sqkf("demo", "--out", str(out), "--rounds", "40", "--seconds", "1.5", cwd=tmp_path, timeout=600)
    assert proc.returncode == 0, proc.stderr
    for name in ("train/learning_curve.png", "train/filter_trace.png", "train/qtables.npz", "planar_rollout.png",
                 "mujoco_odometry.png", "mujoco.mp4", "mujoco.mcap", "summary.json"):
        assert (out / name).is_file(), name
    summary = json.loads((out / "summary.json").read_text())
    with av.open(str(out / "mujoco.mp4")) as c:
        assert sum(1 for _ in c.decode(video=0)) == summary["mujoco"]["frames"] > 0
    topics = {t for t, _, _ in read_messages(out / "mujoco.mcap")}
    assert {"/tf", "/decision", "/slip", "/reward"} <= topics
    assert len(summary["mujoco"]["actions"]) == 3 and len(set(summary["mujoco"]["actions"])) == 3


def test_demo_refuses_a_non_empty_directory(tmp_path):
    out = tmp_path / "demo"
    out.mkdir()
    (out / "keep.txt").write_text("x")
    proc = sqkf("demo", "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 2 and "already exists and is not empty" in proc.stderr
    assert [p.name for p in out.iterdir()] == ["keep.txt"]
