"""The decision level's shortcuts give exactly what the work they save would have given."""

import math

import numpy as np
import pytest

from tasks.mujoco.control.approach import TeamApproach
from tasks.mujoco.control.geometry import Footprint
from tasks.mujoco.control.planner import polyline_distance, polyline_within

FOOT = [Footprint(-0.25, 0.25, 0.25), Footprint(-0.24, 0.24, 0.19), Footprint(-0.24, 0.24, 0.19)]
BOX = np.array([0.0, 0.0, 0.0, 0.6, 0.4])


def test_polyline_within_answers_as_the_full_distance_does_at_every_limit():
    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(400):
        a = rng.uniform(-3.0, 3.0, size=(int(rng.integers(1, 6)), 2))
        b = rng.uniform(-3.0, 3.0, size=(int(rng.integers(1, 6)), 2))
        d = polyline_distance(a, b)
        # Limits at the distance itself and one ulp either side, where the bounding-box test must not err,
        # and a spread of others.
        for limit in (d, math.nextafter(d, math.inf), math.nextafter(d, -math.inf), *rng.uniform(0.0, 2.0, 4)):
            assert polyline_within(a, b, limit) == (d < limit), (a, b, limit, d)
            checked += 1
    assert checked == 400 * 7


def test_polyline_within_of_crossing_touching_and_single_point_lines():
    cross_a, cross_b = np.array([[-1.0, 0.0], [1.0, 0.0]]), np.array([[0.0, -1.0], [0.0, 1.0]])
    assert polyline_distance(cross_a, cross_b) == 0.0
    assert polyline_within(cross_a, cross_b, 1e-12) and not polyline_within(cross_a, cross_b, 0.0)
    point = np.array([0.5, 2.0])
    assert polyline_within(cross_a, point, 2.0 + 1e-9) and not polyline_within(cross_a, point, 2.0)
    far = np.array([[5.0, 5.0], [6.0, 6.0]])
    assert not polyline_within(cross_a, far, 1.0)


def _team():
    poses = np.array([(-2.0, -2.0, 0.0), (2.5, 2.5, 0.0), (2.5, -2.5, 0.0)])
    team = TeamApproach(FOOT, 4.0)
    team.start({0: np.array([-0.89, 0.0, 0.0])}, [0, 1, 2], BOX, np.zeros((0, 3)), np.repeat(poses[None], 3, axis=0))
    return team, poses


def test_a_repeated_plan_is_the_one_planned_first_and_is_not_planned_again():
    team, view = _team()
    calls = []
    inner = team._plan
    team._plan = lambda *args: calls.append(args) or inner(*args)
    first = team.plan(0, view)
    assert first is not None and len(calls) == 1
    again = team.plan(0, view)
    assert len(calls) == 1, "the same view, target, box and obstacles: no new search"
    np.testing.assert_array_equal(again.path, first.path)
    np.testing.assert_array_equal(again.approach, first.approach)
    assert again.target is team.targets[0] and again.tight == first.tight
    again.path[:] = 99.0  # a caller's changes do not reach the kept plan
    np.testing.assert_array_equal(team.plan(0, view).path, first.path)
    moved = view.copy()
    moved[1, 0] += 0.01  # a peer's shared pose changed: planned anew
    assert team.plan(0, moved) is not None and len(calls) == 2


def test_a_kept_plan_equals_a_fresh_team_planning_the_same_view():
    team, view = _team()
    team.plan(0, view)
    kept = team.plan(0, view)
    fresh = _team()[0].plan(0, view)
    np.testing.assert_array_equal(kept.path, fresh.path)
    np.testing.assert_array_equal(kept.approach, fresh.approach)


def test_the_kept_beam_fan_is_what_each_scan_computed_before():
    from tasks.mujoco.control.docking import LaserMount

    rng = np.random.default_rng(5)
    for yaw in (0.0, 0.013, -0.02):
        mount = LaserMount(0.1, 0.0, yaw, 8.0)
        angles, cos, sin = mount.beam_fan(181)
        np.testing.assert_array_equal(angles, yaw + np.linspace(-math.pi / 2, math.pi / 2, 181))
        assert mount.beam_fan(181)[1] is cos, "kept, not recomputed"
        assert not cos.flags.writeable
        for _ in range(200):  # a subset of the kept cosines is, bit for bit, the cosines of the subset
            keep = rng.random(181) < rng.uniform(0.05, 1.0)
            assert np.array_equal(cos[keep], np.cos(angles[keep])) and np.array_equal(sin[keep], np.sin(angles[keep]))


def _explained_numpy(m, points, box, peers, radii, slack=None, peer_slack=None):
    """The obstacle map's ``explained`` as numpy expressions (its form before it was compiled)."""
    cfg = m.config
    sx, sy = (0.0, 0.0) if slack is None else (float(slack[0]), float(slack[1]))
    c, s = math.cos(box[2]), math.sin(box[2])
    dx, dy = points[:, 0] - box[0], points[:, 1] - box[1]
    on_box = ((np.abs(c * dx + s * dy) <= m.half_box[0] + cfg.box_margin + sx)
              & (np.abs(c * dy - s * dx) <= m.half_box[1] + cfg.box_margin + sy))
    out = on_box | (np.maximum(np.abs(points[:, 0]), np.abs(points[:, 1])) >= m.half_arena - cfg.wall_margin)
    for k, ((px, py, _), r) in enumerate(zip(peers, radii)):
        if peer_slack is None or not (peer_slack[k][0] or peer_slack[k][1]):
            out |= np.hypot(points[:, 0] - px, points[:, 1] - py) <= r + cfg.peer_margin
            continue
        u, v = points[:, 0] - px, points[:, 1] - py
        along = np.maximum(np.abs(c * u + s * v) - float(peer_slack[k][0]), 0.0)
        across = np.maximum(np.abs(c * v - s * u) - float(peer_slack[k][1]), 0.0)
        out |= np.hypot(along, across) <= r + cfg.peer_margin
    return out


def test_the_compiled_explained_is_the_numpy_form_on_every_point():
    from tasks.mujoco.perception.obstacle_map import ObstacleMap

    m = ObstacleMap(4.0, (0.6, 0.4))
    rng = np.random.default_rng(3)
    for trial in range(300):
        box = np.array([*rng.uniform(-2.0, 2.0, 2), rng.uniform(-math.pi, math.pi)])
        peers = np.column_stack([rng.uniform(-3.5, 3.5, (2, 2)), rng.uniform(-3.0, 3.0, 2)])
        radii = rng.uniform(0.2, 0.35, 2)
        points = np.vstack([rng.uniform(-4.0, 4.0, (150, 2)),  # and points on the box's and peers' margins
                            box[:2] + (0.6 + 0.2) * np.array([math.cos(box[2]), math.sin(box[2])]),
                            peers[:, :2] + np.column_stack([radii + 0.15, np.zeros(2)])])
        slack = None if trial % 3 == 0 else np.array([0.0, 0.6]) if trial % 3 == 1 else np.full(2, 0.6)
        peer_slack = None if trial % 2 else np.array([[0.0, 0.0], [0.6, 0.0]])
        got = m.explained(points, box, peers, radii, slack, peer_slack)
        want = _explained_numpy(m, points, box, peers, radii, slack, peer_slack)
        assert got.dtype == bool and np.array_equal(got, want), trial
    assert not m.explained(np.array([[np.nan, 0.0]]), np.zeros(3), np.zeros((0, 3)), np.zeros(0))[0]
    assert m.explained(np.zeros((0, 2)), np.zeros(3), np.zeros((0, 3)), np.zeros(0)).shape == (0,)


def _clear_free_numpy(m, laser, ranges, pose):
    """The cells ``clear_free`` drops, by its numpy form (before it was compiled)."""
    keys, centres = m._keys()
    c, s = math.cos(float(pose[2])), math.sin(float(pose[2]))
    dx, dy = centres[:, 0] - pose[0], centres[:, 1] - pose[1]
    local = np.empty((len(keys), 2))
    local[:, 0] = c * dx + s * dy
    local[:, 1] = -s * dx + c * dy
    local -= laser.origin
    dist = np.hypot(local[:, 0], local[:, 1])
    bearing = np.arctan2(local[:, 1], local[:, 0])
    beam_angles, step = m._beam_angles(laser)
    beam = np.rint((bearing - beam_angles[0]) / step).astype(int)
    inside = (beam >= 0) & (beam < len(beam_angles))
    measured = np.asarray(ranges, dtype=float)[np.minimum(np.maximum(beam, 0), len(beam_angles) - 1)]
    returned = measured < laser.max_range * (1.0 - 1e-6)
    gone = inside & returned & (dist + m.config.free_margin < measured)
    return {keys[k] for k in np.flatnonzero(gone)}


def test_the_compiled_frames_and_free_space_clearing_are_the_numpy_forms():
    from tasks.mujoco.perception.laser_lines import LaserModel
    from tasks.mujoco.perception.obstacle_map import ObstacleMap, points_to_world
    from tasks.mujoco.sensors.ranging import LASER_FOV, fan_directions

    dirs = fan_directions(181, LASER_FOV)[:, :2]
    laser = LaserModel(np.array([0.13, 0.01]), dirs / np.linalg.norm(dirs, axis=1, keepdims=True), 4.0)
    rng = np.random.default_rng(8)
    dropped = 0
    for trial in range(150):
        pose = np.array([*rng.uniform(-3.0, 3.0, 2), rng.uniform(-math.pi, math.pi)])
        points = rng.uniform(-3.0, 3.0, (60, 2))
        c, s = math.cos(pose[2]), math.sin(pose[2])
        want = np.column_stack([pose[0] + c * points[:, 0] - s * points[:, 1],
                                pose[1] + s * points[:, 0] + c * points[:, 1]])
        assert np.array_equal(points_to_world(points, pose), want)
        m = ObstacleMap(4.0, (0.6, 0.4))
        m._cells = {(int(i), int(j)): (0.0, 0.0) for i, j in rng.integers(-70, 70, (80, 2))}
        ranges = np.where(rng.random(181) < 0.2, 4.0, rng.uniform(0.1, 4.0, 181))
        gone = _clear_free_numpy(m, laser, ranges, pose)
        before = set(m._cells)
        m.clear_free(laser, ranges, pose)
        assert before - set(m._cells) == gone, trial
        dropped += len(gone)
    assert dropped > 100, "the scans saw through many cells"


def _observe_numpy(cc, g1, g2, contacts, pushing):
    """``ContactClassifier.observe`` as numpy expressions (its form before it was compiled)."""
    touching_box = np.zeros(cc.n, dtype=bool)
    touching_pairs = np.zeros((cc.n, cc.n), dtype=bool)
    keep = cc._relevant[g1] & cc._relevant[g2]
    g1, g2 = g1[keep], g2[keep]
    if len(g1):
        box1, box2 = cc.is_box[g1], cc.is_box[g2]
        obs1, obs2 = cc.is_obstacle[g1], cc.is_obstacle[g2]
        wall1, wall2 = cc.is_wall[g1], cc.is_wall[g2]
        contacts.box_obstacle |= bool(np.any((box1 & obs2) | (box2 & obs1)))
        contacts.box_wall |= bool(np.any((box1 & wall2) | (box2 & wall1)))
        o1, o2 = cc.owner[g1], cc.owner[g2]
        pushing = np.asarray(pushing, dtype=bool)
        both = (o1 >= 0) & (o2 >= 0) & (o1 != o2)
        pushed = both.copy()
        pushed[both] = pushing[o1[both]] & pushing[o2[both]]
        approach = both & ~pushed
        touching_pairs[o1[both], o2[both]] = True
        touching_pairs[o2[both], o1[both]] = True
        approach[approach] = contacts._pair_clear[o1[approach], o2[approach]]
        for kind, mask in ((contacts.robot_robot, approach), (contacts.push_robot_robot, pushed)):
            kind[o1[mask]] = True
            kind[o2[mask]] = True
        for own, other_box, other_obs in ((o1, box2, obs2), (o2, box1, obs1)):
            mine = own >= 0
            touching_box[own[mine & other_box]] = True
            contacts.robot_obstacle[own[mine & other_obs]] = True
    newly = touching_box & contacts._clear_of_box & ~np.asarray(pushing, dtype=bool)
    contacts.robot_box |= newly
    contacts._clear_of_box |= ~touching_box
    contacts._pair_clear |= ~touching_pairs


def _flags(c):
    return (c.box_obstacle, c.box_wall, *(a.tobytes() for a in (c.robot_robot, c.push_robot_robot, c.robot_box,
                                                                 c.robot_obstacle, c._clear_of_box, c._pair_clear)))


def test_the_compiled_contact_classification_is_the_numpy_form():
    from types import SimpleNamespace

    from tasks.mujoco.contacts import ContactClassifier, StepContacts

    cc = object.__new__(ContactClassifier)  # geoms: 0 floor, 1-6 robots 0..2 (two each), 7 box, 8-9 obstacles, 10 wall
    cc.n = 3
    cc.owner = np.array([-1, 0, 0, 1, 1, 2, 2, -1, -1, -1, -1], dtype=np.int64)
    cc.is_box = np.arange(11) == 7
    cc.is_obstacle = np.isin(np.arange(11), (8, 9))
    cc.is_wall = np.arange(11) == 10
    cc._relevant = (cc.owner >= 0) | cc.is_box | cc.is_obstacle | cc.is_wall
    rng = np.random.default_rng(2)
    for trial in range(60):
        got, want = StepContacts(3), StepContacts(3)
        for _ in range(12):  # a decision step's control steps, the flags carried from one to the next
            k = int(rng.integers(0, 8))
            g1 = rng.integers(0, 11, k).astype(np.int32)
            g2 = rng.integers(0, 11, k).astype(np.int32)
            pushing = rng.random(3) < 0.4
            contact = SimpleNamespace(geom1=np.concatenate([g1, [0, 0]]).astype(np.int32),
                                      geom2=np.concatenate([g2, [0, 0]]).astype(np.int32))
            physics = SimpleNamespace(data=SimpleNamespace(ptr=SimpleNamespace(ncon=k, contact=contact)))
            cc.observe(physics, got, list(pushing))
            _observe_numpy(cc, g1, g2, want, list(pushing))
            assert _flags(got) == _flags(want), trial
    assert got.robot_robot.dtype == bool and isinstance(got.box_obstacle, bool)


def test_the_compiled_scan_points_are_the_numpy_form():
    from tasks.mujoco.perception.laser_lines import LaserModel

    rng = np.random.default_rng(4)
    angles = np.linspace(-math.pi / 2, math.pi / 2, 181) + 0.01
    laser = LaserModel(np.array([0.131, -0.004]), np.column_stack([np.cos(angles), np.sin(angles)]), 4.0)
    for _ in range(100):
        ranges = np.where(rng.random(181) < 0.3, 4.0, rng.uniform(0.05, 4.0, 181))
        beams = np.nonzero(ranges < laser.max_range * (1.0 - 1e-6))[0]
        want = laser.origin + ranges[beams, None] * laser.directions[beams]
        points, got_beams = laser.points(ranges)
        assert np.array_equal(points, want) and np.array_equal(got_beams, beams) and got_beams.dtype == beams.dtype
    assert laser.points(np.full(181, 4.0))[0].shape == (0, 2)


def test_line_fit_and_median_are_numpys_to_the_last_bit():
    from tasks.mujoco.control.docking import _median, line_fit

    rng = np.random.default_rng(6)
    for n in (2, 3, 8, 9, 30, 181):
        for _ in range(50):
            u = rng.uniform(-0.5, 0.5, n) * rng.choice([1e-3, 1.0, 5.0])
            v = 0.7 + 0.05 * u + rng.normal(0.0, 0.01, n)
            slope, intercept = line_fit(u, v)
            want = np.polyfit(u, v, 1)
            assert slope == want[0] and intercept == want[1] and isinstance(slope, np.float64)
            assert _median(v) == np.median(v)
    with pytest.warns(np.exceptions.RankWarning):
        line_fit(np.ones(5), np.arange(5.0))
    with pytest.raises(ValueError, match="same non-zero length"):
        line_fit(np.ones(3), np.ones(4))


def test_the_beam_fan_memo_stays_small_and_right():
    from tasks.mujoco.control import docking

    for k in range(3 * docking._MAX_FANS):
        mount = docking.LaserMount(0.1, 0.0, 1e-3 * k, 8.0)
        np.testing.assert_array_equal(mount.beam_angles(181), 1e-3 * k + np.linspace(-math.pi / 2, math.pi / 2, 181))
        assert len(docking._FANS) <= docking._MAX_FANS
