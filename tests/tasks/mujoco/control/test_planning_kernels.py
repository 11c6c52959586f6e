"""The compiled approach geometry and path search against their numpy/scipy reference, on random scenes."""

from __future__ import annotations

import numpy as np
import pytest

from tasks.mujoco.control import geometry
from tasks.mujoco.control.geometry import Footprint, Scene, rectangle
from tasks.mujoco.control.planner import GridPlanner, segment_clear
from tests.tasks.mujoco.control import reference_planning as ref

P3DX = Footprint(-0.2875, 0.1975, 0.1905)


def _random_scene(rng):
    """A box, 0-2 bins and 0-2 peers' footprints in the 8 m arena: (discs, rectangles)."""
    k = rng.integers(0, 3)
    discs = np.column_stack([rng.uniform(-3, 3, (k, 2)), rng.uniform(0.15, 0.35, k)])
    box = [*rng.uniform(-2, 2, 2), rng.uniform(-3, 3), 0.6, 0.4]
    peers = [rectangle((*rng.uniform(-3.5, 3.5, 2), rng.uniform(-3, 3)), P3DX) for _ in range(rng.integers(0, 3))]
    return discs, np.array([box, *peers])


def test_point_clearances_are_bit_identical_to_the_reference():
    rng = np.random.default_rng(0)
    for _ in range(50):
        discs, rects = _random_scene(rng)
        points = rng.uniform(-4.2, 4.2, (400, 2))
        np.testing.assert_array_equal(Scene(4.0, discs, rects).clearance(points),
                                      ref.ReferenceScene(4.0, discs, rects).clearance(points))
        np.testing.assert_array_equal(geometry._point_rect_distance(points, rects[0]),
                                      ref._point_rect_distance(points, rects[0]))


def test_rectangle_distances_match_the_reference():
    rng = np.random.default_rng(1)
    overlaps = 0
    for _ in range(60):
        discs, rects = _random_scene(rng)
        scene, reference = Scene(4.0, discs, rects), ref.ReferenceScene(4.0, discs, rects)
        queries = np.array([rectangle((*rng.uniform(-4, 4, 2), rng.uniform(-3, 3)), P3DX) for _ in range(10)])
        batch = scene.rectangles_clearance(queries)
        for q, b in zip(queries, batch):
            assert scene.rectangle_clearance(q) == b
            assert b == pytest.approx(reference.rectangle_clearance(q), abs=1e-12)
            other = np.array([*(q[:2] + rng.uniform(-0.6, 0.6, 2)), rng.uniform(-3, 3), 0.3, 0.2])
            overlap = geometry.rectangles_overlap(q, other)
            overlaps += overlap
            assert overlap == ref.rectangles_overlap(q, other)
            assert geometry.rectangle_distance(q, other) == pytest.approx(ref.rectangle_distance(q, other), abs=1e-12)
    assert 0 < overlaps < 600  # both outcomes were exercised


def test_segment_checks_match_the_reference():
    rng = np.random.default_rng(2)
    outcomes = set()
    for _ in range(200):
        discs, rects = _random_scene(rng)
        a, b = rng.uniform(-3.8, 3.8, 2), rng.uniform(-3.8, 3.8, 2)
        c = rng.uniform(0.0, 0.5)
        new = segment_clear(Scene(4.0, discs, rects), a, b, c)
        assert new == ref.segment_clear(ref.ReferenceScene(4.0, discs, rects), a, b, c)
        outcomes.add(new)
    assert outcomes == {True, False}


def test_planner_paths_match_the_scipy_reference():
    """Same paths as the scipy Dijkstra planner: the costs are the same sums, so only exactly tied paths could
    differ (none in this sample; any such path must still be clear and as long)."""
    rng = np.random.default_rng(3)
    planner, reference = GridPlanner(4.0), ref.ReferencePlanner(4.0)
    found = identical = 0
    for _ in range(80):
        discs, rects = _random_scene(rng)
        scene, ref_scene = Scene(4.0, discs, rects), ref.ReferenceScene(4.0, discs, rects)
        clearance = P3DX.radius + rng.choice([0.06, 0.12])
        start, goal = rng.uniform(-3.5, 3.5, 2), rng.uniform(-3.5, 3.5, 2)
        new, old = planner.plan(scene, start, goal, clearance), reference.plan(ref_scene, start, goal, clearance)
        assert (new is None) == (old is None)
        if new is None:
            continue
        found += 1
        if new.shape == old.shape and np.array_equal(new, old):
            identical += 1
            continue
        for a, b in zip(new[:-1], new[1:]):
            assert segment_clear(scene, a, b, clearance) or np.array_equal(a, start)
        length = np.linalg.norm(np.diff(new, axis=0), axis=1).sum()
        assert length == pytest.approx(np.linalg.norm(np.diff(old, axis=0), axis=1).sum(), rel=0.01)
    assert found >= 40
    assert identical >= 0.95 * found


def test_reachable_costs_match_the_scipy_reference():
    rng = np.random.default_rng(4)
    planner, reference = GridPlanner(4.0), ref.ReferencePlanner(4.0)
    for _ in range(6):
        discs, rects = _random_scene(rng)
        scene, ref_scene = Scene(4.0, discs, rects), ref.ReferenceScene(4.0, discs, rects)
        start = rng.uniform(-3.5, 3.5, 2)
        cost, pred = planner.reachable(scene, start, 0.3)
        ref_cost, ref_pred = reference.reachable(ref_scene, start, 0.3)
        reached = np.isfinite(ref_cost)
        np.testing.assert_array_equal(np.isfinite(cost), reached)
        np.testing.assert_allclose(cost[reached], ref_cost[reached], rtol=1e-12)
        assert (pred == ref_pred).mean() > 0.99
        if reached.any():
            cell = int(np.flatnonzero(reached)[np.argmax(cost[reached])])
            path = planner.path_to_cell(scene, start, cell, pred, 0.3)
            assert path[-1] == pytest.approx(planner.cells[cell])


def test_cell_clearances_are_cached_per_scene_content():
    planner = GridPlanner(4.0)
    scene = Scene(4.0, [(0.0, 1.4, 0.3)], [(0.0, 0.0, 0.3, 0.6, 0.4)])
    assert planner.plan(scene, (-3.0, 0.1), (3.0, -0.2), 0.5) is not None
    memo = planner._clearances(scene)
    touched = np.isfinite(memo)
    assert 0 < touched.sum() < len(memo)  # only the cells the search touched
    np.testing.assert_array_equal(memo[touched], scene.clearance(planner.cells[touched]))
    assert planner._clearances(Scene(4.0, [(0.0, 1.4, 0.3)], [(0.0, 0.0, 0.3, 0.6, 0.4)])) is memo
    moved = Scene(4.0, [(0.0, 1.5, 0.3)], [(0.0, 0.0, 0.3, 0.6, 0.4)])
    assert np.isnan(planner._clearances(moved)).all()


def test_batched_footprint_rectangles_are_those_of_rectangle():
    rng = np.random.default_rng(6)
    poses = np.column_stack([rng.uniform(-3, 3, (50, 2)), rng.uniform(-4, 4, 50)])
    for inflate in (0.0, 0.03):
        batch = geometry.rectangles(poses, P3DX, inflate)
        np.testing.assert_array_equal(batch, np.array([rectangle(p, P3DX, inflate) for p in poses]))
    scene = Scene(4.0, [(0.0, 1.4, 0.3)], [(0.0, 0.0, 0.3, 0.6, 0.4)])
    clear = scene.rectangles_clearance(geometry.rectangles(poses, P3DX))
    assert clear.min() == 0.0 < clear.max()  # some overlap a shape, some do not
    np.testing.assert_array_equal(clear, [scene.rectangle_clearance(rectangle(p, P3DX)) for p in poses])


def test_an_enclosed_start_answers_later_goals_without_searching(monkeypatch):
    """A start inside a ring of bins reaches no goal outside; the first failed search marks what it reaches,
    and the next goals from there are answered from that, with the same answers as the reference."""
    ring = [(1.2 * np.cos(a), 1.2 * np.sin(a), 0.3) for a in np.linspace(0, 2 * np.pi, 12, endpoint=False)]
    scene, reference = Scene(4.0, ring), ref.ReferenceScene(4.0, ring)
    planner, old = GridPlanner(4.0), ref.ReferencePlanner(4.0)
    calls = []
    inner = GridPlanner._search
    monkeypatch.setattr(GridPlanner, "_search", lambda self, *a: calls.append(a) or inner(self, *a))
    goals = [(3.0, 0.0), (-3.0, 1.0), (0.0, -3.0), (0.4, 0.3)]
    for goal in goals:
        new = planner.plan(scene, (0.0, 0.0), goal, 0.45)
        expected = old.plan(reference, (0.0, 0.0), goal, 0.45)
        assert (new is None) == (expected is None)
        if new is not None:
            np.testing.assert_array_equal(new, expected)
    assert planner.plan(scene, (0.0, 0.0), goals[0], 0.45) is None
    assert len(calls) == 1  # the first goal's search; the inner goal is in line of sight
