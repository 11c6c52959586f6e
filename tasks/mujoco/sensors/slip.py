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
    """`WheelSlipGauge` for all wheels of a team at once.

    Per call: one gather from ``qvel`` (the bases' linear and angular velocities and the wheel rates), one from
    ``xmat`` (the bases' headings), and one constant matrix product that maps the robots' forward speeds,
    angular velocities and wheel rates to every wheel's rim and ground speed.

    Args:
        gauges: One ``WheelSlipGauge`` per robot.
    """

    def __init__(self, gauges):
        n = len(gauges)
        self._bases = np.array([g._base for g in gauges])
        self._lin = np.array([np.arange(g._lin.start, g._lin.stop) for g in gauges])  # (n_robots, 3)
        self._ang = np.array([np.arange(g._ang.start, g._ang.stop) for g in gauges])
        self._robot = np.concatenate([np.full(len(g._wheels), i) for i, g in enumerate(gauges)])
        self._wheels = np.concatenate([g._wheels for g in gauges])
        offsets = np.concatenate([g._offsets for g in gauges])
        self._pz, self._py = offsets[:, 2], offsets[:, 1]
        self._rim_scale = np.concatenate([g._rim_scale for g in gauges])
        self.splits = np.cumsum([len(g._wheels) for g in gauges])[:-1]
        bounds = np.concatenate([[0], np.cumsum([len(g._wheels) for g in gauges])])
        #: Each robot's slice of the team's wheel arrays.
        self.slices = [slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:])]
        w = len(self._wheels)
        # State vector x = [forward speeds (n), linear velocities (3n), angular velocities (3n), wheel rates (w)];
        # everything but the forward speeds is gathered from qvel in one index operation.
        self._qvel_adr = np.concatenate([self._lin.reshape(-1), self._ang.reshape(-1), self._wheels])
        self._x = np.zeros(n + 6 * n + w)
        self._x_speed = self._x[:n]
        self._x_qvel = self._x[n:]
        self._x_lin = self._x[n:4 * n].reshape(n, 3)
        self._heading = np.zeros((n, 3))
        self._heading_flat = self._heading.reshape(-1)
        self._xmat_adr = (9 * self._bases[:, None] + np.array([0, 3, 6])).reshape(-1)  # base x axes
        # (2, w, len(x)): rim speed = scale * wheel rate; ground speed = forward speed + ω_y p_z − ω_z p_y.
        m = np.zeros((2, w, len(self._x)))
        k = np.arange(w)
        m[0, k, 7 * n + k] = self._rim_scale
        m[1, k, self._robot] = 1.0
        m[1, k, 4 * n + 3 * self._robot + 1] = self._pz
        m[1, k, 4 * n + 3 * self._robot + 2] = -self._py
        self._map = m.reshape(2 * w, len(self._x))
        self._w = w
        self._views_of: int | None = None
        self._constants = (self._qvel_adr.astype(np.int64), self._xmat_adr.astype(np.int64),
                           self._robot.astype(np.int64), self._rim_scale, np.ascontiguousarray(self._pz),
                           np.ascontiguousarray(self._py))

    def _views(self, data) -> None:
        self._views_of = id(data)
        self._qvel = data.qvel
        self._xmat = data.xmat.reshape(-1)

    def rim_ground(self, data) -> np.ndarray:
        """Rim speeds (row 0) and wheel-centre ground speeds along the heading (row 1) of every wheel
        (2, n_wheels) [m/s]."""
        if self._views_of != id(data):
            self._views(data)
        self._qvel.take(self._qvel_adr, out=self._x_qvel)
        self._xmat.take(self._xmat_adr, out=self._heading_flat)
        heading = self._heading
        heading *= self._x_lin
        np.add.reduce(heading, axis=1, out=self._x_speed)
        return (self._map @ self._x).reshape(2, self._w)

    def speeds(self, data) -> tuple[np.ndarray, np.ndarray]:
        """Rim speeds and wheel-centre ground speeds along the heading of every wheel (n_wheels,) [m/s]."""
        rim, ground = self.rim_ground(data)
        return rim, ground

    def kernel_constants(self) -> tuple:
        """The arguments of ``slip_into`` after ``qvel`` and ``xmat``."""
        return self._constants


#: Rim or ground speed above which a wheel counts as moving in the slip statistics [m/s].
MOVING_SPEED = 0.05


@njit(cache=True)
def slip_into(qvel, xmat, qvel_adr, xmat_adr, wheel_robot, rim_scale, pz, py, out, sums, abs_sums, counts, integrate):
    """Slip ratios of the team's wheels into ``out`` (compiled; ``slip_ratio`` of the rim and ground speeds
    of ``TeamSlipGauge.rim_ground``), and, with ``integrate``, the running statistics of the moving wheels."""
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
