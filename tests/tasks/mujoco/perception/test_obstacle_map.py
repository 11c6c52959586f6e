"""Laser obstacles (``perception.obstacle_map``): known shapes fitted to what the laser sees of them, returns
explained by the box, peers and walls, and a drifted robot aligned onto the team's box (``laser_box``)."""

import math

import numpy as np
import pytest

from tasks.mujoco.perception import obstacle_map as om
from tasks.mujoco.perception.laser_box import align, alignment
from tasks.mujoco.perception.laser_lines import LaserModel
from tasks.mujoco.perception.obstacle_map import MapConfig, ObstacleMap, cluster_discs
from tasks.mujoco.perception.tracking import LineMeasurement


def _cells(points):
    return np.unique(np.floor(np.asarray(points) / MapConfig().cell).astype(int), axis=0)


def _fit(points, observer):
    cells = _cells(points)
    return cluster_discs(cells, MapConfig(), np.tile(observer, (len(cells), 1)))


@pytest.mark.parametrize("half_span", [math.pi / 2, math.pi / 3])
def test_a_bin_arc_gives_the_bins_footprint(half_span):
    centre = np.array([1.0, -2.0])
    a = np.linspace(-half_span, half_span, 40)
    arc = centre + 0.25 * np.stack([-np.cos(a), np.sin(a)], axis=1)  # its near side, seen from -x
    discs = _fit(arc, (0.0, -2.0))
    assert discs.shape == (1, 3)
    assert np.hypot(*(discs[0, :2] - centre)) < 0.06 and discs[0, 2] == pytest.approx(0.25)
    old = cluster_discs(_cells(arc))  # no observers: the covering disc around the centroid, in front
    assert np.hypot(*(old[0, :2] - centre)) > 0.1


def test_a_crates_sides_give_its_circumscribed_footprint():
    centre = np.array([2.25, -1.0])
    long_side = [(2.0 + x, -1.2) for x in np.linspace(0.0, 0.5, 20)]
    short_side = [(2.0, -1.0 + y) for y in np.linspace(-0.2, 0.2, 20)]
    for points, observer in ((long_side + short_side, (1.0, -2.0)), (long_side, (2.25, -2.0))):
        discs = _fit(points, observer)
        assert discs.shape == (1, 3)
        assert np.hypot(*(discs[0, :2] - centre)) < 0.06, discs
        assert discs[0, 2] == pytest.approx(math.hypot(0.25, 0.2))


def test_a_smear_keeps_its_covering_disc():
    wall = [(x, 1.0) for x in np.linspace(0.0, 1.5, 40)]  # longer than any obstacle
    discs = _fit(wall, (0.75, 0.0))
    assert discs.shape == (1, 3) and discs[0, 2] > 0.7


def test_returns_are_explained_by_the_box_peers_and_walls():
    m = ObstacleMap(4.0, (0.6, 0.4))
    box = np.array([0.0, 0.0, math.pi / 2])  # long axis along y
    points = np.array([[0.0, 0.75], [0.65, 0.0], [2.0, 2.0], [3.8, 0.0], [-1.0, -2.0], [-1.0, -2.7]])
    peers = np.array([[2.0, 2.1, 0.0]])
    got = m.explained(points, box, peers, np.array([0.3]))
    assert got.tolist() == [True, False, True, True, False, False]
    m.add(points, box, peers, np.array([0.3]), observer=np.array([-1.0, -1.0]))
    assert m.discs().shape == (0, 3)  # two lone returns are no obstacle (min_cells)


def test_alignment_takes_a_robots_drift_out():
    team = np.array([1.0, 2.0, 0.3])
    drift = np.array([0.2, -0.15, math.radians(4.0)])  # what the robot's dead reckoning added
    own = align(team, drift)  # the box where the drifted robot sees it
    # Its laser lines of two faces of its box: the face normals (world frame) and their offsets.
    lines = []
    for angle in (0.0, math.pi / 2):
        n = np.array([math.cos(own[2] + angle), math.sin(own[2] + angle)])
        lines.append(LineMeasurement(n, float(n @ own[:2]), float(own[2]), 50.0))
    shift = alignment(team, lines)
    robot = align(np.array([0.4, 1.1, 1.0]), drift)
    back = align(robot, shift)
    assert np.allclose(back[:2], (0.4, 1.1), atol=0.02) and abs(back[2] - 1.0) < math.radians(0.5)
    assert alignment(team, []) is None


def test_a_bin_seen_from_two_drifted_poses_keeps_an_obstacles_size():
    centre = np.array([1.0, -2.0])
    a = np.linspace(-math.pi / 2, math.pi / 2, 30)
    arc = centre + 0.25 * np.stack([-np.cos(a), np.sin(a)], axis=1)
    spread = np.vstack([arc, arc + (0.0, 0.2)])  # the second robot's pose 20 cm off
    discs = _fit(spread, (0.0, -2.0))
    assert discs.shape == (1, 3)
    assert discs[0, 2] == pytest.approx(math.hypot(0.25, 0.2))  # the largest kind's, not the spread's
    assert np.hypot(*(discs[0, :2] - (centre + (0.0, 0.1)))) < 0.15


def test_a_beam_through_kept_cells_clears_them_scan_after_scan():
    # A laser at the origin facing +x with 181 beams (1° apart), 1.5 m range; returns seen at (1.0, 0),
    # (1.06, 0) and (0.5, 0.05): later scans reading farther along those bearings see through the cells
    # (centres at bearings of about 1.4° and 8.1°) and drop them.
    a = np.linspace(-math.pi / 2, math.pi / 2, 181)
    laser = LaserModel(np.zeros(2), np.stack([np.cos(a), np.sin(a)], axis=1), 1.5)
    far_box = np.array([10.0, 10.0, 0.0])  # the box far away: it explains nothing here
    m = ObstacleMap(4.0, (0.5, 0.3))
    m.add(np.array([[1.0, 0.0], [1.06, 0.0], [0.5, 0.05]]), far_box, np.zeros((0, 3)), np.zeros(0))
    assert len(m._cells) == 3
    ranges = np.full(181, 1.5)
    ranges[88:95] = 1.4  # the beams about straight ahead return beyond (1.0, 0) and (1.06, 0)
    m.clear_free(laser, ranges, np.zeros(3))
    assert sorted(m._cells) == [(10, 1)], "the cell of (0.5, 0.05) is left"
    ranges[95:101] = 1.2  # the next scan sees past the other one
    m.clear_free(laser, ranges, np.zeros(3))
    assert not m._cells and len(m.discs()) == 0
    m.add(np.array([[1.0, 0.0]]), far_box, np.zeros((0, 3)), np.zeros(0))
    assert len(m._cells) == 1, "cells found after a clearing are kept"


def _welzl_point_by_point(points):
    """The smallest enclosing circle in its textbook incremental form, one point check at a time."""
    pts = points[np.random.default_rng(0).permutation(len(points))]

    def holds(c, r, q):
        return float(np.hypot(*(q - c))) <= r + 1e-9

    c, r = pts[0].copy(), 0.0
    for i in range(1, len(pts)):
        if holds(c, r, pts[i]):
            continue
        c, r = pts[i].copy(), 0.0
        for j in range(i):
            if holds(c, r, pts[j]):
                continue
            c, r = 0.5 * (pts[i] + pts[j]), 0.5 * float(np.hypot(*(pts[i] - pts[j])))
            for k in range(j):
                if not holds(c, r, pts[k]):
                    c, r = om._circumcircle(pts[i], pts[j], pts[k])
    return c, r


def test_enclosing_circle_is_the_point_by_point_one_bit_for_bit():
    # Cell centres (collinear runs, repeated distances, ties at the margin) and scattered points.
    rng = np.random.default_rng(7)
    sets = [(np.unique(rng.integers(-6, 6, size=(n, 2)), axis=0) + 0.5) * 0.05 for n in (1, 2, 3, 5, 12, 40, 90)]
    sets += [rng.normal(size=(n, 2)) for n in (4, 17, 60)]
    sets += [np.stack([np.arange(9) * 0.05, np.zeros(9)], axis=1)]  # one straight row
    for points in sets:
        c, r = om._enclosing_circle(points)
        c0, r0 = _welzl_point_by_point(points)
        assert np.array_equal(c, c0) and r == r0
        assert np.all(np.hypot(*(points - c).T) <= r + 1e-9)


def test_a_maps_discs_are_those_of_its_cells_bit_for_bit_scan_after_scan():
    # Scans that add cells (one seen again from another place), clear some and move the box over some: the
    # map's discs, with the fits of unchanged clusters kept, are every time those clustered afresh.
    rng = np.random.default_rng(3)
    a = np.linspace(-math.pi / 2, math.pi / 2, 181)
    laser = LaserModel(np.zeros(2), np.stack([np.cos(a), np.sin(a)], axis=1), 1.5)
    m = ObstacleMap(4.0, (0.5, 0.3))
    centres = rng.uniform(-2.5, 2.5, size=(8, 2))  # obstacles seen again, from other places
    changed, last = 0, ()
    for step in range(40):
        centre = centres[rng.integers(len(centres))]
        arc = rng.uniform(0, math.pi, size=rng.integers(2, 15))
        points = centre + rng.uniform(0.1, 0.3) * np.stack([np.cos(arc), np.sin(arc)], axis=1)
        box = np.array([*rng.uniform(-3.0, 3.0, size=2), rng.uniform(-math.pi, math.pi)])
        before = dict(m._cells)
        if step % 4 == 3:  # the last returns seen again from elsewhere: only where they were seen from moves
            m.add(*last, rng.uniform(-3.0, 3.0, size=2))
        m.add(points, box, np.zeros((0, 3)), np.zeros(0), rng.uniform(-3.0, 3.0, size=2))
        last = points, box, np.zeros((0, 3)), np.zeros(0)
        if step % 3 == 2:
            m.clear_free(laser, rng.uniform(0.2, 1.5, size=181), np.array([*rng.uniform(-2, 2, size=2), 0.0]))
        changed += dict(m._cells) != before
        keys = sorted(m._cells)
        fresh = cluster_discs(np.array(keys, dtype=float).reshape(-1, 2), m.config,
                              np.array([m._cells[k] for k in keys], dtype=float).reshape(-1, 2))
        assert np.array_equal(m.discs(), fresh)
    assert changed > 20 and len(m.discs()) > 3, "the scans changed the map and left obstacles on it"


def test_adding_with_the_explained_returns_known_keeps_the_same_cells():
    rng = np.random.default_rng(5)
    box, peers, radii = np.array([0.5, 0.0, 0.3]), np.array([[-1.0, 1.0, 0.0]]), np.array([0.2])
    points = rng.uniform(-4.0, 4.0, size=(300, 2))
    asked, told = ObstacleMap(4.0, (0.5, 0.3)), ObstacleMap(4.0, (0.5, 0.3))
    asked.add(points, box, peers, radii, np.zeros(2))
    explained = told.explained(points, box, peers, radii)
    assert 0 < explained.sum() < len(points)
    told.add(points, box, peers, radii, np.zeros(2), explained)
    assert list(asked._cells.items()) == list(told._cells.items())


@pytest.mark.parametrize("config", [MapConfig(), MapConfig(link=0.1), MapConfig(cell=0.07, link=0.5)])
def test_the_cells_links_are_those_of_every_pair_measured(config):
    # Cells in clumps and scattered, unsorted, some off the grid: only nearby columns are measured, and
    # the links are every time those of measuring each pair.
    rng = np.random.default_rng(11)
    sets = [rng.integers(-80, 80, size=(n, 2)).astype(float) for n in (1, 2, 7, 300)]
    sets += [np.unique(rng.integers(-4, 4, size=(60, 2)), axis=0)[::-1].astype(float), rng.uniform(-20, 20, (200, 2))]
    for cells in sets:
        points = (cells + 0.5) * config.cell
        every_pair = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1)) <= config.link
        linked = om._linked(cells, points, config)
        assert np.array_equal(linked, every_pair)
    assert linked.sum() > len(linked), "some cells are linked to others"
