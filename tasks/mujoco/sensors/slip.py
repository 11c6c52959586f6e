"""Per-wheel longitudinal slip, measured from the contact physics.

For each wheel the rim speed is v_rim = r·ω (ω the wheel joint velocity, signed so that positive rolls the
robot forward) and the ground speed is v, the velocity of the wheel centre along the robot's heading. The slip
ratio is

    s = (v_rim − v) / max(|v_rim|, |v|, v_min)

so s = 0 for pure rolling, s > 0 when the wheel spins faster than the ground moves under it (traction slip,
e.g. pushing a heavy box), s = 1 for a wheel spinning in place, and s < 0 for a wheel dragged faster than
it turns (skidding). ``v_min`` keeps s bounded near standstill.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["slip_ratio", "slip_into", "WheelSlipGauge", "TeamSlipGauge", "V_MIN", "MOVING_SPEED"]

#: Speeds below this count as standstill in the slip ratio's denominator [m/s].
V_MIN = 0.02


def slip_ratio(rim_speed: np.ndarray, ground_speed: np.ndarray, v_min: float = V_MIN) -> np.ndarray:
    """Slip ratio (n,) from rim speeds (n,) [m/s] and wheel-centre ground speeds along the heading (n,) [m/s]."""
    denom = np.maximum(np.maximum(np.abs(rim_speed), np.abs(ground_speed)), v_min)
    return (rim_speed - ground_speed) / denom


class WheelSlipGauge:
    """Measures the wheels' rim and ground speeds of one robot whose base has a free joint.

    Args:
        free_qvel_adr: Address of the base free joint in qvel (linear velocity in world coordinates, then
            angular velocity in the base frame, as MuJoCo stores them).
        base_body: Body id of the base.
        wheel_qvel_adr: Addresses of the wheel joints in qvel (n,).
        wheel_offsets: Wheel centres in the base frame (n, 3) [m].
        wheel_signs: +1 or -1 per wheel, so that sign·ω > 0 rolls forward (n,).
        wheel_radii: Wheel radii (n,) [m].
    """

    def __init__(self, free_qvel_adr, base_body, wheel_qvel_adr, wheel_offsets, wheel_signs, wheel_radii):
        self._lin = slice(int(free_qvel_adr), int(free_qvel_adr) + 3)
        self._ang = slice(int(free_qvel_adr) + 3, int(free_qvel_adr) + 6)
        self._base = int(base_body)
        self._wheels = np.asarray(wheel_qvel_adr, dtype=int)
        self._offsets = np.asarray(wheel_offsets, dtype=float)
        self._rim_scale = np.asarray(wheel_signs, dtype=float) * np.asarray(wheel_radii, dtype=float)

    def speeds(self, data) -> tuple[np.ndarray, np.ndarray]:
        """Rim speeds (n,) and ground speeds of the wheel centres along the heading (n,) [m/s]."""
        rot = data.xmat[self._base].reshape(3, 3)
        heading = rot[:, 0]
        v_base = heading @ data.qvel[self._lin]  # forward speed of the base origin
        omega = data.qvel[self._ang]  # base frame
        # x component (base frame) of ω × p for each wheel offset p: ω_y p_z − ω_z p_y.
        ground = v_base + omega[1] * self._offsets[:, 2] - omega[2] * self._offsets[:, 1]
        rim = self._rim_scale * data.qvel[self._wheels]
        return rim, ground

    def slip(self, data) -> np.ndarray:
        """Slip ratio per wheel (n,)."""
        rim, ground = self.speeds(data)
        return slip_ratio(rim, ground)


class TeamSlipGauge:
    """The constants of ``slip_into`` for all wheels of a team, and each robot's share of the team's wheels.

    Args:
        gauges: One ``WheelSlipGauge`` per robot.
    """

    def __init__(self, gauges):
        bases = np.array([g._base for g in gauges])
        lin = np.array([np.arange(g._lin.start, g._lin.stop) for g in gauges])  # (n_robots, 3)
        ang = np.array([np.arange(g._ang.start, g._ang.stop) for g in gauges])
        robot = np.concatenate([np.full(len(g._wheels), i) for i, g in enumerate(gauges)])
        wheels = np.concatenate([g._wheels for g in gauges])
        offsets = np.concatenate([g._offsets for g in gauges])
        rim_scale = np.concatenate([g._rim_scale for g in gauges])
        counts = [len(g._wheels) for g in gauges]
        #: Where each robot's wheels start in the team's wheel arrays (as for ``np.split``).
        self.splits = np.cumsum(counts)[:-1]
        bounds = np.concatenate([[0], np.cumsum(counts)])
        #: Each robot's slice of the team's wheel arrays.
        self.slices = [slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:])]
        # qvel addresses: the bases' linear velocities (3 n), angular velocities (3 n), then the wheel rates.
        qvel_adr = np.concatenate([lin.reshape(-1), ang.reshape(-1), wheels])
        xmat_adr = (9 * bases[:, None] + np.array([0, 3, 6])).reshape(-1)  # the bases' x axes in xmat
        self._constants = (qvel_adr.astype(np.int64), xmat_adr.astype(np.int64), robot.astype(np.int64),
                           rim_scale, np.ascontiguousarray(offsets[:, 2]), np.ascontiguousarray(offsets[:, 1]))

    def kernel_constants(self) -> tuple:
        """The arguments of ``slip_into`` after ``qvel`` and ``xmat``."""
        return self._constants


#: Rim or ground speed above which a wheel counts as moving in the slip statistics [m/s].
MOVING_SPEED = 0.05


@njit(cache=True)
def slip_into(qvel, xmat, qvel_adr, xmat_adr, wheel_robot, rim_scale, pz, py, out, sums, abs_sums, counts, integrate):
    """Slip ratios of the team's wheels into ``out`` (compiled; ``slip_ratio`` of the rim and ground speeds
    of ``WheelSlipGauge.speeds``), and, with ``integrate``, the running statistics of the moving wheels."""
    n = (qvel_adr.shape[0] - out.shape[0]) // 6  # robots: qvel_adr holds 6 per robot, then the wheels
    for k in range(out.shape[0]):
        r = wheel_robot[k]
        forward = 0.0  # forward speed of the robot's base origin: heading . linear velocity
        for c in range(3):
            forward += xmat[xmat_adr[3 * r + c]] * qvel[qvel_adr[3 * r + c]]
        # x component (base frame) of omega x p for the wheel offset p: omega_y p_z - omega_z p_y.
        ground = forward + qvel[qvel_adr[3 * n + 3 * r + 1]] * pz[k] - qvel[qvel_adr[3 * n + 3 * r + 2]] * py[k]
        rim = rim_scale[k] * qvel[qvel_adr[6 * n + k]]
        fastest = max(abs(rim), abs(ground))
        ratio = (rim - ground) / max(fastest, V_MIN)
        out[k] = ratio
        if integrate and fastest > MOVING_SPEED:
            sums[k] += ratio
            abs_sums[k] += abs(ratio)
            counts[k] += 1.0
