"""The push fidelity tool measures a robot's place on its face from true poses, and runs a decision step."""

import math

import numpy as np
import pytest

from analysis.tools import push_fidelity
from tasks.box_task import BoxPushingTask


class _Task:
    """The pushing pose of the shared task definition (``BoxPushingTask`` geometry, a 0.3 m front)."""

    def __init__(self):
        self.locations = BoxPushingTask().pushing_locations

    def pushing_pose(self, box, robot, location):
        p = self.locations[location]
        c, s = math.cos(box[2]), math.sin(box[2])
        nx, ny = c * p.normal[0] - s * p.normal[1], s * p.normal[0] + c * p.normal[1]
        x = box[0] + c * p.contact[0] - s * p.contact[1] - 0.3 * nx
        y = box[1] + s * p.contact[0] + c * p.contact[1] - 0.3 * ny
        return x, y, math.atan2(ny, nx)


def test_slide_normal_and_yaw_are_measured_in_the_face_frame():
    task = _Task()
    box = (0.5, -0.2, 0.4)
    x, y, yaw = task.pushing_pose(box, 0, 1)  # the right face, pushing along the box's +y
    left = np.array([-math.sin(yaw), math.cos(yaw)])  # the robot's left along the face
    ahead = np.array([math.cos(yaw), math.sin(yaw)])
    pose = (x + 0.12 * left[0] + 0.03 * ahead[0], y + 0.12 * left[1] + 0.03 * ahead[1], yaw - 0.2)
    slide, normal, twist = push_fidelity._relative(task, box, 0, 1, pose)
    assert math.isclose(slide, 0.12, abs_tol=1e-12) and math.isclose(normal, 0.03, abs_tol=1e-12)
    assert math.isclose(twist, -0.2, abs_tol=1e-12)
    assert np.allclose(push_fidelity._relative(task, box, 0, 1, (x, y, yaw + 2 * math.pi)), 0.0, atol=1e-12)


def test_one_decision_step_records_each_push_from_its_docked_pose():
    records = push_fidelity.measure_pushes(1, 1, seed=301, guard=True)
    assert records, "nobody pushed"
    for r in records:
        assert abs(r.start_slide) < 0.05 and abs(r.start_yaw) < math.radians(5.0)  # docked on its pose
        assert r.lost in ("", "face_end", "twist", "blind")
        assert math.isfinite(r.end_slide) and math.isfinite(r.end_yaw)
    assert len({(r.box_dx, r.box_dy, r.planar_dx) for r in records}) == 1  # one step, one box motion
    lines = push_fidelity.summary_lines(records)
    assert lines[0] == f"1 decision steps, {len(records)} pushes"


def test_bad_layout_count_is_a_one_line_error(capsys):
    assert push_fidelity.main(["--layouts", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--layouts must be an integer >= 1" in err


def _record(step, robot, slide, yaw_deg, lost="", kept=False, moved=False):
    return push_fidelity.PushRecord(
        layout=0, step=step, robot=robot, location=robot, kept=kept, moved=moved, lost=lost, start_slide=0.0,
        start_yaw=0.0, end_slide=slide, end_normal=0.05, end_yaw=math.radians(yaw_deg), box_dx=0.3 * (step + 1),
        box_dy=0.0, box_rotation=0.0, planar_dx=0.1 * (step + 1), planar_dy=0.0, planar_rotation=0.0)


def test_the_summary_counts_early_ends_re_approaches_and_the_pushes_that_kept_their_place():
    records = [_record(0, 0, 0.02, 1.0), _record(0, 1, -0.3, -15.0, lost="face_end"),
               _record(1, 0, 0.05, 2.0, kept=True, moved=True), _record(1, 1, 0.2, 3.0)]
    lines = push_fidelity.summary_lines(records)
    assert lines[0] == "2 decision steps, 4 pushes"
    assert "within 0.1 m and 10 deg: 50.0%; |yaw| > 10 deg: 1" in lines
    assert "pushes ended early: face_end 1" in lines
    assert "re-approaches (kept its location, moved): 1 (0.500 per step)" in lines
    assert lines[6].startswith("pushes to the end, |yaw|: median 2.000")
    assert lines[-2].startswith("box displacement MuJoCo / planar: median 0.450 / 0.150 m, correlation 1.00")


@pytest.mark.parametrize("argv, needle", [
    (["--out", "no/such/folder/pushes.csv"], "--out must name a .csv file in an existing folder"),
    (["--out", "pushes.txt"], "--out must name a .csv file"),
])
def test_a_bad_out_is_refused_before_any_physics_and_writes_nothing(argv, needle, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(push_fidelity, "measure_pushes", lambda *a, **k: pytest.fail("physics ran"))
    assert push_fidelity.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and needle in err
    assert list(tmp_path.iterdir()) == []


def test_a_malformed_argument_is_one_line_and_exit_2(capsys):
    with pytest.raises(SystemExit) as stop:
        push_fidelity.main(["--layouts", "ten"])
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--layouts" in err


def test_out_receives_one_row_per_push(tmp_path, monkeypatch, capsys):
    rows = [_record(0, 0, 0.02, 1.0), _record(0, 1, -0.3, -15.0, lost="face_end")]
    monkeypatch.setattr(push_fidelity, "measure_pushes", lambda *a, **k: rows)
    out = tmp_path / "pushes.csv"
    assert push_fidelity.main(["--out", str(out)]) == 0
    lines = out.read_text().splitlines()
    assert len(lines) == 3 and lines[0].startswith("layout,step,robot")
