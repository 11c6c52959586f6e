"""MCAP recordings (analysis.io): round trip through the mcap library's own readers, crash safety, the CLI."""

from __future__ import annotations

import io
import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from analysis import recording_cli
from analysis.io import planar_recording
from analysis.io.planar_recording import record_round, robot_pose_in_box
from analysis.io.recording import (
    Entity,
    Primitive,
    Recorder,
    RecordingError,
    info,
    read_json,
    read_laser_scans,
    read_messages,
    read_metadata,
    read_poses,
    recover,
)
from sqkf import make_learner
from tasks.planar.world import PlanarWorld

ROOT = Path(__file__).resolve().parents[2]


def _record(path: Path, seed: int = 0):
    world = PlanarWorld()
    rng = np.random.default_rng(seed)
    learner = make_learner("sqkf", world.spec, rng)
    return world, record_round(world, learner, rng, path, seed=seed, config={"learner": "sqkf", "seed": seed})


def _replay_box_poses(seed: int, actions: list[list[int]]) -> np.ndarray:
    """The box poses of a fresh world with the same layout, driven by `actions`: the simulation's own poses."""
    world = PlanarWorld()
    rng = np.random.default_rng(seed)
    make_learner("sqkf", world.spec, rng)  # draws the learner's order from rng, as in the recording
    world.reset(rng)
    poses = [world.box_pose]
    for a in actions:
        world.step(tuple(a))
        poses.append(world.box_pose)
    return np.asarray(poses)


def test_planar_round_reads_back_through_the_mcap_reader_with_the_protobuf_decoder(tmp_path):
    path = tmp_path / "round.mcap"
    world, rec = _record(path)
    k, n = rec.steps, world.spec.n_robots
    assert k >= 10

    counts: dict[str, int] = {}
    box, robots, decisions, schemas = [], {}, [], {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_summary() is not None
        for schema, channel, _message in reader.iter_messages(log_time_order=True):
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            schemas[channel.topic] = (schema.name, channel.message_encoding)
        f.seek(0)
        for _s, _channel, message, decoded in reader.iter_decoded_messages(topics=["/tf"]):
            tr, q = decoded.translation, decoded.rotation
            yaw = 2 * math.atan2(q.z, q.w)
            if decoded.child_frame_id == "box":
                assert decoded.parent_frame_id == "world"
                assert message.log_time == round(len(box) * world.config.step_duration * 1e9)
                box.append((tr.x, tr.y, yaw))
            else:
                assert decoded.parent_frame_id == "box"
                robots.setdefault(decoded.child_frame_id, []).append((tr.x, tr.y, yaw))
        for _s, _channel, message in reader.iter_messages(topics=["/decision"]):
            decisions.append(json.loads(message.data))

    assert set(counts) == set(planar_recording.TOPICS)
    assert counts == {"/tf": (k + 1) + k * n, "/scene": k + 1, "/state": k + 1, "/decision": k, "/reward": k,
                      "/filter": k}
    assert counts == rec.counts
    assert schemas["/tf"] == ("foxglove.FrameTransform", "protobuf")
    assert schemas["/scene"] == ("foxglove.SceneUpdate", "protobuf")
    assert schemas["/reward"][1] == "json"

    # The recorded box poses are the simulation's: a fresh world with the same layout and the recorded
    # actions passes through exactly these poses.
    truth = _replay_box_poses(0, [d["actions"] for d in decisions])
    box = np.asarray(box)
    np.testing.assert_array_equal(box[:, :2], truth[:, :2])
    np.testing.assert_allclose(np.remainder(box[:, 2] - truth[:, 2] + math.pi, 2 * math.pi) - math.pi, 0.0,
                               atol=1e-12)
    # Robots stand at the pushing locations they chose.
    for i, name in enumerate(world.spec.robot_names):
        expected = [robot_pose_in_box(world.task, d["actions"][i], world.task.robot_kinds[i]) for d in decisions]
        np.testing.assert_allclose(robots[name], expected, atol=1e-12)

    # The sequential structure: each robot's Δ_i excludes what the robots before it took.
    for d in decisions:
        taken = []
        for name in d["order"]:
            assert d["choice"][name] in d["available"][name]
            assert not set(taken) & set(d["available"][name])
            taken.append(d["choice"][name])


def test_reader_api_returns_the_recorded_numbers(tmp_path):
    path = tmp_path / "round.mcap"
    world, rec = _record(path, seed=3)
    t, xyz, yaw = read_poses(path, "box")
    assert t.shape == (rec.steps + 1,) and xyz.shape == (rec.steps + 1, 3)
    np.testing.assert_array_equal(t, np.arange(rec.steps + 1) * world.config.step_duration)
    np.testing.assert_array_equal(xyz[:, :2], rec.box_poses[:, :2])
    np.testing.assert_allclose(np.cos(yaw - rec.box_poses[:, 2]), 1.0, atol=1e-12)

    t_r, rewards = read_json(path, "/reward")
    assert len(rewards) == rec.steps and t_r[0] == world.config.step_duration
    for r in rewards:
        assert math.isclose(sum(r["terms"].values()), r["g"], abs_tol=1e-9)
    _, filters = read_json(path, "/filter")
    first = filters[0]["filters"][0]
    assert first["mu_b"] == 0.0 and first["sigma_w2"] == 0.1  # the warm-up values of paper III.C
    assert set(filters[0]["local_rewards"]) == set(world.spec.robot_names)
    _, states = read_json(path, "/state")
    assert all(s["state"] == 2048 * s["obstacle_near"] + 256 * s["goal_sector"] + s["occupancy_bits"]
               for s in states)

    meta = read_metadata(path)
    run = meta["sqkf/run"]
    assert json.loads(run["config"]) == {"learner": "sqkf", "seed": 3} and run["seed"] == "3"
    assert run["project_version"] not in ("", "unknown")
    versions = meta["sqkf/versions"]
    import mujoco

    assert versions["mujoco"] == mujoco.__version__ and versions["numpy"] == np.__version__


def test_laser_scan_image_and_scene_round_trip(tmp_path):
    from PIL import Image

    path = tmp_path / "sensors.mcap"
    image = np.random.default_rng(0).integers(0, 256, size=(6, 7, 3), dtype=np.uint8)
    with Recorder(path) as rec:
        rec.laser_scan(0.2, "p3at", [1.0, np.nan, 0.5], -math.pi / 2, math.pi / 2)
        rec.compressed_image(0.2, "p3at/camera", image)
        rec.scene_update(0.2, [Entity("box", "box", (Primitive("cube", (0, 0, 0.25, 0), (1.2, 0.8, 0.5),
                                                               (1, 0, 0, 1)),))])
        rec.pose_in_frame(0.2, "/estimate/p3at", 1.0, 2.0, 0.5)
    t, ranges, angles = read_laser_scans(path)
    assert t.tolist() == [0.2] and ranges.tolist() == [[1.0, math.inf, 0.5]]
    assert angles == pytest.approx((-math.pi / 2, math.pi / 2))
    decoded = {topic: m for topic, _t, m in read_messages(path)}
    assert decoded["/camera"].format == "png"
    np.testing.assert_array_equal(np.asarray(Image.open(io.BytesIO(decoded["/camera"].data))), image)
    cube = decoded["/scene"].entities[0].cubes[0]
    assert (cube.size.x, cube.size.y, cube.size.z) == pytest.approx((1.2, 0.8, 0.5))
    assert decoded["/estimate/p3at"].pose.position.y == 2.0


def _step_messages(rec: Recorder, k: int) -> None:
    rec.frame_transform(float(k), "box", float(k), 0.0, 0.0)
    rec.json(float(k), "/reward", {"step": k, "pad": "x" * 200})


def test_truncation_between_flushes_loses_only_the_unflushed_step(tmp_path):
    path = tmp_path / "run.mcap"
    sizes = []
    with Recorder(path) as rec:
        for k in range(8):
            _step_messages(rec, k)
            rec.flush()
            sizes.append(os.path.getsize(path))
    data = path.read_bytes()
    # After flush k the file holds steps 0..k in complete chunks. A cut inside the next chunk record loses
    # step k+1; a cut in the message indexes after that chunk (its last bytes before the next flush) loses
    # nothing, since the chunk itself is complete.
    for k in range(1, 7):
        for cut, kept in ((sizes[k] + 1, k + 1), ((2 * sizes[k] + sizes[k + 1]) // 3, k + 1),
                          (sizes[k + 1] - 1, k + 2)):
            cut_path = tmp_path / "cut.mcap"
            cut_path.write_bytes(data[:cut])
            assert not info(cut_path).complete and info(cut_path).messages == 2 * kept
            with pytest.raises(RecordingError, match="incomplete"):
                list(read_messages(cut_path))
            report = recover(cut_path, tmp_path / "fixed.mcap")
            assert report.messages == 2 * kept and not report.source_complete
            with open(tmp_path / "fixed.mcap", "rb") as f:
                reader = make_reader(f)
                assert reader.get_summary() is not None
                steps = [json.loads(m.data)["step"] for _s, c, m in reader.iter_messages() if c.topic == "/reward"]
            assert steps == list(range(kept))


_CHILD = textwrap.dedent("""
    import sys, time
    import numpy as np
    from analysis.io.planar_recording import record_round
    from sqkf import make_learner
    from tasks.planar.world import PlanarWorld

    seed, path, signal_path, hold_at = int(sys.argv[1]), sys.argv[2], sys.argv[3], int(sys.argv[4])

    def note(line):
        with open(signal_path, "a") as f:
            f.write(line + "\\n")

    class SlowLearner:
        # Learning comes after the step's poses, scene, state and reward were written and before the flush. At
        # step hold_at it waits to be killed, so the kill lands with those messages in the open chunk however
        # slowly the parent process is scheduled.
        def __init__(self, inner):
            self.inner, self.k = inner, 0
        def __getattr__(self, name):
            return getattr(self.inner, name)
        def act(self, state):
            return self.inner.act(state)
        def learn(self, *args):
            self.k += 1
            note(f"learning {self.k}")
            if self.k == hold_at:
                time.sleep(600)
            return self.inner.learn(*args)

    world = PlanarWorld()
    rng = np.random.default_rng(seed)
    learner = make_learner("sqkf", world.spec, rng)
    record_round(world, SlowLearner(learner), rng, path, seed=seed,
                 on_flush=lambda k, rec: note(f"flushed {k} {rec.message_count}"))
""")


def test_sigkill_mid_round_then_recover_keeps_every_flushed_step(tmp_path):
    seed = 0
    full = tmp_path / "full.mcap"
    world, reference = _record(full, seed)  # the same round, recorded to the end
    kill_at = reference.steps // 2
    assert kill_at >= 5
    n = world.spec.n_robots
    written_before_learn = 1 + (1 + n) + 1 + 1 + 1  # decision, tf, scene, state, reward of the step in progress

    path, sig = tmp_path / "killed.mcap", tmp_path / "signal.txt"
    child = subprocess.Popen([sys.executable, "-c", _CHILD, str(seed), str(path), str(sig), str(kill_at)], cwd=ROOT,
                             env={**os.environ, "PYTHONPATH": str(ROOT)})
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline:
            lines = sig.read_text().splitlines() if sig.exists() else []
            if lines and lines[-1] == f"learning {kill_at}":
                break
            assert child.poll() is None, "the recording process ended before it could be killed"
            time.sleep(0.005)
        else:
            pytest.fail("the recording process never reached the step to kill it at")
        os.kill(child.pid, signal.SIGKILL)
    finally:
        child.wait(timeout=30)
    assert child.returncode == -signal.SIGKILL

    def flushed_count(k: int) -> int:  # messages on disk after step k's flush
        return 3 + k * (written_before_learn + 1)  # reset: box tf, scene, state; a step adds /filter too

    flushed = [line.split() for line in sig.read_text().splitlines() if line.startswith("flushed")]
    assert all(int(c) == flushed_count(int(k)) for _, k, c in flushed)
    assert not info(path).complete
    report = recover(path, tmp_path / "recovered.mcap")
    # Killed while learning step kill_at: that step's messages, written after the last flush, are lost.
    assert report.messages == flushed_count(kill_at - 1)
    kept, lost = kill_at - 1, written_before_learn
    print(f"\nSIGKILL during decision step {kill_at} of {reference.steps}: recovered {report.messages} messages "
          f"({report.chunks} complete chunks) through step {kept}; lost {lost} messages written after the "
          f"last complete chunk")

    # The recovered file opens in the seeking reader and holds exactly the first messages of the full round.
    with open(tmp_path / "recovered.mcap", "rb") as f:
        reader = make_reader(f)
        assert reader.get_summary() is not None
        got = [(c.topic, m.log_time, m.data) for _s, c, m in reader.iter_messages(log_time_order=False)]
    with open(full, "rb") as f:
        want = [(c.topic, m.log_time, m.data) for _s, c, m in make_reader(f).iter_messages(log_time_order=False)]
    assert len(got) == report.messages and got == want[:len(got)]
    assert {t for t, _, _ in got} == set(planar_recording.TOPICS)


def test_recorder_rejects_bad_input(tmp_path):
    with pytest.raises(RecordingError, match="does not exist"):
        Recorder(tmp_path / "missing" / "x.mcap")
    with pytest.raises(RecordingError, match="chunk_size"):
        Recorder(tmp_path / "x.mcap", chunk_size=10)
    with pytest.raises(RecordingError, match="compression"):
        Recorder(tmp_path / "x.mcap", compression="gzip")
    with Recorder(tmp_path / "x.mcap") as rec:
        with pytest.raises(RecordingError, match="time must be"):
            rec.frame_transform(-1.0, "box", 0, 0, 0)
        with pytest.raises(RecordingError, match="time must be"):
            rec.json(math.nan, "/a", {})
        with pytest.raises(RecordingError, match="starting with '/'"):
            rec.json(0.0, "reward", {})
        with pytest.raises(RecordingError, match="cannot write a object"):
            rec.json(0.0, "/a", {"x": object()})
        rec.json(0.0, "/a", {"x": 1})
        with pytest.raises(RecordingError, match="carries a"):
            rec.frame_transform(0.0, "box", 0, 0, 0, topic="/a")
    with pytest.raises(RecordingError, match="closed"):
        rec.json(1.0, "/a", {"x": 2})


def test_cli_info_and_recover(tmp_path, capsys):
    path = tmp_path / "run.mcap"
    sizes = []
    with Recorder(path) as rec:
        for k in range(4):
            _step_messages(rec, k)
            rec.flush()
            sizes.append(os.path.getsize(path))
    assert recording_cli.main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "complete" in out and "8 messages in 2 channels" in out and "duration 3.000 s" in out
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[: sizes[1] + 10])  # steps 0 and 1 complete, step 2 cut short
    assert recording_cli.main(["info", str(cut)]) == 0
    out = capsys.readouterr().out
    assert "INCOMPLETE" in out and "4 messages in 2 channels" in out
    assert recording_cli.main(["recover", str(cut)]) == 0
    out = capsys.readouterr().out
    assert str(tmp_path / "cut.recovered.mcap") in out
    assert info(tmp_path / "cut.recovered.mcap").complete


@pytest.mark.parametrize("make", ["missing", "not_mcap"])
@pytest.mark.parametrize("command", ["info", "recover"])
def test_cli_bad_file_is_one_line_and_exit_2(tmp_path, make, command):
    path = tmp_path / "x.mcap"
    if make == "not_mcap":
        path.write_text("hello, not a recording\n")
    proc = subprocess.run([sys.executable, "-m", "analysis.recording_cli", command, str(path)], cwd=ROOT,
                          capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.returncode == 2
    assert proc.stdout == ""
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("sqkf recording: error: ")
    assert ("does not exist" if make == "missing" else "is not an MCAP file") in lines[0]
    assert not (tmp_path / "x.recovered.mcap").exists()


def test_every_exported_name_resolves():
    import analysis.io

    assert analysis.io.__all__ and all(getattr(analysis.io, name, None) is not None for name in analysis.io.__all__)


def test_flush_with_fsync_keeps_the_file_readable_after_recovery(tmp_path):
    path = tmp_path / "run.mcap"
    rec = Recorder(path)
    _step_messages(rec, 0)
    rec.flush(fsync=True)
    _step_messages(rec, 1)  # never flushed: lost
    report = recover(path, tmp_path / "fixed.mcap")
    assert report.messages == 2 and report.chunks == 1
    rec.close()


def test_greedy_policy_from_trained_tables_records_its_order_and_no_filter(tmp_path):
    from sqkf import GreedyPolicy

    world = PlanarWorld()
    rng = np.random.default_rng(5)
    learner = make_learner("sqkf", world.spec, rng)
    for _ in range(20):  # a short training
        state, done = world.reset(rng), False
        while not done:
            actions = learner.act(state).actions
            result = world.step(actions)
            learner.learn(state, actions, result.reward, result.state, result.terminated)
            state, done = result.state, result.done
    policy = GreedyPolicy(world.spec, learner.q_tables(), "sqkf", learner.sequence)
    path = tmp_path / "greedy.mcap"
    rec = record_round(world, policy, np.random.default_rng(6), path, learn=False)
    assert "/filter" not in rec.counts and rec.counts["/decision"] == rec.steps
    _, decisions = read_json(path, "/decision")
    _, states = read_json(path, "/state")
    names = world.spec.robot_names
    for d, s in zip(decisions, states, strict=False):
        assert d["sequential"] and d["order"] == [names[i] for i in learner.sequence]
        assert tuple(d["actions"]) == policy.act(s["state"]).actions
    with pytest.raises(RecordingError, match="learn=True"):
        record_round(world, policy, np.random.default_rng(6), tmp_path / "x.mcap")
    assert not (tmp_path / "x.mcap").exists()


def test_evaluate_records_a_greedy_round_of_a_run(tmp_path):
    from analysis.cli import main
    from analysis.config import TrainConfig
    from analysis.train import train

    run = tmp_path / "run"
    train(TrainConfig(rounds=20, seed=1, eval_every=0, checkpoint_every=0), run, progress=False, write_figures=False)
    out = tmp_path / "greedy.mcap"
    assert main(["evaluate", str(run), "--rounds", "5", "--record", str(out)]) == 0
    _, rewards = read_json(out, "/reward")
    _, states = read_json(out, "/state")
    assert len(rewards) >= 1 and len(states) == len(rewards) + 1
    assert main(["evaluate", str(run), "--rounds", "5", "--record", str(out)]) == 2  # never overwrites
    assert main(["evaluate", str(run), "--rounds", "5", "--record", str(tmp_path / "x.txt")]) == 2
