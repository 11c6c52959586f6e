"""Settings of the planar world's physics and noise."""

from __future__ import annotations

import math
from dataclasses import dataclass

from models.specs import BOX, PUSH
from sqkf.errors import ConfigError
from tasks.planar.physics import SUPPORTS

#: What the box does when a sub-step would overlap an obstacle or a wall (``PlanarConfig.obstacle_contact``).
OBSTACLE_CONTACTS = ("stop", "slide")


@dataclass(frozen=True)
class PlanarConfig:
    """Physics and noise settings of :class:`~tasks.planar.world.PlanarWorld`.

    The box's mass and friction default to the MuJoCo box model's (``models.specs.BOX``: 12 kg, μ = 0.4) and
    each robot kind's push to the push measured on the MuJoCo models (``models.specs.PUSH``: 78.3 N for the
    3-AT, 32.2 N for the 3-DX), read from there rather than copied. With these defaults friction holds
    F_max = 0.4 · 12 kg · 9.81 m/s² = 47.1 N and, on the box's four corner contacts, τ_max = 34.0 N·m
    (ρ̄ = 0.721 m, the half diagonal). Per 1 s decision step from rest (measured with
    ``python -m analysis.tools.world_agreement``, whose table compares each case with the MuJoCo world):

    - a Pioneer 3-DX alone does not move the box; the 3-AT alone does: 0.27 m from a short face, 0.30 m
      (turning 10°) from an off-centre long-face location;
    - the two 3-DX on one long face move it 0.15 m, the 3-AT with a 3-DX 0.32–0.54 m;
    - all three up to 0.58 m.

    8 of the 120 conflict-free joint actions leave the box still (pushes that cancel).

    Attributes:
        push_force_p3at: Push of a Pioneer 3-AT along the face normal [N].
        push_force_p3dx: Push of a Pioneer 3-DX along the face normal [N].
        box_mass: Box mass m [kg].
        box_friction: Coulomb coefficient μ between box and floor.
        box_support: How the floor's pressure spreads under the box, which sets its friction moment
            (:func:`~tasks.planar.physics.friction_limits`): "corners" (the default, as the MuJoCo box rests
            on its four corner contacts) or "uniform".
        sliding_speed: v_ref, box sliding speed per unit of load in excess of the limit surface [m/s].
        step_duration: Duration of one decision step [s].
        substeps: Sub-steps per decision step for contact detection near obstacles and walls.
        reward_noise_drift: μ_b, mean of the random-walk increment of b_t (paper eq. (4)).
        reward_noise_std: σ_w, standard deviation of the random-walk increment of b_t; 0 turns the
            reward noise off (with zero drift).
        reward_noise_reset: Restart b at 0 at each reset; otherwise b walks on across rounds.
        action_noise_probability: Chance per robot and step that its action is redrawn uniformly from the
            pushing locations the other robots do not take (a failed approach to the chosen location). The
            draw may return the chosen location: with three robots and six locations a robot's location
            changes with 3/4 of this probability. ``info["actions"]`` holds what was executed.
        push_force_noise_std: Relative standard deviation of each robot's push per step; the force is
            nominal · max(0, 1 + std · N(0, 1)).
        difference_rewards: Compute the difference rewards g(all) − g(all but i) by counterfactual steps;
            False leaves them NaN and saves their cost.
        robot_room: Let a robot push only where its body fits between the box, the obstacles and the walls;
            one without room pushes from another location, as the MuJoCo world's executor does
            (:mod:`tasks.planar.robot_room`; ``info["fell_back"]``). Off (the default) keeps the paper-like
            world, whose robots are points on the box's faces.
        obstacle_contact: What the box does at a sub-step that would overlap an obstacle or a wall:
            "stop" (the default) keeps it at its last free pose for the rest of the step; "slide" lets it
            slide along what it touches, the translation's part into the contact removed and the rotation
            dropped (:mod:`tasks.planar.contact`), as the MuJoCo box gets round an obstacle. Either way the
            step counts as a collision.
    """

    push_force_p3at: float = PUSH.push_force_3at
    push_force_p3dx: float = PUSH.push_force_3dx
    box_mass: float = BOX.mass
    box_friction: float = BOX.friction[0]
    box_support: str = "corners"
    sliding_speed: float = 0.4
    step_duration: float = 1.0
    substeps: int = 8
    reward_noise_drift: float = 0.0
    reward_noise_std: float = 0.0
    reward_noise_reset: bool = True
    action_noise_probability: float = 0.0
    push_force_noise_std: float = 0.0
    difference_rewards: bool = True
    robot_room: bool = False
    obstacle_contact: str = "stop"

    def __post_init__(self) -> None:
        for name in ("push_force_p3at", "push_force_p3dx", "box_mass", "box_friction", "sliding_speed",
                     "step_duration"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise ConfigError(f"{name} must be a finite number > 0, got {value!r}")
        for name in ("reward_noise_std", "push_force_noise_std"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
                raise ConfigError(f"{name} must be a finite number >= 0, got {value!r}")
        if not (isinstance(self.reward_noise_drift, (int, float)) and math.isfinite(self.reward_noise_drift)):
            raise ConfigError(f"reward_noise_drift must be a finite number, got {self.reward_noise_drift!r}")
        if not 0.0 <= self.action_noise_probability <= 1.0:
            raise ConfigError(
                f"action_noise_probability must lie in [0, 1], got {self.action_noise_probability!r}"
            )
        if self.box_support not in SUPPORTS:
            raise ConfigError(f"box_support must be one of {SUPPORTS}, got {self.box_support!r}")
        if not isinstance(self.robot_room, bool):
            raise ConfigError(f"robot_room must be true or false, got {self.robot_room!r}")
        if self.obstacle_contact not in OBSTACLE_CONTACTS:
            raise ConfigError(f"obstacle_contact must be one of {OBSTACLE_CONTACTS}, got {self.obstacle_contact!r}")
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, int) or self.substeps < 1:
            raise ConfigError(f"substeps must be an integer >= 1, got {self.substeps!r}")

    def push_force(self, kind: str) -> float:
        """The push of a robot of `kind` ("p3at" or "p3dx") [N]."""
        if kind == "p3at":
            return self.push_force_p3at
        if kind == "p3dx":
            return self.push_force_p3dx
        raise ConfigError(f"unknown robot kind {kind!r}; accepted kinds are ('p3at', 'p3dx')")

    @property
    def reward_noise(self) -> bool:
        """Whether the world adds the random-walk noise b_t to the reward."""
        return self.reward_noise_std > 0.0 or self.reward_noise_drift != 0.0
