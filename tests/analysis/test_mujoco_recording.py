"""MuJoCo recordings of `sqkf evaluate --world mujoco --record` and `sqkf train --world mujoco --record`.

Each recording is read back through the mcap library's own reader with mcap-protobuf-support's decoder; the
message counts are checked against the decision and control steps taken, and the poses against the
simulation's, which an unrecorded replay of the same trial observes through the world's own hook (so the
same check shows that recording changes nothing). One or two short decisions per round, perfect sensors.
"""

import csv
import dataclasses
import io
import json
import math
from contextlib import redirect_stderr, redirect_stdout

import numpy as np
import pytest

from analysis.cli import main
from analysis.config import MujocoSettings, TrainConfig
from analysis.io.recording import info
from analysis.train import train
from tasks.box_task import BoxPushingTask

NAMES = ("p3at", "p3dx_1", "p3dx_2")
SEED = 5


def _decode(path):
    """{topic: [(log_time [ns], decoded message)]} through mcap's reader and the protobuf decoder (+ JSON)."""
    from mcap.decoder import DecoderFactory as Base
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    class Json(Base):
        def decoder_for(self, message_encoding, schema):
            return json.loads if message_encoding == "json" else None

    out = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory(), Json()])
        for _schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            out.setdefault(channel.topic, []).append((message.log_time, decoded))
    return out


def _yaw(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def _frames(messages, frame):
    """(N, 3) x, y, yaw of `frame` on /tf, in order."""
    return np.array([(m.translation.x, m.translation.y, _yaw(m.rotation)) for _t, m in messages["/tf"]
                     if m.child_frame_id == frame])


def _run(argv):
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def planar_run(tmp_path_factory):
    run = tmp_path_factory.mktemp("planar") / "run"
    train(TrainConfig(rounds=30, seed=1, eval_every=0, checkpoint_every=0, mujoco=MujocoSettings(push_duration=1.0)),
          run, progress=False, write_figures=False)
    return run


def _replay_first_trial(run, max_steps, state="privileged"):
    """Trial 0 of ``evaluate_mujoco(run, trials=1, policy="threshold", preset="perfect", seed=SEED)``, played
    unrecorded with a hook that notes each control step's true box and robot poses."""
    from analysis.evaluate import experiment_task, mujoco_trial
    from analysis.factory import build_mujoco_world
    from sqkf import GreedyPolicy, ThresholdKeepPolicy
    from tasks.layout import LayoutStream

    config = TrainConfig(mujoco=MujocoSettings(push_duration=1.0))
    settings = dataclasses.replace(config.mujoco, state=state, preset="perfect")
    task = dataclasses.replace(experiment_task(config.task), max_decision_steps=max_steps)
    policy = ThresholdKeepPolicy(GreedyPolicy.from_file(str(run / "qtables.npz"), task.spec), 0.0)
    world = build_mujoco_world(task, settings)
    seen = []

    def note(_timestep):
        env = world.env
        seen.append((env.task.box_pose(env.physics).copy(), env.task.true_poses(env.physics).copy()))

    world.on_control_step = note
    layout = LayoutStream(task, SEED, "evaluation").take(1)[0]
    row, decisions, _path = mujoco_trial(world, policy, np.random.default_rng(SEED), layout, 0, True)
    return row, decisions, seen, world


@pytest.fixture(scope="module")
def evaluated(planar_run, tmp_path_factory):
    root = tmp_path_factory.mktemp("evaluate")
    rec, out = root / "trial0.mcap", root / "out"
    code, printed, err = _run(["evaluate", str(planar_run), "--world", "mujoco", "--trials", "1", "--max-steps", "2",
                               "--preset", "perfect", "--state", "privileged", "--seed", str(SEED), "--out", str(out),
                               "--record", str(rec), "--no-progress"])
    assert code == 0, err
    assert f"recording of trial 0: {rec}" in printed
    return rec, out, _replay_first_trial(planar_run, 2)


def test_evaluate_recording_reads_back_with_every_channel_and_the_steps_taken(evaluated):
    rec, out, (_row, decisions, seen, _world) = evaluated
    messages = _decode(rec)
    expected = {"/tf", "/scene", "/phase", "/slip", "/decision", "/reward", "/state", "/estimate/box",
                *(f"/estimate/{n}" for n in NAMES), *(f"/laser/{n}" for n in NAMES)}
    assert set(messages) == expected  # no /filter (greedy tables), no /camera (privileged state)
    counts = {t: len(m) for t, m in messages.items()}
    assert counts == {c.topic: c.messages for c in info(rec).channels}
    k, c = len(decisions), len(seen)
    assert k >= 1 and c > 10
    assert counts["/decision"] == counts["/reward"] == k
    assert counts["/state"] == counts["/scene"] == counts["/estimate/box"] == k + 1
    for n in NAMES:
        assert counts["/slip"] == counts[f"/estimate/{n}"] == c + k + 1
    scans = sum(counts[f"/laser/{n}"] for n in NAMES)
    assert counts["/tf"] == 4 * (c + k + 1) + scans
    rows = list(csv.DictReader((out / "decisions.csv").open()))
    assert [d["choice"] for _t, d in messages["/decision"]] == [
        dict(zip(NAMES, map(int, r["actions"].split()), strict=True)) for r in rows]
    assert [float(r["reward"]) for r in rows] == [m["g"] for _t, m in messages["/reward"]]
    meta = json.loads(next(iter(_metadata(rec)))["config"])
    assert meta["evaluate"]["record_trial"] == 0 and meta["world"]["name"] == "mujoco"


def _metadata(path):
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        return [dict(m.metadata) for m in make_reader(f).iter_metadata() if m.name == "sqkf/run"]


def test_evaluate_recording_poses_equal_the_simulation_and_change_nothing(evaluated):
    rec, out, (row, decisions, seen, _world) = evaluated
    messages = _decode(rec)
    box, robots = _frames(messages, "box"), [_frames(messages, n) for n in NAMES]
    # recorded: the start, then each decision's control steps and the pose after its settling steps
    control = np.array([s[0] for s in seen])
    boundaries = len(box) - len(control)
    assert boundaries == len(decisions) + 1
    is_control = np.ones(len(box), dtype=bool)
    is_control[0] = False
    t_box = np.array([t for t, m in messages["/tf"] if m.child_frame_id == "box"])
    t_reward = {t for t, _m in messages["/reward"]}
    # the pose after a decision is the last box pose at that decision's /reward time
    for t in t_reward:
        is_control[np.flatnonzero(t_box == t)[-1]] = False
    np.testing.assert_allclose(box[is_control], control, atol=1e-9)
    for i, frames in enumerate(robots):
        np.testing.assert_allclose(frames[is_control], np.array([s[1][i] for s in seen]), atol=1e-9)
    after = box[~is_control][1:]
    np.testing.assert_allclose(after[:, :2], [(d["box_x"], d["box_y"]) for d in decisions], atol=1e-9)
    np.testing.assert_allclose(np.cos(after[:, 2] - [d["box_yaw"] for d in decisions]), 1.0, atol=1e-12)
    recorded_row = next(csv.DictReader((out / "trials.csv").open()))
    replayed = {k: str(v) for k, v in row.items() if k != "wall_time_s"}
    assert {k: v for k, v in recorded_row.items() if k != "wall_time_s"} == replayed


def test_plot_commands_draw_the_mujoco_recording(evaluated, tmp_path):
    from analysis.figures_round import load_round

    rec, _out, (_row, decisions, _seen, _world) = evaluated
    rnd = load_round(rec)
    assert len(rnd.actions) == len(decisions) and rnd.box_poses.shape == (len(decisions) + 1, 3)
    np.testing.assert_allclose(rnd.box_poses[1:, :2], [(d["box_x"], d["box_y"]) for d in decisions], atol=1e-9)
    assert len(rnd.path_poses) > 10 * len(rnd.box_poses)  # the whole path, one pose per control step
    for command, suffix in (("trajectory", "trajectory"), ("actions", "actions")):
        png = tmp_path / f"{suffix}.png"
        code, printed, err = _run(["plot", command, str(rec), "--out", str(png)])
        assert code == 0, err
        assert png.stat().st_size > 10_000 and f"{len(decisions)} decisions" in printed


@pytest.fixture(scope="module")
def trained(planar_run, tmp_path_factory):
    root = tmp_path_factory.mktemp("train")
    rec, run = root / "round.mcap", root / "ft"
    code, printed, err = _run(["train", "--world", "mujoco", "--rounds", "2", "--seed", "1",
                               "--task.max-decision-steps", "1", "--mujoco.preset", "perfect",
                               "--mujoco.state", "privileged", "--mujoco.push-duration", "1",
                               "--init-qtables", str(planar_run), "--run-dir", str(run), "--no-progress",
                               "--record", str(rec)])
    assert code == 0, err
    assert f"recording: {rec}" in printed
    return rec, run


def test_train_records_the_last_round_with_the_learners_filters(trained):
    rec, run = trained
    messages = _decode(rec)
    assert {"/filter", "/decision", "/reward", "/state", "/scene", "/tf", "/slip"} <= set(messages)
    metrics = list(csv.DictReader((run / "metrics.csv").open()))
    k = int(metrics[-1]["steps"])
    assert len(messages["/decision"]) == len(messages["/reward"]) == len(messages["/filter"]) == k
    assert len(messages["/state"]) == k + 1
    assert math.isclose(sum(m["g"] for _t, m in messages["/reward"]), float(metrics[-1]["return"]), abs_tol=1e-12)
    meta = json.loads(_metadata(rec)[0]["config"])
    assert meta["round"] == 1 and meta["train"]["world"] == "mujoco"
    with np.load(run / "trace.npz") as trace:  # the run's own record of the last steps' g and r_i
        np.testing.assert_array_equal([m["g"] for _t, m in messages["/reward"]], trace["global_reward"][-k:])
        recorded = [[m["local_rewards"][n] for n in NAMES] for _t, m in messages["/filter"]]
        np.testing.assert_array_equal(recorded, trace["estimated"][-k:])
    last = messages["/filter"][-1][1]
    assert last["key_mode"] == "state" and len(last["filters"]) >= 1
    assert all(math.isfinite(f["b"]) and f["sigma_w2"] > 0 for f in last["filters"])


def test_perceived_state_records_the_onboard_images_perception_used(planar_run, tmp_path):
    from PIL import Image

    from analysis.evaluate import experiment_task, mujoco_trial
    from analysis.factory import build_mujoco_world
    from analysis.io.mujoco_recording import MujocoRoundRecorder
    from analysis.io.recording import Recorder
    from sqkf import GreedyPolicy
    from tasks.layout import LayoutStream

    task = dataclasses.replace(experiment_task(BoxPushingTask()), max_decision_steps=1)
    world = build_mujoco_world(task, MujocoSettings(preset="perfect", state="perceived", push_duration=1.0))
    policy = GreedyPolicy.from_file(str(planar_run / "qtables.npz"), task.spec)
    layout = LayoutStream(task, SEED, "evaluation").take(1)[0]
    path = tmp_path / "perceived.mcap"
    with Recorder(path, seed=SEED) as rec:
        recording = MujocoRoundRecorder(world, rec)
        _row, decisions, _path = mujoco_trial(world, policy, np.random.default_rng(SEED), layout, 0, False, recording)
        recording.stop()
    messages = _decode(path)
    for i, name in enumerate(NAMES):
        images = messages[f"/camera/{name}"]
        assert len(images) == len(decisions) + 1
        assert all(m.format == "png" and m.frame_id == f"{name}/camera" for _t, m in images)
        last = np.asarray(Image.open(io.BytesIO(images[-1][1].data)).convert("RGB"))
        np.testing.assert_array_equal(last, world.source.perceivers[i].image)
    assert [m["source"] for _t, m in messages["/state"]] == ["perceived"] * (len(decisions) + 1)


@pytest.mark.parametrize("make, needle", [
    (lambda d: d / "trial.txt", "must name a new .mcap file"),
    (lambda d: d / "missing" / "trial.mcap", "does not exist"),
    (lambda d: d / "old.mcap", "already exists"),
])
def test_bad_record_paths_are_one_line_exit_2_before_any_physics(planar_run, tmp_path, monkeypatch, make, needle):
    from tasks.mujoco.decision_world import MujocoDecisionWorld

    def no_world(*_args, **_kwargs):
        raise AssertionError("a MuJoCo world was built before the --record path was checked")

    monkeypatch.setattr(MujocoDecisionWorld, "__init__", no_world)
    (tmp_path / "old.mcap").write_bytes(b"keep")
    target = make(tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    for argv in (["evaluate", str(planar_run), "--world", "mujoco", "--out", str(tmp_path / "out")],
                 ["evaluate", str(planar_run), "--rounds", "2"],
                 ["train", "--world", "mujoco", "--rounds", "1", "--run-dir", str(tmp_path / "run")]):
        code, printed, err = _run([*argv, "--record", str(target)])
        lines = [line for line in err.splitlines() if line.strip()]
        assert code == 2 and len(lines) == 1 and needle in lines[0], err
        assert not printed
        assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert (tmp_path / "old.mcap").read_bytes() == b"keep"


def test_bad_record_trial_round_and_world_are_one_line(planar_run, tmp_path, monkeypatch):
    from tasks.mujoco.decision_world import MujocoDecisionWorld

    monkeypatch.setattr(MujocoDecisionWorld, "__init__", lambda *a, **k: pytest.fail("world built"))
    rec = str(tmp_path / "r.mcap")
    for argv, needle in (
            (["evaluate", str(planar_run), "--world", "mujoco", "--trials", "2", "--record-trial", "2",
              "--out", str(tmp_path / "out")], "--record-trial must be an integer in 0..1"),
            (["train", "--world", "mujoco", "--rounds", "3", "--record-round", "3", "--run-dir",
              str(tmp_path / "run")], "--record-round must be an integer in 0..2"),
            (["train", "--rounds", "3", "--run-dir", str(tmp_path / "run")], "needs --world mujoco")):
        code, _printed, err = _run([*argv, "--record", rec])
        assert code == 2 and needle in err and len(err.strip().splitlines()) == 1, err
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_a_round_whose_box_is_never_found_records_without_asking_the_source_again(planar_run, tmp_path):
    from analysis.evaluate import experiment_task, mujoco_trial
    from analysis.factory import build_mujoco_world
    from analysis.io.mujoco_recording import MujocoRoundRecorder
    from analysis.io.recording import Recorder
    from sqkf import GreedyPolicy
    from tasks.layout import LayoutStream
    from tasks.mujoco.perception.state_source import BoxNotFoundError

    task = dataclasses.replace(experiment_task(BoxPushingTask()), max_decision_steps=1)
    world = build_mujoco_world(task, MujocoSettings(preset="perfect", state="privileged", push_duration=1.0))
    asked = []

    def lost():
        asked.append(world.env.physics.data.time)
        raise BoxNotFoundError("nobody saw the box")

    world.source.box_pose = lost
    policy = GreedyPolicy.from_file(str(planar_run / "qtables.npz"), task.spec)
    layout = LayoutStream(task, SEED, "evaluation").take(1)[0]
    try:
        world.reset(np.random.default_rng(SEED), layout)
    except BoxNotFoundError:
        pytest.skip("this MuJoCo world raises when the box is not found (it ends no round as failed)")
    asked.clear()
    path = tmp_path / "lost.mcap"
    with Recorder(path, seed=SEED) as rec:
        recording = MujocoRoundRecorder(world, rec)
        try:
            _row, decisions, _path = mujoco_trial(world, policy, np.random.default_rng(SEED), layout, 0, False,
                                                  recording)
        finally:
            recording.stop()
    messages = _decode(path)
    assert len(decisions) == 1 and "/estimate/box" not in messages
    assert [m["failure"] for _t, m in messages["/reward"]] == ["box_not_found"]
    assert len(messages["/state"]) == 2 and len(asked) == 1  # only the world asked, at its reset


def test_video_draws_the_mujoco_recording(evaluated, tmp_path):
    import re

    import av

    rec, _out, (_row, decisions, _seen, _world) = evaluated
    mp4 = tmp_path / "round.mp4"
    code, printed, err = _run(["video", str(rec), "--out", str(mp4), "--size", "320x240", "--no-progress"])
    assert code == 0, err
    frames = int(re.search(r"(\d+) frames, 320x240", printed).group(1))
    assert f"{len(decisions)} decisions" in printed and frames > len(decisions)
    with av.open(str(mp4)) as container:
        stream = container.streams.video[0]
        images = [f.to_ndarray(format="rgb24") for f in container.decode(stream)]
    assert len(images) == frames and images[0].shape == (240, 320, 3)
    assert np.abs(images[-1].astype(int) - images[0].astype(int)).sum() > 0  # the box moved on the picture
