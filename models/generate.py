"""Writes the MJCF files and the README derivation tables from `models.specs`.

Usage: `python -m models.generate` rewrites the files; `python -m models.generate --check` exits with status 1
and lists the stale files when a committed file differs from what the specs give.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from models import MODELS_DIR
from models import meshes as M
from models import specs as S

INDENT = "  "


def f(*values: float) -> str:
    """Formats numbers for MJCF attributes: up to 6 significant digits, no trailing zeros."""
    out = []
    for v in values:
        s = f"{v:.6g}"
        out.append("0" if s == "-0" else s)
    return " ".join(out)


def rgba(c: Iterable[float]) -> str:
    return f(*c)


def box_inertia(mass: float, size: tuple[float, float, float]) -> str:
    """Diagonal inertia of a solid box of full side lengths `size`."""
    a, b, c = size
    return f(mass * (b * b + c * c) / 12, mass * (a * a + c * c) / 12, mass * (a * a + b * b) / 12)


def wheel_inertia(mass: float, radius: float, width: float) -> str:
    """Diagonal inertia of a solid disc with its axis along y."""
    axial = mass * radius**2 / 2
    radial = mass * (3 * radius**2 + width**2) / 12
    return f(radial, axial, radial)


def chassis_inertial(robot: str, mass: float) -> str:
    """The chassis `<inertial>` attributes: trimesh's mass properties of the body mesh (`models.meshes`)."""
    inertial = M.body_inertial(robot, mass)
    tensor = np.round(inertial.inertia, 9) + 0.0  # + 0.0 turns -0.0 into 0.0
    pos = f(*np.round(inertial.pos, 9))
    if np.count_nonzero(tensor - np.diag(np.diag(tensor))):
        full = f(tensor[0, 0], tensor[1, 1], tensor[2, 2], tensor[0, 1], tensor[0, 2], tensor[1, 2])
        return f'pos="{pos}" mass="{f(mass)}" fullinertia="{full}"'
    return f'pos="{pos}" mass="{f(mass)}" diaginertia="{f(*np.diag(tensor))}"'


def header(model: str) -> list[str]:
    ph = S.PHYSICS
    return [
        f'<mujoco model="{model}">',
        '  <compiler angle="radian" autolimits="true"/>',
        "",
        f'  <option timestep="{f(ph.timestep)}" integrator="{ph.integrator}" cone="{ph.cone}" '
        f'solver="{ph.solver}" iterations="{ph.iterations}" ls_iterations="{ph.ls_iterations}"/>',
        "",
    ]


def robot_sonar_sites(ring: tuple, z: float, cls: str) -> list[str]:
    """Sonar sites whose x axis points along the beam (heading about z, degrees in the spec)."""
    return [
        f'      <site name="sonar_{i}" class="{cls}" pos="{f(x, y, z)}" euler="0 0 {math.radians(h):.9g}"/>'
        for i, (x, y, h) in enumerate(ring)
    ]


def camera_xyaxes(tilt_deg: float) -> str:
    """Camera axes looking along body +x, tilted down by `tilt_deg` (a MuJoCo camera looks along its -z)."""
    t = math.radians(tilt_deg)
    return f(0, -1, 0, math.sin(t), 0, math.cos(t))


def robot_defaults(
    prefix: str, wheel_friction: tuple, wheel_solimp: tuple, bumper_friction: tuple, extra: list[str]
) -> list[str]:
    return [
        "  <default>",
        f'    <default class="{prefix}">',
        '      <site group="4" rgba="0.9 0.9 0.1 1"/>',
        f'      <default class="{prefix}_visual">',
        '        <geom contype="0" conaffinity="0" group="2"/>',
        "      </default>",
        f'      <default class="{prefix}_collision">',
        '        <geom group="3"/>',
        f'        <default class="{prefix}_wheel">',
        "          <!-- priority 1: this friction and solimp, not the floor's, are used at wheel-floor contacts. -->",
        "          <!-- solimp: a soft 3 mm tyre layer, so that friction follows the slip (README, Skid steer). -->",
        f'          <geom type="ellipsoid" priority="1" condim="3" friction="{f(*wheel_friction)}" '
        f'solimp="{f(*wheel_solimp)}"/>',
        "        </default>",
        f'        <default class="{prefix}_bumper">',
        "          <!-- priority 2: this friction is used at every bumper contact (pushing the box). -->",
        f'          <geom priority="2" condim="3" friction="{f(*bumper_friction)}"/>',
        "        </default>",
        *extra,
        "      </default>",
        f'      <default class="{prefix}_sonar">',
        '        <site type="box" size="0.006 0.02 0.02"/>',
        "      </default>",
        "    </default>",
        "  </default>",
        "",
    ]


def wheel_body(
    prefix: str, name: str, pos: tuple, radius: float, width: float, mass: float, damping: float, ind: str
) -> list[str]:
    return [
        f'{ind}<body name="{name}" pos="{f(*pos)}">',
        f'{ind}  <joint name="{name}" axis="0 1 0" damping="{f(damping)}"/>',
        f'{ind}  <inertial pos="0 0 0" mass="{f(mass)}" diaginertia="{wheel_inertia(mass, radius, width)}"/>',
        f'{ind}  <geom name="{name}_geom" class="{prefix}_wheel" size="{f(radius, width / 2, radius)}"/>',
        f'{ind}  <geom class="{prefix}_visual" type="cylinder" size="{f(radius, width / 2)}" zaxis="0 1 0" '
        f'material="{prefix}_tyre"/>',
        f'{ind}  <geom class="{prefix}_visual" type="cylinder" size="{f(0.55 * radius, width / 2 + 0.002)}" '
        f'zaxis="0 1 0" material="{prefix}_hub"/>',
        f"{ind}</body>",
    ]


def robot_materials(prefix: str, meshes: list[str]) -> list[str]:
    c = S.ROBOT_COLORS
    materials = {
        "body": c.body,
        "black": c.plate,
        "tyre": c.tyre,
        "hub": c.hub,
        "laser": c.laser,
        "camera": c.camera,
    }
    lines = ["  <asset>"]
    lines += [f'    <material name="{prefix}_{k}" rgba="{rgba(v)}"/>' for k, v in materials.items()]
    lines += [f'    <mesh name="{m}" file="{M.asset_file(m)}"/>' for m in meshes]
    return lines + ["  </asset>", ""]


def sensors(wheels: list[str]) -> list[str]:
    lines = ["  <sensor>"]
    lines += [f'    <jointpos name="{w}_pos" joint="{w}"/>' for w in wheels]
    lines += [f'    <jointvel name="{w}_vel" joint="{w}"/>' for w in wheels]
    lines += [
        '    <gyro name="gyro" site="imu"/>',
        '    <accelerometer name="accelerometer" site="imu"/>',
        '    <framexaxis name="compass" objtype="site" objname="imu"/>',
        "  </sensor>",
        "",
    ]
    return lines


def actuators(wheels: list[str], ctrl_max: float, torque_max: float, kv: float, why: str) -> list[str]:
    lines = [
        "  <actuator>",
        f"    <!-- ctrlrange: top speed / wheel radius. forcerange: {why} (README, models/specs.py). -->",
    ]
    lines += [
        f'    <velocity name="{w}" joint="{w}" kv="{f(kv)}" ctrlrange="{f(-ctrl_max, ctrl_max)}" '
        f'forcerange="{f(-torque_max, torque_max)}"/>'
        for w in wheels
    ]
    lines += ["  </actuator>", ""]
    return lines


def sensor_mounts(pre: str, s, top: float, laser_housing_dx: float = 0.0) -> list[str]:
    """The sensors both Pioneers carry on their top plate: laser housing and origin, camera, IMU, sonar."""
    cam_x, cam_y, cam_z = s.camera_pos
    return [
        # SICK LMS-200 housing (156 x 155 mm footprint) under the laser origin.
        f'      <geom class="{pre}_visual" type="box" size="0.078 0.0775 '
        f'{f((s.laser_pos[2] - top) / 2 + 0.02)}" '
        f'pos="{f(s.laser_pos[0] + laser_housing_dx, s.laser_pos[1], (s.laser_pos[2] + top) / 2 + 0.01)}" '
        f'material="{pre}_laser"/>',
        f'      <geom class="{pre}_visual" type="box" size="0.03 0.045 0.03" '
        f'pos="{f(cam_x - 0.02, cam_y, cam_z)}" '
        f'material="{pre}_camera"/>',
        f'      <site name="imu" pos="{f(*s.imu_pos)}" size="0.01"/>',
        f'      <site name="laser" pos="{f(*s.laser_pos)}" size="0.01"/>',
        "      <!-- fovy: the VC-C4's 47.5 deg horizontal field of view at its widest zoom, at 4:3. -->",
        f'      <camera name="onboard" pos="{f(cam_x + 0.011, cam_y, cam_z)}" '
        f'xyaxes="{camera_xyaxes(s.camera_tilt)}" '
        f'fovy="{f(s.camera_fovy)}"/>',
        *robot_sonar_sites(s.sonar, s.sonar_z, f"{pre}_sonar"),
    ]


def pioneer3dx_xml() -> str:
    s = S.PIONEER3DX
    pre = "p3dx"
    r = s.wheel_radius
    front = s.body_offset_x + s.length / 2
    rear = s.body_offset_x - s.length / 2
    top = s.height
    deck_z = top - s.top_plate_thickness / 2
    ch_len = s.length - 2 * s.bumper_thickness
    ch_w = s.chassis_width
    ch_bottom, ch_top = s.clearance, top - s.top_plate_thickness
    ch_size = (ch_len / 2, ch_w / 2, (ch_top - ch_bottom) / 2)
    ch_z = (ch_top + ch_bottom) / 2
    swivel_z = s.caster_swivel_z
    caster_extra = [
        f'        <default class="{pre}_caster">',
        f'          <geom type="sphere" priority="1" condim="3" friction="{f(*s.caster_friction)}"/>',
        "        </default>",
    ]
    lines = header("pioneer3dx")
    lines += robot_materials(pre, ["p3dx_body", "p3dx_deck", "p3dx_front_bumper", "p3dx_rear_bumper"])
    lines += robot_defaults(pre, s.wheel_friction, s.wheel_solimp, s.bumper_friction, caster_extra)
    lines += [
        "  <worldbody>",
        f'    <body name="base" childclass="{pre}">',
        '      <freejoint name="root"/>',
        "      <!-- inertia: the body mesh as a uniform solid (trimesh mass properties, models/meshes.py). -->",
        f'      <inertial {chassis_inertial("pioneer3dx", s.chassis_mass)}/>',
        f'      <geom name="chassis" class="{pre}_collision" type="box" size="{f(*ch_size)}" '
        f'pos="{f(s.body_offset_x, 0, ch_z)}"/>',
        f'      <geom name="top_plate" class="{pre}_collision" type="box" '
        f'size="{f(ch_len / 2, s.width / 2, s.top_plate_thickness / 2)}" '
        f'pos="{f(s.body_offset_x, 0, deck_z)}"/>',
        f'      <geom name="bumper" class="{pre}_bumper" type="box" '
        f'size="{f(s.bumper_thickness / 2, s.bumper_width / 2, s.bumper_height / 2)}" '
        f'pos="{f(front - s.bumper_thickness / 2, 0, s.bumper_z)}"/>',
        f'      <geom name="rear_bumper" class="{pre}_bumper" type="box" '
        f'size="{f(s.bumper_thickness / 2, s.bumper_width / 2, s.bumper_height / 2)}" '
        f'pos="{f(rear + s.bumper_thickness / 2, 0, s.bumper_z)}"/>',
        f'      <geom class="{pre}_visual" type="mesh" mesh="p3dx_body" material="{pre}_body"/>',
        f'      <geom class="{pre}_visual" type="mesh" mesh="p3dx_deck" material="{pre}_black"/>',
        f'      <geom class="{pre}_visual" type="mesh" mesh="p3dx_front_bumper" material="{pre}_black"/>',
        f'      <geom class="{pre}_visual" type="mesh" mesh="p3dx_rear_bumper" material="{pre}_black"/>',
        *sensor_mounts(pre, s, top),
        *wheel_body(pre, "left_wheel", (0, s.wheel_y, r), r, s.wheel_width, s.wheel_mass, s.wheel_damping, "      "),
        *wheel_body(pre, "right_wheel", (0, -s.wheel_y, r), r, s.wheel_width, s.wheel_mass, s.wheel_damping, "      "),
        f'      <body name="caster_swivel" pos="{f(s.caster_x, 0, swivel_z)}">',
        f'        <joint name="caster_swivel" axis="0 0 1" damping="{f(s.caster_damping)}"/>',
        f'        <inertial pos="{f(-s.caster_trail / 2, 0, 0)}" mass="{f(s.caster_mass)}" '
        f'diaginertia="{box_inertia(s.caster_mass, (0.05, 0.04, 0.05))}"/>',
        f'        <geom class="{pre}_visual" type="box" size="0.025 0.02 0.025" '
        f'pos="{f(-s.caster_trail / 2, 0, 0)}" '
        f'material="{pre}_hub"/>',
        f'        <body name="caster_wheel" pos="{f(-s.caster_trail, 0, s.caster_radius - swivel_z)}">',
        f'          <joint name="caster_wheel" axis="0 1 0" damping="{f(s.caster_damping)}"/>',
        f'          <inertial pos="0 0 0" mass="{f(s.caster_mass)}" '
        f'diaginertia="{wheel_inertia(s.caster_mass, s.caster_radius, s.caster_width)}"/>',
        f'          <geom name="caster_wheel_geom" class="{pre}_caster" size="{f(s.caster_radius)}"/>',
        f'          <geom class="{pre}_visual" type="cylinder" '
        f'size="{f(s.caster_radius, s.caster_width / 2)}" '
        f'zaxis="0 1 0" material="{pre}_tyre"/>',
        "        </body>",
        "      </body>",
        "    </body>",
        "  </worldbody>",
        "",
    ]
    lines += actuators(
        ["left_wheel", "right_wheel"],
        s.wheel_speed_max,
        s.wheel_torque_max,
        s.wheel_kv,
        "climbs the rated 25% grade with a 1.5 margin",
    )
    lines += sensors(["left_wheel", "right_wheel"])
    lines += [
        "  <keyframe>",
        '    <key name="home" qpos="0 0 0 1 0 0 0 0 0 0 0" ctrl="0 0"/>',
        "  </keyframe>",
        "</mujoco>",
    ]
    return "\n".join(lines) + "\n"


AT_WHEELS = ["front_left_wheel", "rear_left_wheel", "front_right_wheel", "rear_right_wheel"]


def pioneer3at_xml() -> str:
    s = S.PIONEER3AT
    pre = "p3at"
    r = s.wheel_radius
    top = s.height
    deck_z = top - s.top_plate_thickness / 2
    ch_len = s.length - 2 * s.bumper_thickness
    ch_bottom, ch_top = s.clearance, top - s.top_plate_thickness
    ch_size = (ch_len / 2, s.chassis_width / 2, (ch_top - ch_bottom) / 2)
    ch_z = (ch_top + ch_bottom) / 2
    plate = (ch_len / 2, s.chassis_width / 2 + 0.01, s.top_plate_thickness / 2)
    bumper = (s.bumper_thickness / 2, s.bumper_width / 2, s.bumper_height / 2)
    bx = s.length / 2 - s.bumper_thickness / 2
    wheel_pos = {
        "front_left_wheel": (s.wheel_x, s.wheel_y, r),
        "rear_left_wheel": (-s.wheel_x, s.wheel_y, r),
        "front_right_wheel": (s.wheel_x, -s.wheel_y, r),
        "rear_right_wheel": (-s.wheel_x, -s.wheel_y, r),
    }
    lines = header("pioneer3at")
    lines += robot_materials(pre, ["p3at_body"])
    lines += robot_defaults(pre, s.wheel_friction, s.wheel_solimp, s.bumper_friction, [])
    lines += [
        "  <worldbody>",
        f'    <body name="base" childclass="{pre}">',
        '      <freejoint name="root"/>',
        "      <!-- inertia: the body mesh as a uniform solid (trimesh mass properties, models/meshes.py). -->",
        f'      <inertial {chassis_inertial("pioneer3at", s.chassis_mass)}/>',
        f'      <geom name="chassis" class="{pre}_collision" type="box" size="{f(*ch_size)}" pos="{f(0, 0, ch_z)}"/>',
        f'      <geom name="top_plate" class="{pre}_collision" type="box" size="{f(*plate)}" pos="{f(0, 0, deck_z)}"/>',
        f'      <geom name="bumper" class="{pre}_bumper" type="box" size="{f(*bumper)}" '
        f'pos="{f(bx, 0, s.bumper_z)}"/>',
        f'      <geom name="rear_bumper" class="{pre}_bumper" type="box" size="{f(*bumper)}" '
        f'pos="{f(-bx, 0, s.bumper_z)}"/>',
        f'      <geom class="{pre}_visual" type="mesh" mesh="p3at_body" material="{pre}_body"/>',
        f'      <geom class="{pre}_visual" type="box" size="{f(*plate)}" pos="{f(0, 0, deck_z)}" '
        f'material="{pre}_black"/>',
        f'      <geom class="{pre}_visual" type="box" size="{f(*bumper)}" pos="{f(bx, 0, s.bumper_z)}" '
        f'material="{pre}_black"/>',
        f'      <geom class="{pre}_visual" type="box" size="{f(*bumper)}" pos="{f(-bx, 0, s.bumper_z)}" '
        f'material="{pre}_black"/>',
        *sensor_mounts(pre, s, top, laser_housing_dx=-0.04),
    ]
    for w in AT_WHEELS:
        lines += wheel_body(pre, w, wheel_pos[w], r, s.wheel_width, s.wheel_mass, s.wheel_damping, "      ")
    lines += ["    </body>", "  </worldbody>", ""]
    lines += actuators(
        AT_WHEELS, s.wheel_speed_max, s.wheel_torque_max, s.wheel_kv, "out-torques the lateral scrub of a skid turn"
    )
    lines += sensors(AT_WHEELS)
    lines += [
        "  <keyframe>",
        '    <key name="home" qpos="0 0 0 1 0 0 0 0 0 0 0" ctrl="0 0 0 0"/>',
        "  </keyframe>",
        "</mujoco>",
    ]
    return "\n".join(lines) + "\n"


def box_xml() -> str:
    b = S.BOX
    hx, hy, hz = (v / 2 for v in b.size)
    colors = sorted({blob.color: blob.rgba for blob in S.BOX_BLOBS}.items())
    lines = header("box")
    lines += ["  <asset>", f'    <material name="box_cardboard" rgba="{rgba(b.rgba)}"/>']
    lines += [f'    <material name="box_blob_{name}" rgba="{rgba(c)}"/>' for name, c in colors]
    lines += ["  </asset>", ""]
    lines += [
        "  <default>",
        '    <default class="box">',
        '      <default class="box_visual">',
        '        <geom contype="0" conaffinity="0" group="2"/>',
        "      </default>",
        '      <default class="box_collision">',
        "        <!-- priority 1: this friction, not the floor's, is used at box-floor contacts. -->",
        f'        <geom group="3" priority="1" condim="3" friction="{f(*b.friction)}"/>',
        "      </default>",
        "    </default>",
        "  </default>",
        "",
        "  <worldbody>",
        f'    <body name="box" pos="0 0 {f(hz)}" childclass="box">',
        '      <freejoint name="root"/>',
        f'      <inertial pos="0 0 0" mass="{f(b.mass)}" diaginertia="{box_inertia(b.mass, b.size)}"/>',
        f'      <geom name="box_geom" class="box_collision" type="box" size="{f(hx, hy, hz)}"/>',
        f'      <geom name="box_visual" class="box_visual" type="box" size="{f(hx, hy, hz)}" '
        'material="box_cardboard"/>',
    ]
    normals = {"px": (1, 0, 0), "nx": (-1, 0, 0), "py": (0, 1, 0), "ny": (0, -1, 0)}
    for blob in S.BOX_BLOBS:
        n = normals[blob.face]
        # Disc centre half its thickness plus 1 mm outside the face, so it never z-fights with the box.
        off = b.blob_thickness / 2 + 0.001
        c = tuple(blob.center[i] + n[i] * off for i in range(3))
        lines.append(
            f'      <geom name="blob_{blob.face}_{blob.index}" class="box_visual" type="cylinder" '
            f'size="{f(blob.radius, b.blob_thickness / 2)}" pos="{f(*c)}" zaxis="{f(*n)}" '
            f'material="box_blob_{blob.color}"/>'
        )
    lines += [
        "    </body>",
        "  </worldbody>",
        "",
        "  <keyframe>",
        f'    <key name="home" qpos="0 0 {f(hz)} 1 0 0 0"/>',
        "  </keyframe>",
        "</mujoco>",
    ]
    return "\n".join(lines) + "\n"


def obstacle_xml(name: str) -> str:
    o = S.OBSTACLES
    if name == "bin":
        half_h = o.bin_height / 2
        shape = f'type="cylinder" size="{f(o.bin_radius, half_h)}" pos="0 0 {f(half_h)}"'
        color = o.bin_rgba
    else:
        sx, sy, sz = (v / 2 for v in o.crate_size)
        shape = f'type="box" size="{f(sx, sy, sz)}" pos="0 0 {f(sz)}"'
        color = o.crate_rgba
    lines = header(name)
    lines += [
        "  <asset>",
        f'    <material name="{name}_material" rgba="{rgba(color)}"/>',
        "  </asset>",
        "",
        "  <default>",
        f'    <default class="{name}">',
        f'      <default class="{name}_visual">',
        '        <geom contype="0" conaffinity="0" group="2"/>',
        "      </default>",
        f'      <default class="{name}_collision">',
        f'        <geom group="3" friction="{f(o.friction)} 0.005 0.0001"/>',
        "      </default>",
        "    </default>",
        "  </default>",
        "",
        "  <worldbody>",
        f'    <body name="{name}" childclass="{name}">',
        f'      <geom name="{name}_geom" class="{name}_collision" {shape}/>',
        f'      <geom name="{name}_visual" class="{name}_visual" {shape} material="{name}_material"/>',
        "    </body>",
        "  </worldbody>",
        "</mujoco>",
    ]
    return "\n".join(lines) + "\n"


def arena_xml() -> str:
    a = S.ARENA
    ph = S.PHYSICS
    h = a.size / 2
    t = a.wall_thickness
    wz = a.wall_height / 2
    walls = {
        "wall_px": ((h + t / 2, 0, wz), (t / 2, h + t, wz)),
        "wall_nx": ((-h - t / 2, 0, wz), (t / 2, h + t, wz)),
        "wall_py": ((0, h + t / 2, wz), (h + t, t / 2, wz)),
        "wall_ny": ((0, -h - t / 2, wz), (h + t, t / 2, wz)),
    }
    lines = header("arena")
    lines[-1:-1] = [
        "  <visual>",
        '    <headlight diffuse="0.4 0.4 0.4" ambient="0.3 0.3 0.3" specular="0 0 0"/>',
        '    <global offwidth="1280" offheight="960"/>',
        "  </visual>",
        "",
    ]
    lines += [
        "  <asset>",
        '    <texture name="arena_sky" type="skybox" builtin="gradient" rgb1="0.6 0.7 0.8" rgb2="0.2 '
        '0.25 0.3" '
        'width="512" height="512"/>',
        '    <texture name="arena_grid" type="2d" builtin="checker" mark="edge" rgb1="0.55 0.55 0.55" '
        'rgb2="0.5 0.5 0.5" markrgb="0.4 0.4 0.4" width="300" height="300"/>',
        '    <material name="arena_floor" texture="arena_grid" texuniform="true" '
        f'texrepeat="{f(a.size, a.size)}" '
        f'rgba="{rgba(a.floor_rgba)}" reflectance="0"/>',
        f'    <material name="arena_wall" rgba="{rgba(a.wall_rgba)}"/>',
        f'    <material name="arena_goal" rgba="{rgba(a.goal_rgba)}"/>',
        "  </asset>",
        "",
        "  <default>",
        '    <default class="arena">',
        '      <default class="arena_visual">',
        '        <geom contype="0" conaffinity="0" group="2"/>',
        "      </default>",
        '      <default class="arena_collision">',
        f'        <geom group="3" friction="{f(ph.floor_friction)} 0.005 0.0001"/>',
        "      </default>",
        "    </default>",
        "  </default>",
        "",
        "  <worldbody>",
        '    <light name="sun" pos="0 0 8" dir="0 0 -1" directional="true" diffuse="0.5 0.5 0.5" '
        'specular="0.1 0.1 0.1" castshadow="false"/>',
        '    <light name="key" pos="3 -3 6" dir="-0.4 0.4 -1" diffuse="0.3 0.3 0.3" specular="0 0 0"/>',
        f'    <geom name="floor" class="arena_collision" type="plane" size="{f(h, h, 0.05)}"/>',
        f'    <geom name="floor_visual" class="arena_visual" type="plane" size="{f(h, h, 0.05)}" '
        'material="arena_floor"/>',
    ]
    for name, (pos, size) in walls.items():
        lines.append(f'    <geom name="{name}" class="arena_collision" type="box" pos="{f(*pos)}" size="{f(*size)}"/>')
        lines.append(
            f'    <geom name="{name}_visual" class="arena_visual" type="box" pos="{f(*pos)}" '
            f'size="{f(*size)}" '
            'material="arena_wall"/>'
        )
    lines += [
        f'    <camera name="overhead" pos="0 0 {f(a.overhead_height)}" xyaxes="1 0 0 0 1 0" '
        f'fovy="{f(a.overhead_fovy)}"/>',
        # trackcom on the world body: follows the centre of mass of everything that moves (robots and box).
        '    <camera name="tracking" mode="trackcom" pos="0 -4.5 4.5" xyaxes="1 0 0 0 0.7071 0.7071" fovy="50"/>',
        '    <body name="goal" mocap="true" pos="2.5 2.5 0" childclass="arena">',
        f'      <geom name="goal_marker" class="arena_visual" type="cylinder" size="{f(a.goal_radius)} '
        '0.002" '
        'pos="0 0 0.002" material="arena_goal"/>',
        '      <site name="goal" size="0.03" rgba="0.9 0.9 0.9 1"/>',
        "    </body>",
        "  </worldbody>",
        "",
        "  <keyframe>",
        '    <key name="home" mpos="2.5 2.5 0" mquat="1 0 0 0"/>',
        "  </keyframe>",
        "</mujoco>",
    ]
    return "\n".join(lines) + "\n"


def scene_xml(
    model: str,
    includes: list[str],
    camera: str,
    extra_asset: list[str] | None = None,
    extra_body: list[str] | None = None,
    keyframe: bool = False,
) -> str:
    """A Menagerie-style scene: the model included, a floor, a light, a sky."""
    ph = S.PHYSICS
    lines = [f'<mujoco model="{model} scene">']
    lines += [f'  <include file="{inc}"/>' for inc in includes]
    lines += [
        "",
        header(model)[3],
        "",
        '  <statistic center="0 0 0.2" extent="1.5"/>',
        "",
        "  <visual>",
        '    <headlight diffuse="0.5 0.5 0.5" ambient="0.3 0.3 0.3" specular="0 0 0"/>',
        '    <global azimuth="150" elevation="-25" offwidth="800" offheight="600"/>',
        "  </visual>",
        "",
        "  <asset>",
        '    <texture type="skybox" builtin="gradient" rgb1="0.6 0.7 0.8" rgb2="0.2 0.25 0.3" width="512" '
        'height="512"/>',
        '    <texture name="groundplane" type="2d" builtin="checker" mark="edge" rgb1="0.55 0.55 0.55" '
        'rgb2="0.5 0.5 0.5" markrgb="0.4 0.4 0.4" width="300" height="300"/>',
        '    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5" reflectance="0"/>',
        *(extra_asset or []),
        "  </asset>",
        "",
        "  <worldbody>",
        '    <light pos="0 0 3" dir="0 0 -1" directional="true" diffuse="0.6 0.6 0.6" specular="0.1 0.1 '
        '0.1" castshadow="false"/>',
        f'    <geom name="floor" size="0 0 0.05" type="plane" material="groundplane" '
        f'friction="{f(ph.floor_friction)} 0.005 0.0001"/>',
        f"    {camera}",
        *(extra_body or []),
        "  </worldbody>",
    ]
    if keyframe:
        lines += ["", "  <keyframe>", '    <key name="home"/>', "  </keyframe>"]
    lines.append("</mujoco>")
    return "\n".join(lines) + "\n"


def arena_scene_xml() -> str:
    """The arena is a scene already; its scene.xml only adds the viewer defaults."""
    return (
        "\n".join(
            [
                '<mujoco model="arena scene">',
                '  <include file="arena.xml"/>',
                "",
                '  <statistic center="0 0 0" extent="6"/>',
                "",
                "  <visual>",
                '    <global azimuth="135" elevation="-45"/>',
                "  </visual>",
                "</mujoco>",
            ]
        )
        + "\n"
    )


def files() -> dict[Path, Callable[[], str]]:
    """Every generated MJCF file and its generator."""
    render_cam = '<camera name="render" pos="1.1 -1.0 0.7" xyaxes="0.67 0.74 0 -0.3 0.27 0.91" fovy="45"/>'
    box_cam = '<camera name="render" pos="2.2 -2.0 1.4" xyaxes="0.67 0.74 0 -0.3 0.27 0.91" fovy="45"/>'
    obst_cam = '<camera name="render" pos="2.0 -2.2 1.5" xyaxes="0.74 0.67 0 -0.3 0.33 0.89" fovy="45"/>'
    return {
        MODELS_DIR / "pioneer3dx" / "pioneer3dx.xml": pioneer3dx_xml,
        MODELS_DIR / "pioneer3dx" / "scene.xml": lambda: scene_xml("pioneer3dx", ["pioneer3dx.xml"], render_cam),
        MODELS_DIR / "pioneer3at" / "pioneer3at.xml": pioneer3at_xml,
        MODELS_DIR / "pioneer3at" / "scene.xml": lambda: scene_xml("pioneer3at", ["pioneer3at.xml"], render_cam),
        MODELS_DIR / "box" / "box.xml": box_xml,
        MODELS_DIR / "box" / "scene.xml": lambda: scene_xml("box", ["box.xml"], box_cam),
        MODELS_DIR / "obstacles" / "bin.xml": lambda: obstacle_xml("bin"),
        MODELS_DIR / "obstacles" / "crate.xml": lambda: obstacle_xml("crate"),
        MODELS_DIR / "obstacles" / "scene.xml": lambda: obstacles_scene_xml(obst_cam),
        MODELS_DIR / "arena" / "arena.xml": arena_xml,
        MODELS_DIR / "arena" / "scene.xml": arena_scene_xml,
        **{
            MODELS_DIR / folder / M.asset_file(name): (lambda build=build: M.obj_text(build()))
            for name, (folder, build) in M.MESHES.items()
        },
    }


def obstacles_scene_xml(camera: str) -> str:
    """Both obstacles side by side, attached at offsets (an <include> cannot be placed)."""
    return scene_xml(
        "obstacles",
        [],
        camera,
        extra_asset=['    <model name="bin" file="bin.xml"/>', '    <model name="crate" file="crate.xml"/>'],
        extra_body=[
            '    <frame pos="-0.5 0 0">',
            '      <attach model="bin" body="bin" prefix="bin/"/>',
            "    </frame>",
            '    <frame pos="0.5 0 0">',
            '      <attach model="crate" body="crate" prefix="crate/"/>',
            "    </frame>",
        ],
        keyframe=True,
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only report files that differ; write nothing")
    args = parser.parse_args(argv)
    stale = []
    for path, make in files().items():
        text = make()
        old = path.read_text() if path.exists() else None
        if old != text:
            stale.append(path)
            if not args.check:
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_text(text)
    for path in readme_paths():
        text = path.read_text() if path.exists() else ""
        new = update_readme_tables(path, text)
        if new != text:
            stale.append(path)
            if not args.check:
                path.write_text(new)
    if args.check and stale:
        print("stale generated files (run `python -m models.generate`):", *map(str, stale), sep="\n  ")
        return 1
    for path in stale:
        print(f"wrote {path.relative_to(MODELS_DIR.parent)}")
    return 0


def readme_paths() -> list[Path]:
    return [MODELS_DIR / d / "README.md" for d in ("pioneer3dx", "pioneer3at", "box", "obstacles", "arena")]


def _table(header_row: list[str], body: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header_row) + " |", "|" + "|".join("---" for _ in header_row) + "|"]
    lines += ["| " + " | ".join(cell.replace("|", "/") for cell in row) + " |" for row in body]
    return "\n".join(lines)


def spec_table(spec) -> str:
    """Derivation table of a spec dataclass: every field with its value, unit and source."""
    return _table(
        ["parameter", "value", "unit", "meaning", "source"],
        [[f"`{r.name}`", r.value, r.unit, r.doc, r.source] for r in S.rows(spec)],
    )


def derived_table(spec, names: list[tuple[str, str, str]]) -> str:
    """Table of derived quantities (spec properties): name, value, unit, formula."""
    body = [[f"`{n}`", f"{getattr(spec, n):.6g}", unit, formula] for n, unit, formula in names]
    return _table(["quantity", "value", "unit", "derivation"], body)


def blob_table() -> str:
    body = [
        [
            b.face,
            str(b.index),
            f"`blob_{b.face}_{b.index}`",
            b.color,
            S._fmt(b.rgba),
            S._fmt(b.center),
            f"{b.radius:g}",
        ]
        for b in S.BOX_BLOBS
    ]
    return _table(["face", "k", "geom", "colour", "rgba", "centre in box frame [m]", "radius [m]"], body)


ROBOT_DERIVED = [
    ("wheel_speed_max", "rad/s", "top_speed / wheel_radius (the actuators' ctrlrange)"),
    ("wheel_torque_max", "N m", "see the robot's README (the actuators' forcerange)"),
    ("chassis_mass", "kg", "mass less the wheels (and caster)"),
    ("camera_fovy", "deg", "2 atan(tan(hfov / 2) / aspect)"),
    ("aria_track_width", "m", "2 / diff_conv_factor: the real robot's effective track"),
    ("front_x", "m", "x of the front bumper face (where the robot pushes)"),
]
AT_DERIVED = [
    *ROBOT_DERIVED,
    ("coulomb_track_width", "m", "B + L^2 / B: a rigid Coulomb skid steer spinning in place (README, Skid steer)"),
]


def tables() -> dict[str, str]:
    """Every generated README table by its marker key."""
    return {
        "physics": spec_table(S.PHYSICS),
        "pioneer3dx": spec_table(S.PIONEER3DX),
        "pioneer3dx_derived": derived_table(S.PIONEER3DX, ROBOT_DERIVED),
        "pioneer3at": spec_table(S.PIONEER3AT),
        "pioneer3at_derived": derived_table(S.PIONEER3AT, AT_DERIVED),
        "robot_colors": spec_table(S.ROBOT_COLORS),
        "box": spec_table(S.BOX),
        "box_derived": derived_table(S.BOX, [("sliding_force", "N", "friction[0] x mass x g")]),
        "box_blobs": blob_table(),
        "push": spec_table(S.PUSH),
        "obstacles": spec_table(S.OBSTACLES),
        "arena": spec_table(S.ARENA),
    }


_BEGIN = re.compile(r"<!-- BEGIN GENERATED TABLE: (\w+) -->")
_END = "<!-- END GENERATED TABLE -->"


def update_readme_tables(path: Path, text: str) -> str:
    """Replaces the lines between each `<!-- BEGIN GENERATED TABLE: key -->` and its end marker."""
    all_tables = tables()
    out: list[str] = []
    lines = iter(text.splitlines())
    for line in lines:
        out.append(line)
        match = _BEGIN.fullmatch(line.strip())
        if not match:
            continue
        key = match.group(1)
        if key not in all_tables:
            raise KeyError(f"{path}: unknown generated table {key!r}; known: {', '.join(all_tables)}")
        for inner in lines:
            if inner.strip() == _END:
                break
            if _BEGIN.fullmatch(inner.strip()):
                raise ValueError(f"{path}: table {key!r} has no end marker")
        else:
            raise ValueError(f"{path}: table {key!r} has no end marker")
        out += [all_tables[key], _END]
    return "\n".join(out) + ("\n" if text.endswith("\n") else "")


if __name__ == "__main__":
    sys.exit(main())
