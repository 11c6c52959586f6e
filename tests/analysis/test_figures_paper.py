"""The paper's figures (`sqkf plot ...`): each drawn from a small recording, compare folder or closed form,
with the plotted data checked against the inputs and the PNG's size against the request."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from analysis import plot_cli
from analysis.figures import rolling_mean
from analysis.figures_filter import filter_estimates, load_filter
from analysis.figures_learning import learning_curves, load_compare
from analysis.figures_round import action_history, load_round, trajectory
from analysis.figures_table_size import table_size_figure, table_sizes
from analysis.io.planar_recording import record_round
from analysis.io.recording import read_json, read_poses
from sqkf import make_learner, table_size
from tasks.box_task import BoxPushingTask
from tasks.planar import PlanarWorld

STEPS = 15  # decision-step cap of the recorded round


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("rec") / "round.mcap"
    world = PlanarWorld(task=BoxPushingTask(max_decision_steps=STEPS))
    rng = np.random.default_rng(3)
    record_round(world, make_learner("sqkf", world.spec, rng), rng, path, seed=3)
    return path


def _line(fig, gid: str) -> np.ndarray:
    lines = [ln for ax in fig.axes for ln in ax.lines if ln.get_gid() == gid]
    assert len(lines) == 1, f"expected one line {gid!r}, found {len(lines)}"
    return np.asarray(lines[0].get_xydata())


def _png_size(path: Path) -> tuple[int, int]:
    with Image.open(path) as im:
        im.verify()
        assert im.format == "PNG"
        return im.size


def test_trajectory_draws_the_recorded_box_path_and_scene(recording, tmp_path):
    rnd = load_round(recording)
    _t, xyz, _yaw = read_poses(recording, "box")
    assert len(rnd.actions) == len(xyz) - 1 <= STEPS
    fig = trajectory(rnd, tmp_path / "fig3.png", size_px=(640, 560))
    np.testing.assert_allclose(_line(fig, "box_path"), xyz[:, :2])
    np.testing.assert_allclose(_line(fig, "goal")[0], rnd.goal)
    assert rnd.obstacles and all(o.radius > 0 for o in rnd.obstacles)
    assert rnd.arena_half == pytest.approx(4.0) and rnd.box_size == pytest.approx((1.2, 0.8))
    assert _png_size(tmp_path / "fig3.png") == (640, 560)


def test_action_history_draws_each_robots_recorded_choices(recording, tmp_path):
    rnd = load_round(recording)
    _t, decisions = read_json(recording, "/decision")
    fig = action_history(rnd, tmp_path / "fig4.png", size_px=(720, 480))
    for name in rnd.robot_names:
        xy = _line(fig, f"actions_{name}")
        np.testing.assert_array_equal(xy[:, 0], np.arange(len(decisions)))
        np.testing.assert_array_equal(xy[:, 1], [d["choice"][name] for d in decisions])
    assert _png_size(tmp_path / "fig4.png") == (720, 480)


def test_filter_figure_draws_estimates_difference_rewards_and_noise_parameters(recording, tmp_path):
    rec = load_filter(recording)
    t, filt = read_json(recording, "/filter")
    _tr, rewards = read_json(recording, "/reward")
    fig = filter_estimates(rec, tmp_path / "filter.png", size_px=(800, 700))
    for name in rec.robot_names:
        np.testing.assert_allclose(_line(fig, f"estimated_{name}"), np.column_stack(
            [t, [m["local_rewards"][name] for m in filt]]))
        np.testing.assert_allclose(_line(fig, f"difference_{name}")[:, 1],
                                   [r["difference_rewards"][name] for r in rewards])
    np.testing.assert_allclose(_line(fig, "sigma_w2_0")[:, 1], [m["filters"][0]["sigma_w2"] for m in filt])
    np.testing.assert_allclose(_line(fig, "mu_b_0")[:, 1], [m["filters"][0]["mu_b"] for m in filt])
    assert _png_size(tmp_path / "filter.png") == (800, 700)


def test_learning_curves_show_the_mean_over_seeds_of_each_variant(tmp_path):
    from analysis.compare import compare
    from analysis.config import TrainConfig

    base = dataclasses.replace(TrainConfig(), rounds=6, checkpoint_every=6)
    compare(base, 2, tmp_path / "cmp", jobs=1, variants=["sqkf[state]", "team_q"], progress=False)
    curves = load_compare(tmp_path / "cmp")
    assert sorted(curves) == ["sqkf[state]", "team_q"] and curves["team_q"].shape == (3, 2, 6)
    fig = learning_curves(tmp_path / "cmp", tmp_path / "curves.png", window=3)
    steps_axis = fig.axes[0]
    for variant, data in curves.items():
        (line,) = [ln for ln in steps_axis.lines if ln.get_label() == variant]
        np.testing.assert_allclose(line.get_ydata(), rolling_mean(data[0], 3).mean(axis=0))
    assert _png_size(tmp_path / "curves.png")[0] > 0


def test_table_size_measured_equals_closed_form_and_is_plotted(tmp_path):
    sizes = table_sizes(max_robots=4, measure_up_to=3, n_states=64, n_actions=6)
    for name in ("sequential", "team", "independent"):
        np.testing.assert_array_equal(sizes.measured[name], sizes.closed_form[name][:3])
    assert sizes.closed_form["team"][2] == table_size.team_entries(64, 3, 6).total == 3 * 64 * 120
    assert sizes.closed_form["sequential"][2] == 64 * (6 + 36 + 216)
    fig = table_size_figure(sizes, tmp_path / "size.png", 64, 6, size_px=(600, 400))
    np.testing.assert_array_equal(_line(fig, "closed_team")[:, 1], sizes.closed_form["team"])
    np.testing.assert_array_equal(_line(fig, "measured_sequential")[:, 1], sizes.measured["sequential"])
    assert _png_size(tmp_path / "size.png") == (600, 400)


def test_plot_cli_draws_each_recording_figure(recording, tmp_path, capsys):
    for command, size in (("trajectory", (400, 300)), ("actions", (640, 480)), ("filter", (900, 800))):
        out = tmp_path / "sub" / f"{command}.png"
        assert plot_cli.main([command, str(recording), "--out", str(out), "--size", "{}x{}".format(*size)]) == 0
        assert _png_size(out) == size
    assert capsys.readouterr().out.count("wrote") == 3
    assert plot_cli.main(["actions", str(recording)]) == 0  # default: beside the recording
    assert _png_size(recording.with_suffix(".actions.png")) == (1080, 600)


def test_plot_cli_table_size_prints_agreement(tmp_path, capsys):
    out = tmp_path / "t.png"
    assert plot_cli.main(["table-size", "--measure-up-to", "2", "--states", "32", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert text.count("equal to the closed form") == 3 and out.is_file()


def test_legacy_plot_run_dir_still_means_plot_run():
    assert plot_cli.legacy_argv(["plot", "runs/x"]) == ["plot", "run", "runs/x"]
    assert plot_cli.legacy_argv(["plot", "curves", "d"]) == ["plot", "curves", "d"]
    assert plot_cli.legacy_argv(["train", "x"]) == ["train", "x"]


@pytest.mark.parametrize("argv, message", [
    (["trajectory", "missing.mcap"], "no recording at"),
    (["curves", "no_such_dir"], "has no runs/ folder"),
    (["table-size", "--max-robots", "7"], "max_robots must be <= n_actions"),
    (["trajectory", "x.mcap", "--size", "10x10"], "out of range"),
])
def test_plot_cli_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, monkeypatch, capsys, argv, message):
    monkeypatch.chdir(tmp_path)
    try:
        code = plot_cli.main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], err
    assert not list(tmp_path.iterdir())
