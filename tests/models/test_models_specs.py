"""The committed MJCF and README tables agree with models.specs, the single source of truth."""

from __future__ import annotations

import colorsys
import re

import mujoco
import numpy as np
import pytest

from models import MODELS_DIR, generate, model_path
from models import specs as S

ROBOTS = {"pioneer3dx": S.PIONEER3DX, "pioneer3at": S.PIONEER3AT}


def test_generated_files_are_up_to_date(capsys):
    assert generate.main(["--check"]) == 0, capsys.readouterr().out


def _collision_aabb(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    """World-frame bounds of all collision geoms (group 3), from their bounding boxes."""
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for g in range(model.ngeom):
        if model.geom_group[g] != 3:
            continue
        center = data.geom_xpos[g] + data.geom_xmat[g].reshape(3, 3) @ model.geom_aabb[g][:3]
        half = np.abs(data.geom_xmat[g].reshape(3, 3)) @ model.geom_aabb[g][3:]
        lo, hi = np.minimum(lo, center - half), np.maximum(hi, center + half)
    return lo, hi


@pytest.mark.parametrize("robot", sorted(ROBOTS))
def test_robot_mass_and_size_match_specs(robot):
    spec = ROBOTS[robot]
    model = mujoco.MjModel.from_xml_path(str(model_path(robot)))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    total = model.body_subtreemass[model.body("base").id]
    lo, hi = _collision_aabb(model, data)
    size = hi - lo
    print(f"\n{robot}: mass {total:.3f} kg, collision size {size.round(4)} m, z from {lo[2]:.4f}")
    assert total == pytest.approx(spec.mass, abs=1e-9)
    assert size[0] == pytest.approx(spec.length, abs=1e-6)
    assert size[1] == pytest.approx(spec.width, abs=1e-6)
    assert hi[2] == pytest.approx(spec.height, abs=1e-6)
    assert lo[2] == pytest.approx(0.0, abs=1e-9)  # wheels touch z = 0: the frame is at floor height


@pytest.mark.parametrize("robot", sorted(ROBOTS))
def test_robot_wheels_and_actuators_match_specs(robot):
    spec = ROBOTS[robot]
    model = mujoco.MjModel.from_xml_path(str(model_path(robot)))
    for a in range(model.nu):
        joint = model.actuator(a).name
        geom = model.geom(f"{joint}_geom")
        assert geom.size[0] == pytest.approx(spec.wheel_radius)
        assert abs(model.body(joint).pos[1]) == pytest.approx(spec.wheel_y)
        assert model.actuator_ctrlrange[a].tolist() == pytest.approx([-spec.wheel_speed_max, spec.wheel_speed_max])
        assert model.actuator_forcerange[a].tolist() == pytest.approx(
            [-spec.wheel_torque_max, spec.wheel_torque_max], rel=1e-5
        )
        assert model.actuator_gainprm[a, 0] == spec.wheel_kv
        assert geom.priority[0] == 1  # the wheel owns the wheel-floor friction
        assert geom.friction[0] == spec.wheel_friction[0]
        assert geom.solimp.tolist() == pytest.approx(list(spec.wheel_solimp))  # the soft tyre layer
    if robot == "pioneer3at":
        assert abs(model.body("front_left_wheel").pos[0]) == pytest.approx(spec.wheel_x)


def test_box_mass_size_and_friction_match_specs():
    model = mujoco.MjModel.from_xml_path(str(model_path("box")))
    geom = model.geom("box_geom")
    assert model.body_mass[model.body("box").id] == pytest.approx(S.BOX.mass)
    assert (2 * geom.size).tolist() == pytest.approx(list(S.BOX.size))
    assert geom.priority[0] == 1 and geom.friction[0] == S.BOX.friction[0]


def test_obstacle_and_arena_sizes_match_specs():
    bin_model = mujoco.MjModel.from_xml_path(str(model_path("bin")))
    assert bin_model.geom("bin_geom").size[:2].tolist() == pytest.approx(
        [S.OBSTACLES.bin_radius, S.OBSTACLES.bin_height / 2]
    )
    crate = mujoco.MjModel.from_xml_path(str(model_path("crate")))
    assert (2 * crate.geom("crate_geom").size).tolist() == pytest.approx(list(S.OBSTACLES.crate_size))
    arena = mujoco.MjModel.from_xml_path(str(model_path("arena")))
    assert (2 * arena.geom("floor").size[:2]).tolist() == pytest.approx([S.ARENA.size, S.ARENA.size])
    inner = arena.geom("wall_px").pos[0] - arena.geom("wall_px").size[0]
    assert 2 * inner == pytest.approx(S.ARENA.size)
    assert arena.geom("floor").friction[0] == S.PHYSICS.floor_friction


@pytest.mark.parametrize("name", ["pioneer3dx", "pioneer3at", "box", "arena"])
def test_options_match_specs(name):
    model = mujoco.MjModel.from_xml_path(str(model_path(name)))
    ph = S.PHYSICS
    assert model.opt.timestep == ph.timestep
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC and ph.cone == "elliptic"
    assert model.opt.solver == mujoco.mjtSolver.mjSOL_NEWTON
    assert model.opt.iterations == ph.iterations and model.opt.ls_iterations == ph.ls_iterations


def test_blob_table_matches_box_geoms():
    model = mujoco.MjModel.from_xml_path(str(model_path("box")))
    normals = {"px": (1, 0, 0), "nx": (-1, 0, 0), "py": (0, 1, 0), "ny": (0, -1, 0)}
    blob_geoms = [model.geom(g).name for g in range(model.ngeom) if model.geom(g).name.startswith("blob_")]
    assert sorted(blob_geoms) == sorted(f"blob_{b.face}_{b.index}" for b in S.BOX_BLOBS)
    for blob in S.BOX_BLOBS:
        geom = model.geom(f"blob_{blob.face}_{blob.index}")
        assert geom.contype[0] == 0 and geom.conaffinity[0] == 0 and geom.group[0] == 2
        assert model.mat_rgba[geom.matid[0]].tolist() == pytest.approx(list(blob.rgba))
        assert geom.size[0] == pytest.approx(blob.radius)
        n = np.array(normals[blob.face])
        # On the face plane, within the face, and outside the box by less than 3 mm.
        offset = float(np.dot(geom.pos - np.array(blob.center), n))
        assert 0 < offset < 0.003
        half = np.array(S.BOX.size) / 2
        assert np.dot(np.abs(blob.center), np.abs(n)) == pytest.approx(np.dot(half, np.abs(n)))
        in_plane = np.abs(np.array(blob.center)) + blob.radius * (1 - np.abs(n))
        assert np.all(in_plane[:2] * (1 - np.abs(n[:2])) <= half[:2]) and in_plane[2] <= half[2]


def test_blob_patterns_are_distinct_per_face():
    def signature(face):
        blobs = [b for b in S.BOX_BLOBS if b.face == face]
        return tuple(sorted((b.color, round(b.radius, 3)) for b in blobs))

    signatures = [signature(face) for face in ("px", "nx", "py", "ny")]
    print("\nface signatures:", signatures)
    assert len(set(signatures)) == 4


def _saturation(rgba) -> float:
    return colorsys.rgb_to_hsv(*rgba[:3])[1]


def test_blob_colours_saturated_and_everything_else_not():
    for blob in S.BOX_BLOBS:
        assert _saturation(blob.rgba) >= 0.85 and max(blob.rgba[:3]) >= 0.8, blob
    neutral = [
        S.BOX.rgba,
        S.OBSTACLES.bin_rgba,
        S.OBSTACLES.crate_rgba,
        S.ARENA.floor_rgba,
        S.ARENA.wall_rgba,
    ]
    neutral += [getattr(S.ROBOT_COLORS, f) for f in ("body", "plate", "tyre", "hub", "laser", "camera")]
    for rgba in neutral:
        assert _saturation(rgba) <= 0.5, rgba


def _readme_table(text: str, key: str) -> list[list[str]]:
    match = re.search(rf"<!-- BEGIN GENERATED TABLE: {key} -->\n(.*?)\n<!-- END GENERATED TABLE -->", text, re.S)
    assert match, f"table {key} missing"
    lines = match.group(1).splitlines()[2:]
    return [[cell.strip() for cell in line.strip("|").split("|")] for line in lines]


READMES = {
    "pioneer3dx": ["physics", "pioneer3dx", "pioneer3dx_derived", "robot_colors", "push"],
    "pioneer3at": ["physics", "pioneer3at", "pioneer3at_derived", "robot_colors", "push"],
    "box": ["box", "box_derived", "box_blobs", "push"],
    "obstacles": ["obstacles"],
    "arena": ["physics", "arena"],
}
SPECS = {
    "physics": S.PHYSICS,
    "pioneer3dx": S.PIONEER3DX,
    "pioneer3at": S.PIONEER3AT,
    "robot_colors": S.ROBOT_COLORS,
    "box": S.BOX,
    "push": S.PUSH,
    "obstacles": S.OBSTACLES,
    "arena": S.ARENA,
}


@pytest.mark.parametrize("folder", sorted(READMES))
def test_readme_tables_parse_back_to_specs(folder):
    text = (MODELS_DIR / folder / "README.md").read_text()
    for key in READMES[folder]:
        table = _readme_table(text, key)
        if key in SPECS:
            spec = SPECS[key]
            expected = {r.name: r for r in S.rows(spec)}
            assert [row[0].strip("`") for row in table] == list(expected)
            for row in table:
                name = row[0].strip("`")
                assert row[1] == expected[name].value
                assert row[4] == expected[name].source.replace("|", "/")
                assert row[4], f"{name} has no source"
        elif key.endswith("_derived"):
            spec = SPECS[key.removesuffix("_derived")]
            for row in table:
                assert float(row[1]) == pytest.approx(getattr(spec, row[0].strip("`")), rel=1e-5)
        else:  # box_blobs
            assert len(table) == len(S.BOX_BLOBS)
            for row, blob in zip(table, S.BOX_BLOBS):
                assert row[0] == blob.face and row[3] == blob.color and float(row[6]) == blob.radius
