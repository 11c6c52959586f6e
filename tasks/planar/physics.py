"""Quasi-static planar box sliding: the ellipsoidal limit surface, closed-form motion and contact tests.

**Friction.** The box rests on the floor with Coulomb friction μ. The largest friction force it can hold is
F_max = μ·m·g [N]; the largest friction moment about its centre is τ_max = μ·m·g·ρ̄ [N·m], where ρ̄ is the
mean distance of the supporting pressure from the centre [m]: the half diagonal when the box rests on its
four bottom corners (``"corners"``, how MuJoCo's box–plane contact supports the MuJoCo world's box: four
contact points), or the mean distance of the footprint's points for a uniform pressure (``"uniform"``).

**Limit surface.** The pushers' net force F (box frame) and moment τ about the box centre form the load
L = sqrt((|F|/F_max)² + (τ/τ_max)²). Inside the ellipsoid (L ≤ 1) friction holds the box still. Beyond it
the box slides with the body twist normal to the ellipsoid, the usual ellipsoidal approximation of the
limit surface (Lee & Cutkosky 1991; Howe & Cutkosky 1996):

    v = k · F / F_max,   ω = k · (τ / τ_max) / ρ,   k = v_ref · (L − 1) / L,   ρ = τ_max / F_max,

so that |(v, ρ·ω)| = v_ref·(L − 1): the sliding speed grows with the load in excess of friction (a
viscous stand-in for the pushers' force–speed curve). The pushers stay at their box-frame locations, so
the body twist is constant over a decision step and the pose change has a closed form (:func:`integrate`).
"""

from __future__ import annotations

import math

#: Standard gravity [m/s²].
GRAVITY = 9.81


def mean_support_radius(half_length: float, half_width: float) -> float:
    """Mean distance ρ̄ of a uniform rectangle's points from its centre [m].

    Closed form for the rectangle [−a, a] × [−b, b] with d = sqrt(a² + b²):
    ρ̄ = (d + (b²/2a)·ln((a + d)/b) + (a²/2b)·ln((b + d)/a)) / 3.
    """
    a, b = half_length, half_width
    d = math.hypot(a, b)
    return (d + b * b / (2 * a) * math.log((a + d) / b) + a * a / (2 * b) * math.log((b + d) / a)) / 3.0


#: Pressure distributions under the box that :func:`friction_limits` accepts.
SUPPORTS = ("corners", "uniform")


def friction_limits(mass: float, friction: float, half_length: float, half_width: float,
                    support: str = "corners") -> tuple[float, float]:
    """(F_max [N], τ_max [N·m]) of a box of `mass` [kg] on a floor with Coulomb coefficient `friction`.

    Args:
        mass: Box mass [kg].
        friction: Coulomb coefficient μ.
        half_length: Half the box's extent along its x axis [m].
        half_width: Half the box's extent along its y axis [m].
        support: "corners" (ρ̄ = the half diagonal) or "uniform" (ρ̄ = :func:`mean_support_radius`).
    """
    f_max = friction * mass * GRAVITY
    if support == "corners":
        return f_max, f_max * math.hypot(half_length, half_width)
    if support == "uniform":
        return f_max, f_max * mean_support_radius(half_length, half_width)
    raise ValueError(f"unknown support {support!r}; accepted: {', '.join(SUPPORTS)}")


def body_twist(fx: float, fy: float, tau: float, f_max: float, tau_max: float,
               sliding_speed: float) -> tuple[float, float, float]:
    """Body-frame twist (vx [m/s], vy [m/s], ω [rad/s]) under the load (fx, fy [N], τ [N·m]).

    Zero while the load is inside the limit surface.
    """
    nf_x, nf_y, nt = fx / f_max, fy / f_max, tau / tau_max
    load = math.sqrt(nf_x * nf_x + nf_y * nf_y + nt * nt)
    if load <= 1.0:
        return 0.0, 0.0, 0.0
    k = sliding_speed * (load - 1.0) / load
    return k * nf_x, k * nf_y, k * nt * f_max / tau_max


def integrate(vx: float, vy: float, omega: float, duration: float) -> tuple[float, float, float]:
    """Pose change (dx, dy [m] in the start body frame, dψ [rad]) under a constant body twist.

    Exact for constant (vx, vy, ω): the box centre moves on a circular arc.
    """
    dpsi = omega * duration
    if abs(dpsi) < 1e-9:
        return vx * duration, vy * duration, dpsi
    sn, cs1 = math.sin(dpsi), 1.0 - math.cos(dpsi)
    return (vx * sn - vy * cs1) / omega, (vx * cs1 + vy * sn) / omega, dpsi


def box_hits_disc(x: float, y: float, c: float, s: float, a: float, b: float,
                  ox: float, oy: float, r: float) -> bool:
    """Whether the box overlaps the disc (ox, oy, r).

    The box has centre (x, y), cos and sin of its yaw c and s, and half extents a and b [m].
    """
    dx, dy = ox - x, oy - y
    bx, by = c * dx + s * dy, c * dy - s * dx
    ex = abs(bx) - a
    ey = abs(by) - b
    if ex < 0.0:
        ex = 0.0
    if ey < 0.0:
        ey = 0.0
    return ex * ex + ey * ey < r * r


def box_hits_walls(x: float, y: float, c: float, s: float, a: float, b: float, half_arena: float) -> bool:
    """Whether the box crosses a wall of the square arena [−half_arena, half_arena]²."""
    ac, as_ = abs(a * c), abs(a * s)
    bc, bs = abs(b * c), abs(b * s)
    ex, ey = ac + bs, as_ + bc  # half extents of the box's world-axis bounding box
    return x + ex > half_arena or x - ex < -half_arena or y + ey > half_arena or y - ey < -half_arena
