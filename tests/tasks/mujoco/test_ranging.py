"""Ray casting on a small hand-built model, and the laser in the full task."""

import math

import mujoco
import numpy as np
import pytest

from sqkf.errors import ConfigError
from tasks.mujoco.sensors import ranging

from .helpers import PARKED, scripted_env, settle

_XML = """
<mujoco>
  <worldbody>
    <body name="robot" pos="0 0 0.3">
      <geom name="own" type="box" size="0.2 0.2 0.2" group="3"/>
    </body>
    <geom name="wall" type="box" pos="1.0 0 0.3" size="0.05 2 0.3" group="3"/>
    <geom name="visual" type="box" pos="0.5 0 0.3" size="0.01 2 0.3" group="2" contype="0" conaffinity="0"/>
    <geom name="far" type="box" pos="0 -3 0.3" size="2 0.05 0.3" group="3"/>
  </worldbody>
</mujoco>
"""


def test_ray_caster_hides_own_geoms_and_visuals():
    m = mujoco.MjModel.from_xml_string(_XML)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    body = m.body("robot").id
    own = [m.geom("own").id]
    caster = ranging.RayCaster(m, body, np.zeros(3), ranging.fan_directions(3, math.pi), None, 1.5, own, [3])
    ranges = caster.cast(m, d)
    # -90° (toward -y): the far wall is 2.95 m away, beyond the 1.5 m range; 0°: the wall at 0.95 m.
    np.testing.assert_allclose(ranges, [1.5, 0.95, 1.5], atol=1e-9)
    assert caster.geom_ids[1] == m.geom("wall").id and caster.geom_ids[0] == -1
    assert m.geom_group[own[0]] == 3  # restored after the cast


def test_fan_directions():
    dirs = ranging.fan_directions(181, math.pi)
    assert dirs.shape == (181, 3)
    np.testing.assert_allclose(dirs[[0, 90, 180]], [[0, -1, 0], [1, 0, 0], [0, 1, 0]], atol=1e-12)


def test_laser_sees_box_face_and_obstacle_at_true_ranges():
    """A 3-DX faces the box's rear face 1.0 m away; a bin stands 1.2 m to its left; a crate 2.5 m ahead-right
    is beyond the 1.5 m detection radius and must not show."""
    env = scripted_env("realistic", seed=4)
    task, physics = env.task, env.physics
    robots = list(PARKED)
    robots[1] = (-2.0, 0.0, 0.0)
    task.place(physics, box=(-2.0 + 0.018 + 1.0 + 0.6, 0.0, 0.0), robots=robots,
               obstacles=[("bin", -2.0 + 0.018, 1.2 + 0.25, 0.0), ("crate", 0.5, -1.5, 0.0)], goal=(3.0, 3.0))
    settle(env, 3)
    rb = task.robots[1]
    true = rb.cast_laser(physics)
    obs = env.step([np.zeros(2)] * 3).observation[1]["laser"]
    angles = np.linspace(-90, 90, 181)
    ahead = np.abs(angles) < 1
    left = np.abs(angles - 90) < 1
    laser_x = task.true_poses(physics)[1][0] + 0.018
    box_rear = task.box_pose(physics)[0] - 0.6
    bin_edge = 1.2  # from the laser axis to the bin's surface (site y = 0)
    np.testing.assert_allclose(true[ahead], box_rear - laser_x, atol=2e-3)
    np.testing.assert_allclose(true[left], bin_edge, atol=2e-3)
    sigma = task.config.noise.laser_noise_std
    hits = obs < rb.sensing.laser_max_range
    assert np.all(np.abs(obs[ahead & hits] - (box_rear - laser_x)) < 5 * sigma + 2e-3)
    # Nothing beyond the detection radius: every return lies within it, and the crate (2.5 m) is absent.
    assert np.all(true <= rb.sensing.laser_max_range)
    right = (angles < -30) & (angles > -80)
    assert np.all(true[right] == rb.sensing.laser_max_range)
    print(f"\nlaser: box face {true[ahead].mean():.4f} m (true {box_rear - laser_x:.4f}), "
          f"bin {true[left].mean():.4f} m (true {bin_edge:.4f}), noisy box face {obs[ahead].round(3)}")


def test_sonar_sees_the_box():
    env = scripted_env("perfect")
    task, physics = env.task, env.physics
    robots = list(PARKED)
    robots[1] = (-2.0, 0.0, 0.0)
    task.place(physics, box=(-2.0 + 0.8 + 0.6, 0.0, 0.0), robots=robots, obstacles=[])
    sonar = task.robots[1].cast_sonar(physics)
    # Front sonars 3 and 4 sit at x = 0.166 m and look ±10° off the axis; the face is at x = 0.8 m.
    assert sonar[3] == pytest.approx(0.8 - 0.166, abs=0.03)
    assert sonar[0] == task.robots[1].sensing.sonar_max_range


def test_scans_are_cast_only_at_the_sensing_rate():
    env = scripted_env("realistic")
    calls = {"laser": 0, "sonar": 0}
    for robot in env.task.robots:
        for kind in calls:
            caster = getattr(robot, f"{kind}_caster")
            original = caster.cast_raw

            def counted(model, data, *args, _original=original, _kind=kind, **kwargs):
                calls[_kind] += 1
                return _original(model, data, *args, **kwargs)

            caster.cast_raw = counted
    for _ in range(8):  # 0.8 s: laser every 0.2 s, sonar every 0.4 s
        env.step([np.zeros(2)] * 3)
    assert calls == {"laser": 3 * 4, "sonar": 3 * 2}


def test_ray_scene_casts_match_the_compiled_model():
    """The laser and sonar cast in the task's ray scene give the same ranges and hit geoms as the same casts
    in the compiled model, along a driven trajectory with obstacles and the other robots in view."""
    from tasks.mujoco import make_env

    env = make_env("realistic", seed=3)
    env.reset()
    task, physics = env.task, env.physics
    assert task.sensors.ray_scene is not None
    m, d = physics.model.ptr, physics.data.ptr
    pairs = []
    for i, rb in enumerate(task.robots):
        in_scene = (rb._laser_caster, rb._sonar_caster)
        rb.use_ray_scene(None)
        pairs += list(zip((rb._laser_caster, rb._sonar_caster), in_scene))
        rb.use_ray_scene(task.sensors.ray_scene, i)
    rs = np.random.RandomState(0)
    hits = 0
    for step in range(60):
        env.step([rs.uniform(-4.0, 6.0, size=2) for _ in task.robots])
        if step % 3:
            continue
        for model_caster, scene_caster in pairs:
            np.testing.assert_array_equal(scene_caster.cast(m, d), model_caster.cast(m, d))
            np.testing.assert_array_equal(scene_caster.geom_ids, model_caster.geom_ids)
            hits += int(np.count_nonzero(model_caster.geom_ids >= 0))
    assert hits > 100
    groups = m.geom_group.copy()
    for model_caster, _ in pairs:
        model_caster.cast(m, d)
    np.testing.assert_array_equal(m.geom_group, groups)  # the compiled model's groups are restored


def test_ray_scene_falls_back_for_meshes():
    xml = _XML.replace('<geom name="wall" type="box" pos="1.0 0 0.3" size="0.05 2 0.3" group="3"/>',
                       '<geom name="wall" type="mesh" mesh="m" pos="1.0 0 0.3" group="3"/>').replace(
        "<worldbody>", '<asset><mesh name="m" vertex="0 0 0 1 0 0 0 1 0 0 0 1"/></asset><worldbody>')
    m = mujoco.MjModel.from_xml_string(xml)
    assert ranging.RayScene.build(m, [3], [[m.geom("own").id]]) is None
    m = mujoco.MjModel.from_xml_string(_XML)
    scene = ranging.RayScene.build(m, [3], [[m.geom("own").id]])
    assert scene is not None
    assert set(scene.source.tolist()) == {m.geom("own").id, m.geom("wall").id, m.geom("far").id}


def test_ray_scene_cuts_long_static_boxes_into_pieces_without_changing_a_cast():
    """The 4 m walls of the small model are cut into pieces; a fan of rays from several origins and
    headings, some hitting a wall near a cut, gives the same ranges and hit geoms as the uncut scene."""
    m = mujoco.MjModel.from_xml_string(_XML)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    body, own = m.body("robot").id, [m.geom("own").id]
    scenes = {length: ranging.RayScene.build(m, [3], [own], piece_length=length) for length in (None, 0.5)}
    assert scenes[None].model.ngeom == 3
    # The 0.4 m robot box stays whole; each 4 m x 0.6 m wall face is cut into 8 x 2 pieces.
    assert scenes[0.5].model.ngeom == 1 + 16 + 16
    ranges = {}
    for length, scene in scenes.items():
        out = []
        for x, y, yaw in [(0.0, 0.0, 0.0), (0.3, -1.0, 0.4), (-0.5, 0.7, -2.0), (0.2, 0.0, math.pi / 2)]:
            caster = ranging.RayCaster(m, body, np.array([x, y, 0.0]), ranging.fan_directions(721, 2 * math.pi,
                                       yaw), None, 5.0, own, [3], scene=scene, owner=0)
            out.append((caster.cast(m, d), caster.geom_ids.copy()))
        ranges[length] = out
    hits = 0
    for (cut, cut_ids), (whole, whole_ids) in zip(ranges[0.5], ranges[None]):
        np.testing.assert_array_equal(cut, whole)
        np.testing.assert_array_equal(cut_ids, whole_ids)
        hits += int(np.count_nonzero(whole_ids == m.geom("wall").id))
    assert hits > 100
    with pytest.raises(ConfigError, match="piece_length must be"):
        ranging.RayScene(m, [3], [own], piece_length=0.0)
