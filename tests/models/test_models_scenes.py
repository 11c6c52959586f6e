"""Every scene compiles and steps without warnings; every folder follows the Menagerie layout and names."""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

import models
from models import MODELS_DIR, UnknownModelError, model_path, scene_path
from models import specs as S
from models.compose import Placement, compose

FOLDERS = ("pioneer3dx", "pioneer3at", "box", "obstacles", "arena")
SECTION_ORDER = [
    "compiler",
    "option",
    "visual",
    "asset",
    "default",
    "worldbody",
    "actuator",
    "sensor",
    "keyframe",
]


def _step_with_noise(model: mujoco.MjModel, seconds: float, seed: int) -> mujoco.MjData:
    rng = np.random.default_rng(seed)
    data = mujoco.MjData(model)
    if model.nkey:
        mujoco.mj_resetDataKeyframe(model, data, 0)
    lo, hi = model.actuator_ctrlrange.T
    for _ in range(round(seconds / model.opt.timestep)):
        if model.nu:
            data.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(model, data)
    return data


@pytest.mark.parametrize("folder", FOLDERS)
def test_scene_steps_without_warnings(folder):
    model = mujoco.MjModel.from_xml_path(str(MODELS_DIR / folder / "scene.xml"))
    data = _step_with_noise(model, 5.0, seed=0)
    assert np.all(data.warning.number == 0), dict(enumerate(data.warning.number))
    assert np.all(np.isfinite(data.qpos))


def test_full_testbed_steps_without_warnings():
    placements = [
        Placement("box", 0.0, 0.0),
        Placement("pioneer3dx", -0.3, -0.62, math.pi / 2),
        Placement("pioneer3dx", 0.3, -0.62, math.pi / 2),
        Placement("pioneer3at", -1.0, 1.2, -math.pi / 2),
        Placement("bin", 1.5, 1.5),
        Placement("crate", -1.5, -1.5),
    ]
    model = compose(placements).compile()
    data = _step_with_noise(model, 5.0, seed=1)
    assert np.all(data.warning.number == 0), dict(enumerate(data.warning.number))


@pytest.mark.parametrize("folder", FOLDERS)
def test_folder_has_readme_scene_and_picture(folder):
    for name in ("README.md", "scene.xml", f"{folder}.png"):
        assert (MODELS_DIR / folder / name).is_file(), f"models/{folder}/{name} is missing"


def test_model_path_resolves_every_name():
    for name in models.MODEL_NAMES:
        assert model_path(name).is_file()
        assert scene_path(name).is_file()
    assert model_path("bin") == MODELS_DIR / "obstacles" / "bin.xml"


def test_model_path_rejects_unknown_names():
    with pytest.raises(UnknownModelError) as err:
        model_path("pioneer2")
    assert str(err.value) == (
        "unknown model 'pioneer2'; expected one of: pioneer3dx, pioneer3at, box, bin, crate, arena"
    )


def test_exported_names_resolve():
    for name in models.__all__:
        assert hasattr(models, name), name


def _xml_files():
    return sorted(MODELS_DIR.glob("*/*.xml"))


@pytest.mark.parametrize("path", _xml_files(), ids=lambda p: f"{p.parent.name}/{p.name}")
def test_mjcf_layout(path):
    text = path.read_text()
    root = ET.fromstring(text)
    sections = [child.tag for child in root if child.tag in SECTION_ORDER]
    assert sections == sorted(sections, key=SECTION_ORDER.index), f"section order {sections}"
    for line in text.splitlines():
        indent = len(line) - len(line.lstrip(" "))
        assert indent % 2 == 0 and "\t" not in line, f"bad indent: {line!r}"
    if path.name == "scene.xml":
        return
    defaults = {d.get("class"): d for d in root.iter("default") if d.get("class")}
    visual = [c for c in defaults if c.endswith("_visual")]
    collision = [c for c in defaults if c.endswith("_collision")]
    assert visual and collision, "needs visual and collision default classes"
    for c in visual:
        geom = defaults[c].find("geom")
        assert (geom.get("contype"), geom.get("conaffinity"), geom.get("group")) == ("0", "0", "2")
    for c in collision:
        assert defaults[c].find("geom").get("group") == "3"
    bodies = root.find("worldbody").findall("body")
    for body in bodies:
        assert body.get("childclass"), f"root body {body.get('name')} has no childclass"


@pytest.mark.parametrize("name", ["pioneer3dx", "pioneer3at", "box", "arena"])
def test_home_keyframe(name):
    model = mujoco.MjModel.from_xml_path(str(model_path(name)))
    assert model.key("home").id == 0


def test_obstacle_scene_has_home_keyframe():
    model = mujoco.MjModel.from_xml_path(str(scene_path("bin")))
    assert model.key("home").id >= 0


def _names(model, objtype, count):
    return {mujoco.mj_id2name(model, objtype, i) for i in range(count)}


ROBOT_NAMES = {
    "pioneer3dx": {
        "joints": {"root", "left_wheel", "right_wheel", "caster_swivel", "caster_wheel"},
        "actuators": {"left_wheel", "right_wheel"},
        "drive": ("left_wheel", "right_wheel"),
        "sonar": 8,
    },
    "pioneer3at": {
        "joints": {"root", "front_left_wheel", "rear_left_wheel", "front_right_wheel", "rear_right_wheel"},
        "actuators": {"front_left_wheel", "rear_left_wheel", "front_right_wheel", "rear_right_wheel"},
        "drive": ("front_left_wheel", "rear_left_wheel", "front_right_wheel", "rear_right_wheel"),
        "sonar": 16,
    },
}


@pytest.mark.parametrize("robot", sorted(ROBOT_NAMES))
def test_robot_names_contract(robot):
    spec = ROBOT_NAMES[robot]
    model = mujoco.MjModel.from_xml_path(str(model_path(robot)))
    root = ET.parse(model_path(robot)).getroot()
    assert root.get("model") == robot
    assert model.body("base").parentid == 0
    assert model.jnt_type[model.joint("root").id] == mujoco.mjtJoint.mjJNT_FREE
    assert _names(model, mujoco.mjtObj.mjOBJ_JOINT, model.njnt) == spec["joints"]
    assert _names(model, mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu) == spec["actuators"]
    for joint in spec["drive"]:
        assert model.jnt_type[model.joint(joint).id] == mujoco.mjtJoint.mjJNT_HINGE
        assert model.actuator(joint).trnid[0] == model.joint(joint).id
        assert model.sensor(f"{joint}_pos").type == mujoco.mjtSensor.mjSENS_JOINTPOS
        model.geom(f"{joint}_geom")
    if robot == "pioneer3dx":
        model.geom("caster_wheel_geom")
    model.geom("bumper")
    model.geom("chassis")
    assert model.sensor("gyro").type == mujoco.mjtSensor.mjSENS_GYRO
    assert model.sensor("accelerometer").type == mujoco.mjtSensor.mjSENS_ACCELEROMETER
    assert model.sensor("compass").type == mujoco.mjtSensor.mjSENS_FRAMEXAXIS
    for sensor in ("gyro", "accelerometer", "compass"):
        assert model.sensor(sensor).objid[0] == model.site("imu").id
    model.site("laser")
    sonars = sorted(n for n in _names(model, mujoco.mjtObj.mjOBJ_SITE, model.nsite) if n.startswith("sonar_"))
    assert sonars == sorted(f"sonar_{i}" for i in range(spec["sonar"]))
    model.camera("onboard")


@pytest.mark.parametrize("robot", sorted(ROBOT_NAMES))
def test_robot_frame_and_rest_pose(robot):
    """Root frame at floor height at the turning centre: the robot rests at z = 0 in its home pose."""
    model = mujoco.MjModel.from_xml_path(str(scene_path(robot)))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    assert data.qpos[2] == 0.0
    mujoco.mj_step(model, data, nstep=500)
    # Only the soft-contact penetration: the wheels sink into the tyre layer, less than its depth.
    assert abs(data.qpos[2]) < S.TYRE_SOLIMP[2], data.qpos[2]
    assert np.linalg.norm(data.qpos[:2]) < 1e-3
    wheels = ROBOT_NAMES[robot]["drive"]
    ys = [model.body(w).pos[1] for w in wheels]
    xs = [model.body(w).pos[0] for w in wheels]
    assert np.isclose(np.mean(ys), 0.0) and np.isclose(np.mean(xs), 0.0)


@pytest.mark.parametrize("robot", sorted(ROBOT_NAMES))
def test_onboard_camera_looks_forward_and_down(robot):
    model = mujoco.MjModel.from_xml_path(str(model_path(robot)))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    view = -data.cam_xmat[model.camera("onboard").id].reshape(3, 3)[:, 2]  # a camera looks along its -z
    assert view[0] > 0.95 and -0.3 < view[2] < -0.05, view
    up = data.cam_xmat[model.camera("onboard").id].reshape(3, 3)[:, 1]
    assert up[2] > 0.9


@pytest.mark.parametrize("robot", sorted(ROBOT_NAMES))
def test_sonar_sites_point_along_their_beams(robot):
    from models.specs import PIONEER3AT, PIONEER3DX

    ring = {"pioneer3dx": PIONEER3DX, "pioneer3at": PIONEER3AT}[robot].sonar
    model = mujoco.MjModel.from_xml_path(str(model_path(robot)))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for i, (x, y, heading) in enumerate(ring):
        site = model.site(f"sonar_{i}").id
        beam = data.site_xmat[site].reshape(3, 3)[:, 0]
        expected = [math.cos(math.radians(heading)), math.sin(math.radians(heading)), 0.0]
        np.testing.assert_allclose(beam, expected, atol=1e-8)
        np.testing.assert_allclose(data.site_xpos[site][:2], [x, y], atol=1e-9)


def test_box_names_contract():
    model = mujoco.MjModel.from_xml_path(str(model_path("box")))
    assert ET.parse(model_path("box")).getroot().get("model") == "box"
    assert model.jnt_type[model.joint("root").id] == mujoco.mjtJoint.mjJNT_FREE
    assert model.geom("box_geom").bodyid[0] == model.body("box").id
    assert model.body("box").pos[2] == pytest.approx(0.25)
    blobs = [n for n in _names(model, mujoco.mjtObj.mjOBJ_GEOM, model.ngeom) if n.startswith("blob_")]
    assert all(re.fullmatch(r"blob_(px|nx|py|ny)_\d", n) for n in blobs)
    assert {n.split("_")[1] for n in blobs} == {"px", "nx", "py", "ny"}


@pytest.mark.parametrize("name", ["bin", "crate"])
def test_obstacle_names_contract(name):
    model = mujoco.MjModel.from_xml_path(str(model_path(name)))
    assert model.njnt == 0
    assert model.geom(f"{name}_geom").bodyid[0] == model.body(name).id
    assert model.body(name).pos.tolist() == [0.0, 0.0, 0.0]
    geom = model.geom(f"{name}_geom")
    half_height = geom.size[1] if geom.type[0] == mujoco.mjtGeom.mjGEOM_CYLINDER else geom.size[2]
    low = geom.pos[2] - half_height
    assert low == pytest.approx(0.0)  # origin on the floor centre


def test_arena_names_contract():
    model = mujoco.MjModel.from_xml_path(str(model_path("arena")))
    for geom in ("floor", "wall_px", "wall_nx", "wall_py", "wall_ny"):
        model.geom(geom)
    assert model.body("goal").mocapid[0] == 0
    assert model.geom("goal_marker").contype == 0 and model.geom("goal_marker").conaffinity == 0
    model.camera("overhead")
    model.camera("tracking")
