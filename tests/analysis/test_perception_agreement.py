"""The perception agreement tool (issue 11, acceptance 3): one round's start compared, and bad input."""

from types import SimpleNamespace

import numpy as np
import pytest

from analysis.tools import perception_agreement


def test_one_round_start_is_compared():
    res = perception_agreement.run(rounds=1, steps=0, progress=lambda *_: None)
    assert res["comparisons"] == 1 and res["failed_rounds"] == 0
    assert res["approach_contacts"] == {"robot_robot": 0, "robot_box": 0, "robot_obstacle": 0}  # no step taken
    for name in ("perceived", "sensed"):
        r = res[name]
        assert 0.0 <= r["state"] <= r["obstacle_sectors"] <= 1.0 and 0.0 <= r["goal_sector"] <= 1.0
        # Every differing sector has its causes counted: an extra sector at least once, a missed one too.
        extra = sum(v for k, v in r["causes"].items() if k.startswith("extra"))
        missed = sum(v for k, v in r["causes"].items() if k.startswith("missed"))
        assert extra >= (r["extra_bits"] > 0) and missed >= (r["missed_bits"] > 0)


@pytest.mark.parametrize("argv, message", [(["--rounds", "0"], "--rounds must be at least 1"),
                                           (["--steps", "-1"], "--steps must be at least 0"),
                                           (["--preset", "foggy"], "unknown --preset 'foggy'")])
def test_bad_input_is_one_line_and_status_2(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        perception_agreement.main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


class _Source:
    def __init__(self, box, discs):
        self.box, self.discs = np.array(box, dtype=float), np.array(discs, dtype=float).reshape(-1, 3)

    def box_pose(self):
        return self.box.copy()

    def obstacles(self):
        return self.discs.copy()


def test_a_missed_obstacle_is_excused_only_while_no_laser_has_hit_it():
    """Two true obstacles in range, the source knows neither: one no return has hit ("never sensed", the
    excused kind), one a return hit ("sensed, not kept", which counts against the map); a phantom disc
    beside the box is "the box"."""
    robots = np.array([[3.0, 3.0, 0.0]])
    world = SimpleNamespace(task=SimpleNamespace(half_extents=(0.6, 0.4), sensing_radius=1.5, arena_size=8.0),
                            env=SimpleNamespace(task=SimpleNamespace(true_poses=lambda physics: robots),
                                                physics=None))
    truth = _Source((0.0, 0.0, 0.0), [(1.5, 0.0, 0.25), (-1.5, 0.0, 0.25)])
    source = _Source((0.0, 0.0, 0.0), [(0.0, 0.75, 0.25)])
    causes = perception_agreement._causes(world, source, truth, hit={1})
    assert causes["missed: never sensed"] == 1 and causes["missed: sensed, not kept"] == 1
    assert causes["extra: the box"] == 1
    assert perception_agreement._causes(world, source, truth)["missed: never sensed"] == 2  # no hits known
