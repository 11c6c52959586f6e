"""`sqkf video`: MP4s that decode (PyAV) to the expected frame count and size, overlays and insets, and
one-line exit-2 errors that write nothing."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import av
import numpy as np
import pytest

from analysis import video_cli
from analysis.io.planar_recording import record_round
from analysis.video import overlay_text, picture_in_picture, planar_frame_count
from sqkf import make_learner
from tasks.box_task import BoxPushingTask
from tasks.planar import PlanarWorld


def _decode(path: Path) -> list[np.ndarray]:
    with av.open(str(path)) as container:
        return [f.to_ndarray(format="rgb24") for f in container.decode(video=0)]


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("rec") / "round.mcap"
    world = PlanarWorld(task=BoxPushingTask(max_decision_steps=6))
    rng = np.random.default_rng(5)
    record_round(world, make_learner("sqkf", world.spec, rng), rng, path, seed=5)
    return path


def test_planar_video_of_a_recording_has_one_frame_per_step_and_sub_step(recording, tmp_path, capsys):
    out = tmp_path / "round.mp4"
    argv = [str(recording), "--out", str(out), "--size", "160x128", "--frames-per-step", "3", "--fps", "6"]
    assert video_cli.main([*argv, "--no-progress"]) == 0
    frames = _decode(out)
    assert len(frames) == planar_frame_count(6, 3) == 19
    assert frames[0].shape == (128, 160, 3)
    assert "19 frames, 160x128, 6 fps" in capsys.readouterr().out
    assert not np.array_equal(frames[1], frames[-1])  # the box moves


def test_planar_video_of_a_run_records_its_greedy_round_first(tmp_path, capsys):
    from analysis.config import TrainConfig
    from analysis.io.recording import read_json
    from analysis.train import train

    config = dataclasses.replace(TrainConfig(), rounds=2, checkpoint_every=2,
                                 task=BoxPushingTask(max_decision_steps=4))
    train(config, tmp_path / "run", progress=False)
    assert video_cli.main([str(tmp_path / "run"), "--size", "96x96", "--frames-per-step", "1",
                           "--no-progress"]) == 0
    _t, decisions = read_json(tmp_path / "run" / "video_planar.mcap", "/decision")
    frames = _decode(tmp_path / "run" / "video_planar.mp4")
    assert len(frames) == 1 + len(decisions) and frames[0].shape == (96, 96, 3)
    out = tmp_path / "learn.mp4"
    assert video_cli.main([str(tmp_path / "run"), "--learn", "--out", str(out), "--size", "96x96",
                           "--frames-per-step", "1", "--no-progress"]) == 0
    _t, decisions = read_json(out.with_suffix(".mcap"), "/decision")
    _t, filters = read_json(out.with_suffix(".mcap"), "/filter")  # the continuing learner's filters
    assert len(filters) == len(decisions) == len(_decode(out)) - 1


def test_mujoco_video_has_the_scheduled_frames_with_two_views_and_an_inset(tmp_path, capsys):
    out = tmp_path / "mj.mp4"
    # 0.4 s at dt = 0.1 s and 5 fps: a frame every 2 control steps, 2 frames.
    assert video_cli.main(["--world", "mujoco", "--scripted", "--actions", "0,3,1", "--seconds", "0.4", "--fps", "5",
                           "--size", "128x96", "--camera", "both", "--pip", "p3dx_1", "--out", str(out),
                           "--still", str(tmp_path / "last.png"), "--no-progress"]) == 0
    frames = _decode(out)
    from PIL import Image

    with Image.open(tmp_path / "last.png") as still:
        assert still.size == (128, 96)
    text = capsys.readouterr().out
    assert re.search(r"2 frames, 128x96, 5 fps \(scripted push, joint action \(0, 3, 1\)", text), text
    assert len(frames) == 2 and frames[0].shape == (96, 128, 3)


def test_mujoco_decision_round_captures_frames_inside_the_control_steps(tmp_path, capsys):
    from tasks.mujoco.decision_world import MujocoDecisionWorld

    world = MujocoDecisionWorld()
    world.reset(np.random.default_rng(7))
    start = world.env.task.episode_parameters["pushing_locations"]  # keeping them: a push, no approach
    out = tmp_path / "round.mp4"
    assert video_cli.main(["--world", "mujoco", "--actions", ",".join(map(str, start)), "--seed", "7",
                           "--decisions", "1", "--fps", "10", "--speedup", "10", "--size", "96x64",
                           "--out", str(out), "--no-progress"]) == 0
    text = capsys.readouterr().out
    match = re.search(r"(\d+) frames, 96x64, 10 fps \(1 decisions, (\d+) control steps, a frame every 10", text)
    assert match, text
    frames, steps = int(match[1]), int(match[2])
    assert steps >= 30 and frames == 1 + steps // 10 == len(_decode(out))  # the reset's frame, then every 10


def test_overlay_changes_only_its_corner_and_the_inset_lands_where_asked():
    frame = np.full((120, 160, 3), 200, np.uint8)
    out = overlay_text(frame, ["decision 3/10", "g = +0.25"], corner="top-left", font_px=10)
    changed = np.argwhere((out != frame).any(axis=2))
    assert changed.size and changed[:, 0].max() < 60 and changed[:, 1].max() < 100
    inset = np.zeros((20, 30, 3), np.uint8)
    pip = picture_in_picture(frame, inset, corner="bottom-right", border=2)
    assert (pip[-22:-2, -32:-2] == 0).all() and (pip[-24, -34:] == 255).all() and (pip[:90] == 200).all()


@pytest.mark.parametrize("argv, message", [
    (["x.mcap"], "no run directory or recording"),
    (["--world", "mujoco", "--actions", "0,0,1"], "two robots at one pushing location"),
    (["--world", "mujoco"], "needs exactly one of RUN_DIR"),
    (["--size", "161x120", "x.mcap"], "must be an even number"),
    (["--world", "mujoco", "--actions", "0,3,1", "--camera", "side"], "invalid choice"),
    (["--world", "mujoco", "--actions", "0,3,1", "--speedup", "0.5"], "speedup must be a number in [1, 1000]"),
])
def test_video_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, monkeypatch, capsys, argv, message):
    monkeypatch.chdir(tmp_path)
    try:
        code = video_cli.main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], err
    assert not list(tmp_path.iterdir())
