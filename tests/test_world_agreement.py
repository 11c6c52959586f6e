"""The planar and the MuJoCo world agree on which robot subsets move the box, and in which direction."""

import math

import pytest

from analysis.tools import world_agreement as wa
from tasks.planar import PlanarConfig


@pytest.fixture(scope="module")
def measured():
    return wa.measure()


def test_every_subset_and_location_set_is_measured(measured):
    task, cases = measured
    assert {case.robots for case in cases} == set(wa.subsets(3))
    assert len(wa.subsets(3)) == 7
    for case in cases:
        assert case.locations in wa.LOCATION_SETS[len(case.robots)]
        assert math.isfinite(case.mujoco.distance) and math.isfinite(case.planar.distance)


def test_the_worlds_agree_on_moved_and_direction(measured):
    task, cases = measured
    disagree = [(case.robots, case.locations) for case in cases if not case.borderline and not case.agrees(task)]
    assert disagree == []
    # Few cases are borderline; since the elliptic friction cone and the bumpers' own friction, they agree too
    # (two 3-DX at 45 deg to the box's axes, load 1.01; the 3-AT against a 3-DX head-on, load 0.98).
    assert sum(case.borderline for case in cases) <= 3
    assert [(case.robots, case.locations) for case in cases if not case.agrees(task)] == []
    # The measurement discriminates: one 3-DX alone moves the box in neither world, the 3-AT alone in both.
    alone = {(case.robots, case.locations): case for case in cases if len(case.robots) == 1}
    assert not alone[((1,), (0,))].mujoco.moved(task) and not alone[((1,), (0,))].planar.moved(task)
    assert alone[((0,), (0,))].mujoco.moved(task) and alone[((0,), (0,))].planar.moved(task)


def test_the_old_uncalibrated_planar_defaults_would_disagree(measured):
    # The planar world's former defaults (15 kg, mu 0.5, 70 N / 50 N, uniform support) held the 3-AT alone.
    task, cases = measured
    old = PlanarConfig(box_mass=15.0, box_friction=0.5, push_force_p3at=70.0, push_force_p3dx=50.0,
                       box_support="uniform")
    case = next(c for c in cases if c.robots == (0,) and c.locations == (0,))
    assert not wa.planar_push(task, old, case.robots, case.locations).moved(task)
    assert case.mujoco.moved(task)


def test_table_prints_every_case(measured):
    task, cases = measured
    text = wa.table(task, cases)
    assert len(text.splitlines()) == len(cases) + 2
    assert "p3at, p3dx_1, p3dx_2" in text and "MuJoCo/planar" in text
