"""Every number in the MJCF models, with its source.

This module is the single source of truth for the models: `python -m models.generate` writes the MJCF
files and the derivation tables of the READMEs from it, and the tests check the compiled models against it.
Controllers and perception code import it too (`PIONEER3AT.effective_track_width`, `BOX_BLOBS`).

Each field carries `unit`, `source` and `doc` metadata; `rows(spec)` turns a spec into derivation-table rows.
A source is a publication, a file of a public robot description, "chosen" with a reason, "derived" with the
formula, or "measured" with the test that measures it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

# Sources cited in the tables.
WEBOTS = "Webots user guide, Adept Pioneer 3-DX / 3-AT pages"
WEBOTS_PROTO = "Webots Pioneer3at.proto (wheel anchors)"
P2OS = "p2os_urdf pioneer3dx.xacro"
ARIA_DX = "ARIA params/p3dx.p"
ARIA_AT = "ARIA params/p3at.p (same sonar ring as p2at.p)"
MANUAL = "Pioneer 3 Operations Manual, specifications table"
CANON = "Canon VC-C4 specification (ARIA ArVCC4)"
DESIGN = "DESIGN.md section 3"
ARIA_AT_SH = "ARIA params/p3at-sh.p"
MEASURED_CAL = "measured: tests/models/test_models_calibration.py"
MEASURED_PUSH = "measured: tests/models/test_models_push.py"


# The tyre contact both Pioneers share: a soft impedance layer 3 mm deep (solimp dmin 0.05 at zero
# penetration, dmax 0.9 at 3 mm). Why: see models/pioneer3at/README.md, "Skid steer".
TYRE_SOLIMP = (0.05, 0.9, 0.003, 0.5, 2.0)
TYRE_SOLIMP_SOURCE = (
    "chosen: a soft tyre layer, so that the friction regularizer exceeds the contact's mobility and the force "
    "follows the slip (README, Skid steer); 3 mm deep since the elliptic cone: at 1 mm the 3-AT's spin at "
    "6 rad/s depended on the timestep (effective track 0.587 m at 1 ms, 0.654 m at 4 ms)"
)

# The bumpers' friction, which owns every bumper contact (priority 2): the pushing contact with the box.
BUMPER_FRICTION = (0.2, 0.005, 0.0001)
BUMPER_FRICTION_SOURCE = (
    "chosen: hard plastic bumper on cardboard; before, the box's 0.4 applied through its priority. The planar "
    "world's pushers exert no force along the face: at 0.15-0.25 every case of analysis.tools.world_agreement "
    "agrees, at 0.1 and below two 3-DX slide the box at planar load 1.01, at 0.3 and above the face's friction "
    "holds the box that the 3-AT turns against a 3-DX (locations 2, 5; planar load 1.38)"
)


def p(value: Any, unit: str, source: str, doc: str) -> Any:
    """A spec field with its unit, source and description."""
    return field(default=value, metadata={"unit": unit, "source": source, "doc": doc})


class Row(NamedTuple):
    """One row of a README derivation table."""

    name: str
    value: str
    unit: str
    doc: str
    source: str


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, tuple):
        return "(" + ", ".join(_fmt(v) for v in value) + ")"
    return str(value)


def rows(spec: Any) -> list[Row]:
    """The derivation-table rows of a spec dataclass, in field order."""
    return [
        Row(f.name, _fmt(getattr(spec, f.name)), f.metadata["unit"], f.metadata["doc"], f.metadata["source"])
        for f in dataclasses.fields(spec)
    ]


@dataclass(frozen=True)
class Physics:
    """Simulation options shared by every scene."""

    timestep: float = p(0.002, "s", "chosen: 10 steps per 20 ms control tick; stable with implicitfast", "timestep")
    integrator: str = p(
        "implicitfast",
        "-",
        "DESIGN.md section 6 (Euler gave BADQACC); here kv dt / I_wheel = 4.2 > 2, so under Euler a wheel "
        "off the ground oscillates (3.13 instead of 4 rad/s); implicitfast integrates the servo implicitly",
        "integrator",
    )
    cone: str = p(
        "elliptic",
        "-",
        "chosen: isotropic Coulomb friction, as the planar world's limit surface; the pyramidal cone holds only "
        "mu N / sqrt(2) at 45 deg to the contact frame's axes, and two 3-DX pushing at 45 deg (locations 0 and "
        "2, planar load 1.01) slid the box 4.4 cm in 1 s; on the task benchmark scene bare mj_step costs the same "
        "with either cone (38.2-39.2 us per step, analysis/benchmarks/mujoco_task.py)",
        "friction cone",
    )
    solver: str = p(
        "Newton",
        "-",
        "measured (analysis/benchmarks/physics.py scene): 1.3x faster than CG, 1.6x than PGS, which hit the "
        "iteration cap",
        "solver",
    )
    iterations: int = p(
        20,
        "-",
        "measured: Newton needs 4 iterations on average, 13 at most, in the testbed scene",
        "iterations",
    )
    ls_iterations: int = p(10, "-", "chosen: line search rarely needs more", "line-search iterations")
    gravity: float = p(9.81, "m/s^2", "standard gravity", "gravity")
    floor_friction: float = p(
        0.6,
        "-",
        "chosen: concrete-like; only used against priority-0 geoms (chassis, obstacles)",
        "floor sliding friction",
    )


PHYSICS = Physics()


@dataclass(frozen=True)
class RobotColors:
    """Colours of both Pioneers' parts: none is as saturated as a blob, so a robot never passes for one."""

    body: tuple = p((0.45, 0.26, 0.24, 1.0), "-", "chosen: muted Pioneer red, saturation 0.47", "chassis colour")
    plate: tuple = p((0.08, 0.08, 0.08, 1.0), "-", "chosen: black deck and bumpers", "deck colour")
    tyre: tuple = p((0.05, 0.05, 0.05, 1.0), "-", "chosen: black rubber", "tyre colour")
    hub: tuple = p((0.6, 0.6, 0.6, 1.0), "-", "chosen: grey hub and caster fork", "hub colour")
    laser: tuple = p((0.3, 0.33, 0.4, 1.0), "-", "chosen: SICK grey-blue, saturation 0.25", "laser housing colour")
    camera: tuple = p((0.15, 0.15, 0.15, 1.0), "-", "chosen: dark grey camera", "camera colour")


ROBOT_COLORS = RobotColors()


@dataclass(frozen=True)
class Pioneer3DX:
    """Pioneer 3-DX: two drive wheels, a rear caster. Frame: mid drive axle, floor height, x forward."""

    length: float = p(0.485, "m", WEBOTS, "overall length (bumper to bumper)")
    width: float = p(0.381, "m", WEBOTS, "overall width (wheel to wheel)")
    height: float = p(0.217, "m", WEBOTS, "overall height (floor to top plate)")
    mass: float = p(9.0, "kg", WEBOTS, "total mass")
    body_offset_x: float = p(-0.045, "m", P2OS + " (chassis origin behind the axle)", "chassis centre x")
    wheel_radius: float = p(0.0975, "m", WEBOTS + " (19.5 cm tyre)", "drive wheel radius")
    wheel_width: float = p(0.047, "m", "chosen: 381 mm width minus 2 x 158 mm track, less 18 mm", "wheel width")
    wheel_y: float = p(0.158, "m", P2OS, "drive wheel joint y offset (half track)")
    wheel_mass: float = p(0.5, "kg", "chosen: tyre and hub; the gearmotor sits in the chassis", "wheel mass")
    caster_x: float = p(-0.185, "m", P2OS + " (swivel joint)", "caster swivel x")
    caster_trail: float = p(0.026, "m", P2OS, "caster wheel trail behind the swivel axis")
    caster_radius: float = p(0.0375, "m", P2OS, "caster wheel radius")
    caster_width: float = p(0.0314, "m", P2OS, "caster wheel width")
    caster_mass: float = p(0.1, "kg", P2OS, "caster wheel mass (and fork mass)")
    caster_swivel_z: float = p(
        0.0875,
        "m",
        "chosen: swivel axis 5 cm above the caster axle, fork inside the chassis",
        "swivel height",
    )
    clearance: float = p(0.09, "m", "chosen: chassis underside just above the swivel fork", "chassis ground clearance")
    chassis_width: float = p(
        0.249, "m", "chosen: between the wheels' inner faces (0.269 m) with 1 cm gaps", "chassis width"
    )
    top_plate_thickness: float = p(0.015, "m", "chosen: aluminium deck", "top plate thickness")
    bumper_thickness: float = p(0.025, "m", "chosen: rubber bump ring depth", "bumper depth (x)")
    bumper_width: float = p(
        0.34, "m", "chosen: bump ring spans the front between the wheels' outer edges", "bumper width"
    )
    bumper_height: float = p(0.06, "m", "chosen: bump ring height", "bumper height")
    bumper_z: float = p(0.09, "m", "chosen: bump ring centre height", "bumper centre height")
    top_speed: float = p(1.2, "m/s", WEBOTS, "top speed")
    max_grade: float = p(0.25, "-", MANUAL, "traversable grade (rise/run)")
    torque_margin: float = p(
        1.5,
        "-",
        "chosen: grade alone gives no margin for acceleration and pushing",
        "torque margin over the grade",
    )
    wheel_kv: float = p(
        5.0,
        "N m s/rad",
        "chosen: under 1% tracking error; stable with implicitfast",
        "velocity actuator gain",
    )
    wheel_damping: float = p(0.01, "N m s/rad", "chosen: bearing and gearbox drag", "wheel joint damping")
    wheel_friction: tuple = p(
        (1.0, 0.005, 0.0001),
        "-",
        "chosen: rubber on concrete; owns the wheel-floor friction (priority 1)",
        "wheel friction (slide, torsion, roll)",
    )
    wheel_solimp: tuple = p(TYRE_SOLIMP, "-, -, m, -, -", TYRE_SOLIMP_SOURCE, "wheel contact impedance (solimp)")
    bumper_friction: tuple = p(
        BUMPER_FRICTION, "-", BUMPER_FRICTION_SOURCE, "bumper friction (slide, torsion, roll), priority 2"
    )
    caster_friction: tuple = p(
        (1.0, 0.005, 0.0001),
        "-",
        "chosen: rubber tyre; at 0.3 the caster slid instead of rolling while it swivelled",
        "caster friction",
    )
    caster_damping: float = p(0.002, "N m s/rad", "chosen: damps shimmy without dragging", "caster joint damping")
    camera_pos: tuple = p(
        (0.12, 0.0, 0.30),
        "m",
        "chosen: VC-C4 on the front of the deck, above the laser",
        "onboard camera position",
    )
    camera_tilt: float = p(
        3.0,
        "deg",
        "chosen: the camera is level with the blob centres (0.30 m); 3 deg down keeps a face's blobs whole in"
        " view from 0.6 m to the face (10 deg cut them closer than 1.1 m) and sees the floor from 0.8 m ahead",
        "camera tilt down",
    )
    camera_hfov: float = p(47.5, "deg", CANON + ": 47.5 deg horizontal at the widest zoom", "camera horizontal FOV")
    camera_aspect: float = p(4 / 3, "-", CANON + ": NTSC 4:3", "camera aspect ratio")
    laser_pos: tuple = p(
        (0.018, 0.0, 0.28),
        "m",
        ARIA_DX + " (LaserX 18 mm); height chosen: LMS-200 on the deck",
        "laser origin",
    )
    laser_fov: float = p(180.0, "deg", ARIA_DX + " (LMS-2xx)", "laser scan field of view")
    sonar_z: float = p(0.175, "m", "chosen: sonar ring just under the deck", "sonar height")
    sonar: tuple = p(
        (
            (0.069, 0.136, 90),
            (0.114, 0.119, 50),
            (0.148, 0.078, 30),
            (0.166, 0.027, 10),
            (0.166, -0.027, -10),
            (0.148, -0.078, -30),
            (0.114, -0.119, -50),
            (0.069, -0.136, -90),
        ),
        "m, m, deg",
        ARIA_DX + " (SonarUnit 0-7)",
        "front sonar ring (x, y, heading)",
    )
    imu_pos: tuple = p((0.0, 0.0, 0.15), "m", "chosen: gyro board in the chassis above the axle", "imu site")
    encoder_ticks: int = p(500, "ticks/motor rev", WEBOTS, "encoder resolution (used by the task's noise model)")
    measured_straight_ratio: float = p(
        0.986, "-", MEASURED_CAL + " (at 2 and 5 rad/s)", "straight-line speed / (omega r)"
    )
    measured_spin_ratio: float = p(
        0.985,
        "-",
        MEASURED_CAL + " (at 1 to 6 rad/s)",
        "spin-in-place yaw rate / kinematic (v_r - v_l) / (2 wheel_y)",
    )
    measured_top_speed: float = p(1.183, "m/s", MEASURED_CAL, "speed at the wheel speed limit")
    gear_ratio: float = p(38.3, "-", MANUAL, "gearbox ratio (encoder ticks per wheel rev = 500 x 38.3 x 4)")
    diff_conv_factor: float = p(
        0.0056, "1/mm", ARIA_DX + " (DiffConvFactor)", "yaw rate [rad/s] per wheel-speed difference [mm/s], x 2"
    )

    @property
    def wheel_speed_max(self) -> float:
        """Wheel speed limit [rad/s] = top speed / wheel radius."""
        return self.top_speed / self.wheel_radius

    @property
    def wheel_torque_max(self) -> float:
        """Torque limit per wheel [N m]: climb the rated grade with a margin, split over two wheels."""
        grade_force = self.mass * PHYSICS.gravity * math.sin(math.atan(self.max_grade))
        return self.torque_margin * grade_force * self.wheel_radius / 2

    @property
    def chassis_mass(self) -> float:
        """Chassis mass [kg]: total mass less both wheels and the caster (wheel and fork)."""
        return self.mass - 2 * self.wheel_mass - 2 * self.caster_mass

    @property
    def camera_fovy(self) -> float:
        """Vertical FOV [deg] from the horizontal FOV and the aspect ratio."""
        half = math.radians(self.camera_hfov / 2)
        return math.degrees(2 * math.atan(math.tan(half) / self.camera_aspect))

    @property
    def aria_track_width(self) -> float:
        """Effective track [m] of the real robot, 2 / DiffConvFactor: yaw rate = (v_r - v_l) / this."""
        return 2.0 / self.diff_conv_factor / 1000.0

    @property
    def front_x(self) -> float:
        """x [m] of the front bumper face in the base frame (mid drive axle)."""
        return self.body_offset_x + self.length / 2


PIONEER3DX = Pioneer3DX()


@dataclass(frozen=True)
class Pioneer3AT:
    """Pioneer 3-AT: four skid-steered wheels. Frame: geometric centre, floor height, x forward."""

    length: float = p(0.508, "m", WEBOTS, "overall length")
    width: float = p(0.497, "m", WEBOTS, "overall width (wheel to wheel)")
    height: float = p(0.277, "m", WEBOTS, "overall height (floor to top plate)")
    mass: float = p(12.0, "kg", WEBOTS + "; Webots proto body is about 8.8 kg without wheels", "total mass")
    wheel_radius: float = p(0.111, "m", "p2os_urdf pioneer3at.urdf", "wheel radius")
    wheel_width: float = p(0.103, "m", "derived: overall width - track = 497 - 394 mm", "wheel width")
    wheel_y: float = p(0.197, "m", WEBOTS_PROTO + " (track 0.394 m)", "wheel joint y offset (half track)")
    wheel_x: float = p(0.133, "m", WEBOTS_PROTO + " (wheelbase 0.266 m)", "wheel joint x offset (half wheelbase)")
    wheel_mass: float = p(0.8, "kg", "chosen: 4 x 0.8 kg + 8.8 kg body = 12 kg, matching the proto body", "wheel mass")
    clearance: float = p(0.08, "m", "chosen: P3-AT underside above the floor", "chassis ground clearance")
    chassis_width: float = p(0.28, "m", "chosen: between the wheels' inner faces (0.299 m) with a gap", "chassis width")
    top_plate_thickness: float = p(0.015, "m", "chosen: aluminium deck", "top plate thickness")
    bumper_thickness: float = p(0.03, "m", "chosen: front bumper bar depth", "bumper depth (x)")
    bumper_width: float = p(0.28, "m", "chosen: bumper spans the chassis", "bumper width")
    bumper_height: float = p(0.07, "m", "chosen: bumper height", "bumper height")
    bumper_z: float = p(0.13, "m", "chosen: bumper centre height", "bumper centre height")
    top_speed: float = p(0.7, "m/s", WEBOTS, "top speed")
    max_grade: float = p(0.35, "-", MANUAL, "traversable grade (rise/run)")
    turn_margin: float = p(
        1.2,
        "-",
        "chosen: the wheels must out-torque the lateral scrub of a spin in place, with a margin",
        "torque margin over the skid-turn requirement",
    )
    wheel_kv: float = p(
        30.0,
        "N m s/rad",
        "chosen: stands in for the firmware's speed PID; a skid turn loads each wheel with about 1.5 N m of "
        "scrub, which at 5 left 0.29 rad/s of speed error and at 20 about 2% of the commanded speed (elliptic "
        "cone); stable with implicitfast",
        "velocity actuator gain",
    )
    wheel_damping: float = p(0.01, "N m s/rad", "chosen: bearing and gearbox drag", "wheel joint damping")
    wheel_friction: tuple = p(
        (1.0, 0.005, 0.0001),
        "-",
        "chosen: rubber on concrete; owns the wheel-floor friction (priority 1)",
        "wheel friction (slide, torsion, roll)",
    )
    wheel_solimp: tuple = p(TYRE_SOLIMP, "-, -, m, -, -", TYRE_SOLIMP_SOURCE, "wheel contact impedance (solimp)")
    bumper_friction: tuple = p(
        BUMPER_FRICTION, "-", BUMPER_FRICTION_SOURCE, "bumper friction (slide, torsion, roll), priority 2"
    )
    camera_pos: tuple = p(
        (0.15, 0.0, 0.36),
        "m",
        "chosen: VC-C4 on the front of the deck, above the laser",
        "onboard camera position",
    )
    camera_tilt: float = p(
        5.0,
        "deg",
        "chosen: the camera sits 6 cm above the blob centres; 5 deg down keeps a face's blobs whole in view"
        " from 0.5 m to the face",
        "camera tilt down",
    )
    camera_hfov: float = p(47.5, "deg", CANON + ": 47.5 deg horizontal at the widest zoom", "camera horizontal FOV")
    camera_aspect: float = p(4 / 3, "-", CANON + ": NTSC 4:3", "camera aspect ratio")
    laser_pos: tuple = p(
        (0.16, 0.007, 0.34), "m", ARIA_AT + " (LaserX 160, LaserY 7 mm); height chosen", "laser origin"
    )
    laser_fov: float = p(180.0, "deg", ARIA_AT + " (LMS-2xx)", "laser scan field of view")
    sonar_z: float = p(0.23, "m", "chosen: sonar rings just under the deck", "sonar height")
    sonar: tuple = p(
        (
            (0.147, 0.136, 90),
            (0.193, 0.119, 50),
            (0.227, 0.079, 30),
            (0.245, 0.027, 10),
            (0.245, -0.027, -10),
            (0.227, -0.079, -30),
            (0.193, -0.119, -50),
            (0.147, -0.136, -90),
            (-0.144, -0.136, -90),
            (-0.189, -0.119, -130),
            (-0.223, -0.079, -150),
            (-0.241, -0.027, -170),
            (-0.241, 0.027, 170),
            (-0.223, 0.079, 150),
            (-0.189, 0.119, 130),
            (-0.144, 0.136, 90),
        ),
        "m, m, deg",
        ARIA_AT + " (SonarUnit 0-15)",
        "front and rear sonar rings (x, y, heading)",
    )
    imu_pos: tuple = p((0.0, 0.0, 0.2), "m", "chosen: centre of the chassis", "imu site")
    encoder_ticks: int = p(500, "ticks/motor rev", WEBOTS, "encoder resolution (used by the task's noise model)")
    measured_straight_ratio: float = p(
        0.991, "-", MEASURED_CAL + " (at 2 and 5 rad/s)", "straight-line speed / (omega r)"
    )
    measured_spin_ratio: float = p(
        0.673,
        "-",
        MEASURED_CAL + " (at 4 rad/s; 0.64-0.68 from 1 to 6 rad/s; Coulomb theory 0.687, ARIA 0.670)",
        "spin-in-place yaw rate / kinematic (v_r - v_l) / (2 wheel_y)",
    )
    measured_top_speed: float = p(0.694, "m/s", MEASURED_CAL, "speed at the wheel speed limit")
    diff_conv_factor: float = p(
        0.0034, "1/mm", ARIA_AT_SH + " (DiffConvFactor)", "yaw rate [rad/s] per wheel-speed difference [mm/s], x 2"
    )
    effective_track_width: float = p(
        0.588,
        "m",
        MEASURED_CAL + " (yaw rate = (v_r - v_l) / track_eff with commanded v, spins in place at 2, 4, 6 rad/s; "
        "ARIA 2 / DiffConvFactor = 0.588 m, Coulomb theory B + L^2 / B = 0.574 m)",
        "effective track width for skid-steer turning",
    )

    @property
    def wheel_speed_max(self) -> float:
        """Wheel speed limit [rad/s] = top speed / wheel radius."""
        return self.top_speed / self.wheel_radius

    @property
    def wheel_torque_max(self) -> float:
        """Torque limit per wheel [N m], the larger of two needs.

        Grade: climb the rated grade, split over four wheels. Skid turn: spinning in place scrubs every wheel
        sideways, a friction moment of about mu m g (wheelbase / 2) that four wheel forces acting at track / 2
        must overcome. The turn needs about 2.5x the grade torque, so it sets the limit.
        """
        weight = self.mass * PHYSICS.gravity
        grade = weight * math.sin(math.atan(self.max_grade)) / 4
        scrub = self.wheel_friction[0] * weight * self.wheel_x / (4 * self.wheel_y)
        return max(grade, self.turn_margin * scrub) * self.wheel_radius

    @property
    def chassis_mass(self) -> float:
        """Chassis mass [kg]: total mass less the four wheels."""
        return self.mass - 4 * self.wheel_mass

    @property
    def camera_fovy(self) -> float:
        """Vertical FOV [deg] from the horizontal FOV and the aspect ratio."""
        half = math.radians(self.camera_hfov / 2)
        return math.degrees(2 * math.atan(math.tan(half) / self.camera_aspect))

    @property
    def aria_track_width(self) -> float:
        """Effective track [m] of the real robot, 2 / DiffConvFactor: yaw rate = (v_r - v_l) / this."""
        return 2.0 / self.diff_conv_factor / 1000.0

    @property
    def front_x(self) -> float:
        """x [m] of the front bumper face in the base frame (geometric centre)."""
        return self.length / 2

    @property
    def coulomb_track_width(self) -> float:
        """Effective track [m] of a rigid Coulomb skid steer spinning in place with equal wheel loads.

        The four contact forces point along their slip velocities; their moment balance gives
        yaw rate = (v_r - v_l) / (B + L^2 / B), with B the track and L the wheelbase.
        """
        track, base = 2 * self.wheel_y, 2 * self.wheel_x
        return track + base**2 / track


PIONEER3AT = Pioneer3AT()


@dataclass(frozen=True)
class Box:
    """The pushed box: a free body, x along the long axis, origin at its centre."""

    size: tuple = p((1.2, 0.8, 0.5), "m", DESIGN, "box size (x, y, z)")
    mass: float = p(12.0, "kg", "chosen: with the friction below, one 3-DX cannot slide it, two can", "box mass")
    friction: tuple = p(
        (0.4, 0.005, 0.0001),
        "-",
        "chosen: cardboard on concrete; owns the box-floor friction (priority 1)",
        "box friction (slide, torsion, roll)",
    )
    rgba: tuple = p(
        (0.72, 0.62, 0.5, 1.0), "-", "chosen: cardboard; saturation 0.31, below any blob's 0.85", "box colour"
    )
    blob_thickness: float = p(0.002, "m", "chosen: a thin disc standing 1 mm proud of the face", "blob thickness")

    @property
    def sliding_force(self) -> float:
        """Force [N] needed to slide the box: friction coefficient times its weight."""
        return self.friction[0] * self.mass * PHYSICS.gravity


BOX = Box()


class Blob(NamedTuple):
    """A coloured disc on a box face, for camera-based face identification."""

    face: str  # px, nx, py or ny: the face's outward normal in the box frame
    index: int  # k in the geom name blob_<face>_<k>
    color: str  # colour name used by perception (blue, green, red, yellow)
    rgba: tuple[float, float, float, float]
    center: tuple[float, float, float]  # [m] in the box frame, on the face
    radius: float  # [m]


_BLUE = (0.05, 0.2, 0.95, 1.0)
_GREEN = (0.05, 0.8, 0.1, 1.0)
_RED = (0.95, 0.05, 0.05, 1.0)
_YELLOW = (0.95, 0.85, 0.05, 1.0)

# One pattern per face (paper Fig. 1): px one big blue; nx two green; py big + small blue; ny red + yellow.
# Short faces (px, nx) are 0.8 m wide, long faces (py, ny) 1.2 m; all faces 0.5 m high. Blob centres sit at
# z = +0.05 so the robots' bumpers (below z = -0.1 in the box frame) never hide them.
BOX_BLOBS: tuple[Blob, ...] = (
    Blob("px", 0, "blue", _BLUE, (0.6, 0.0, 0.05), 0.16),
    Blob("nx", 0, "green", _GREEN, (-0.6, 0.2, 0.05), 0.11),
    Blob("nx", 1, "green", _GREEN, (-0.6, -0.2, 0.05), 0.11),
    Blob("py", 0, "blue", _BLUE, (-0.2, 0.4, 0.05), 0.16),
    Blob("py", 1, "blue", _BLUE, (0.25, 0.4, 0.05), 0.08),
    Blob("ny", 0, "red", _RED, (0.25, -0.4, 0.05), 0.13),
    Blob("ny", 1, "yellow", _YELLOW, (-0.25, -0.4, 0.05), 0.13),
)


@dataclass(frozen=True)
class Obstacles:
    """Static obstacles without blobs, coloured so they never pass for a blob."""

    bin_radius: float = p(0.25, "m", DESIGN, "bin radius")
    bin_height: float = p(0.6, "m", "chosen: a wheelie-bin height, above the laser plane", "bin height")
    bin_rgba: tuple = p((0.25, 0.25, 0.27, 1.0), "-", "chosen: dark grey, saturation 0.07", "bin colour")
    crate_size: tuple = p((0.5, 0.4, 0.4), "m", "chosen: a crate smaller than the box", "crate size (x, y, z)")
    crate_rgba: tuple = p((0.4, 0.3, 0.22, 1.0), "-", "chosen: dark brown, saturation 0.45, value 0.4", "crate colour")
    friction: float = p(0.5, "-", "chosen: painted plastic and wood", "obstacle sliding friction")


OBSTACLES = Obstacles()


@dataclass(frozen=True)
class Arena:
    """The 8 m x 8 m walled arena."""

    size: float = p(8.0, "m", DESIGN, "floor side (inside the walls)")
    wall_height: float = p(0.5, "m", "chosen: above the laser plane and the box top", "wall height")
    wall_thickness: float = p(0.1, "m", "chosen", "wall thickness")
    floor_rgba: tuple = p(
        (0.55, 0.55, 0.55, 1.0), "-", "chosen: neutral grey, no hue for the blob detector", "floor colour"
    )
    wall_rgba: tuple = p((0.8, 0.8, 0.78, 1.0), "-", "chosen: off-white, saturation 0.03", "wall colour")
    goal_radius: float = p(0.3, "m", DESIGN + " (success radius)", "goal marker radius")
    goal_rgba: tuple = p(
        (0.9, 0.9, 0.9, 0.35), "-", "chosen: faint white disc, never a blob colour", "goal marker colour"
    )
    overhead_fovy: float = p(45.0, "deg", "chosen: a normal lens", "overhead camera vertical FOV")
    overhead_height: float = p(11.0, "m", "chosen: 45 deg FOV covers the 8 m floor from 11 m", "overhead camera height")


ARENA = Arena()


@dataclass(frozen=True)
class PushResults:
    """Measured pushing at nominal friction (tests/models/test_models_push.py, analysis/tools/model_calibration.py).

    Box pushes: robots on the box's long face, all commanded 0.5 m/s; box speed over seconds 4-6.
    """

    push_force_3dx: float = p(
        32.2,
        "N",
        MEASURED_PUSH + " (torque limited: 2 x 1.57 N m / 0.0975 m = 32.1 N); 32.4 N with the elliptic cone and "
        "the 3 mm tyre layer, within 1%, kept so that the planar world's defaults and results stand",
        "3-DX maximum push force against a fixed frictionless wall",
    )
    push_force_3at: float = p(
        78.3,
        "N",
        MEASURED_PUSH + " (traction limited: the push lifts load off the front "
        "wheels; torque limit alone would give 95 N; 77.0 N before the soft tyre layer; 78.6 N with the elliptic "
        "cone and the 3 mm tyre layer, within 1%, kept so that the planar world's defaults and results stand)",
        "3-AT maximum push force against a fixed frictionless wall",
    )
    box_speed_1: float = p(
        0.001,
        "m/s",
        MEASURED_PUSH + " (below the 47 N sliding force: only contact creep)",
        "box speed, one 3-DX",
    )
    box_speed_2: float = p(0.454, "m/s", MEASURED_PUSH, "box speed, two 3-DX at x = -0.3, +0.3 m")
    box_speed_3: float = p(0.482, "m/s", MEASURED_PUSH, "box speed, 3-DX, 3-AT, 3-DX at x = -0.45, 0, +0.45 m")
    slip_ratios: tuple = p(
        ((1.0, 1.047), (0.6, 1.052)),
        "-, -",
        MEASURED_PUSH + " (two 3-DX pushing the box; at 0.5 the box slows to 0.16 m/s, at 0.4 and below they stall "
        "with spinning wheels)",
        "(wheel friction, slip ratio = rim speed / body speed)",
    )
    stall_friction: float = p(
        0.4,
        "-",
        MEASURED_PUSH + " (box below 0.05 m/s; the tyre's creep force needs more slip than the 0.5 m/s rim gives)",
        "wheel friction at which two 3-DX no longer push the box",
    )


PUSH = PushResults()
