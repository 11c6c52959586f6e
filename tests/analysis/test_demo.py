"""`sqkf demo` on tiny budgets: every promised file appears and is valid; bad options write nothing.

Also the MP4 writer's own checks (frame count, size, odd sizes refused), which the demo's video relies on.
"""

import json
import math

import av
import numpy as np
import pytest
from PIL import Image

from analysis import demo
from analysis.io.recording import info, read_json, read_laser_scans, read_messages, read_poses
from analysis.video import write_mp4

TINY = ["--rounds", "30", "--decisions", "1", "--seconds", "1", "--size", "128x96", "--speedup", "40"]


@pytest.fixture(scope="module")
def tiny_demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo") / "run"
    import contextlib
    import io

    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert demo.cli(["--out", str(out), *TINY]) == 0
    return out, printed.getvalue(), json.loads((out / "summary.json").read_text())


def test_every_promised_file_is_there_and_listed(tiny_demo):
    out, printed, summary = tiny_demo
    for name, _what in demo.OUTPUTS:
        assert (out / name).exists(), name
        assert str(out / name) in printed, name
    for name in ("config.json", "metrics.csv", "qtables.npz", "checkpoint.npz"):
        assert (out / "train" / name).is_file(), name
    for png in [name for name, _ in demo.OUTPUTS if name.endswith(".png")]:
        with Image.open(out / png) as image:
            image.verify()
        with Image.open(out / png) as image:
            assert image.size[0] >= 300 and image.size[1] >= 200, png
    assert summary["mujoco"]["decisions"] == 1
    assert "approach collisions robot-robot" in printed and "s simulated" in printed
    assert f"{summary['mujoco']['approaches_docked']} of {summary['mujoco']['approaches']} approaches docked" in printed
    assert "decision 1: chose" in printed


def test_video_decodes_to_the_frames_and_size_asked_for(tiny_demo):
    out, _printed, summary = tiny_demo
    with av.open(str(out / "mujoco.mp4")) as container:
        frames = [f.to_ndarray(format="rgb24") for f in container.decode(video=0)]
    assert len(frames) == summary["mujoco"]["video"]["frames"] > 2
    assert frames[0].shape == (96, 128, 3)
    # a frame every 40 / (10 fps * 0.1 s) = 40 control steps, plus the start and the end frame
    assert len(frames) == summary["mujoco"]["control_steps"] // 40 + 2
    assert frames[0].std() > 5 and not np.array_equal(frames[0], frames[-1])


def test_recording_reads_back_with_every_channel_and_the_round_it_recorded(tiny_demo):
    out, _printed, summary = tiny_demo
    names = ("p3at", "p3dx_1", "p3dx_2")
    expected = {"/tf", "/scene", "/phase", "/slip", "/decision", "/reward", "/state", "/estimate/box",
                *(f"/estimate/{n}" for n in names), *(f"/laser/{n}" for n in names)}
    summary_info = info(out / "mujoco.mcap")
    assert summary_info.complete
    counts = {c.topic: c.messages for c in summary_info.channels}
    assert set(counts) == expected
    assert counts == summary["mujoco"]["recording_messages"]
    decoded = {}
    for topic, _t, _message in read_messages(out / "mujoco.mcap"):
        decoded[topic] = decoded.get(topic, 0) + 1
    assert decoded == counts
    k = summary["mujoco"]["decisions"]
    assert counts["/decision"] == counts["/reward"] == k
    assert counts["/state"] == counts["/scene"] == counts["/estimate/box"] == k + 1
    assert counts["/slip"] == summary["mujoco"]["control_steps"] + k + 1
    scans = sum(counts[f"/laser/{n}"] for n in names)
    assert counts["/tf"] == 4 * counts["/slip"] + scans and counts["/estimate/p3at"] == counts["/slip"]
    # the laser runs at 5 Hz, the control steps at 10 Hz: about one new scan every other step
    assert 0.3 * counts["/slip"] < counts["/laser/p3at"] < 0.7 * counts["/slip"]
    _t, ranges, angles = read_laser_scans(out / "mujoco.mcap", "/laser/p3dx_1")
    assert ranges.shape[1] == 181 and angles == pytest.approx((-math.pi / 2, math.pi / 2))
    assert np.isinf(ranges).any() and (ranges[np.isfinite(ranges)] < 1.5).all()
    # the box pose recorded after the step is the one the reward measured: its distance to the goal matches
    _t, rewards = read_json(out / "mujoco.mcap", "/reward")
    _t, xyz, _yaw = read_poses(out / "mujoco.mcap", "box")
    _t, decisions = read_json(out / "mujoco.mcap", "/decision")
    from analysis.evaluate import experiment_task
    from tasks.box_task import BoxPushingTask
    from tasks.layout import LayoutStream

    goal = LayoutStream(experiment_task(BoxPushingTask()), 0, "evaluation").take(1)[0].goal
    assert math.isclose(math.hypot(xyz[-1, 0] - goal[0], xyz[-1, 1] - goal[1]), rewards[-1]["goal_distance"],
                        abs_tol=1e-9)
    assert rewards[-1]["g"] == summary["mujoco"]["rewards"][-1]
    assert list(decisions[0]["choice"].values()) == summary["mujoco"]["joint_actions"][0]
    # the robots that moved approached, then everyone pushed together
    _t, phases = read_json(out / "mujoco.mcap", "/phase")
    seen = {p for message in phases for p in message.values()}
    assert "push" in seen
    if any(rewards[0]["moved"]):
        assert "approach" in seen


def test_the_same_seed_gives_the_same_round(tiny_demo, tmp_path, capsys):
    out, _printed, summary = tiny_demo
    again = tmp_path / "again"
    assert demo.cli(["--out", str(again), *TINY]) == 0
    capsys.readouterr()
    assert json.loads((again / "summary.json").read_text())["mujoco"] == summary["mujoco"]
    for frame in ("box", "p3at", "p3dx_1", "p3dx_2"):
        first, second = read_poses(out / "mujoco.mcap", frame), read_poses(again / "mujoco.mcap", frame)
        for a, b in zip(first, second, strict=True):
            np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(("argv", "message"), [
    (["--rounds", "0"], "--rounds must be an integer >= 1"),
    (["--decisions", "0"], "--decisions must be an integer in 1..20"),
    (["--seconds", "0.1"], "--seconds must lie in [0.5, 120]"),
    (["--size", "129x96"], "video width must be an even number"),
    (["--camera", "side"], "unknown camera 'side'"),
    (["--speedup", "0.5"], "--speedup must be a number in [1, 1000]"),
    (["--fps", "0"], "--fps must be an integer in 1..60"),
    (["--state", "perceived"], "unknown state source 'perceived'; accepted: sensed, privileged"),
])
def test_bad_options_are_one_line_exit_2_and_write_nothing(tmp_path, capsys, argv, message):
    out = tmp_path / "run"
    assert demo.cli(["--out", str(out), *argv]) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(err) == 1 and message in err[0], err
    assert not out.exists() and not list(tmp_path.iterdir())


def test_a_used_directory_is_refused_untouched(tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    (out / "keep.txt").write_text("x")
    assert demo.cli(["--out", str(out)]) == 2
    assert "already exists and is not empty" in capsys.readouterr().err
    assert [p.name for p in out.iterdir()] == ["keep.txt"]


def test_mp4_has_all_frames(tmp_path):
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
