"""The small interface types that a decision-level world hands to a learner.

`tasks/` may import this module (and only this kind of small type) from `sqkf`; nothing here knows about any
world.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from sqkf.errors import ConfigError


@dataclass(frozen=True)
class TaskSpec:
    """What a decision-level world tells a learner about itself.

    Attributes:
        n_states: Number of discrete world states |S|.
        action_sets: Λ_i for each robot, in the world's robot order (robot i is index i). Actions are
            small non-negative integers (for box pushing: pushing locations 0..5).
        omega: Ω, the actions that two or more robots may take at once. Empty by default: no two robots may
            take the same pushing location.
        robot_names: One name per robot, for logs and Q-table files.
        state_encoding: Name of the state encoding, recorded in Q-table files.
        state_encoding_version: Version of the state encoding, recorded in Q-table files.
    """

    n_states: int
    action_sets: tuple[tuple[int, ...], ...]
    omega: frozenset[int] = field(default_factory=frozenset)
    robot_names: tuple[str, ...] = ()
    state_encoding: str = "unnamed"
    state_encoding_version: int = 0

    def __post_init__(self) -> None:
        if self.n_states < 1:
            raise ConfigError(f"n_states must be >= 1, got {self.n_states}")
        if len(self.action_sets) < 1:
            raise ConfigError("action_sets must hold one action set per robot, got none")
        for i, actions in enumerate(self.action_sets):
            if len(actions) == 0:
                raise ConfigError(f"action set of robot {i} is empty; each robot needs at least one action")
            if len(set(actions)) != len(actions) or any(int(a) < 0 for a in actions):
                raise ConfigError(
                    f"action set of robot {i} must hold distinct non-negative integers, got {actions}"
                )
        names = self.robot_names or tuple(f"robot{i}" for i in range(len(self.action_sets)))
        if len(names) != len(self.action_sets):
            raise ConfigError(
                f"robot_names has {len(names)} names for {len(self.action_sets)} action sets"
            )
        object.__setattr__(self, "robot_names", tuple(names))
        object.__setattr__(self, "omega", frozenset(int(a) for a in self.omega))
        object.__setattr__(self, "action_sets", tuple(tuple(int(a) for a in s) for s in self.action_sets))

    @property
    def n_robots(self) -> int:
        return len(self.action_sets)

    @property
    def n_actions(self) -> int:
        """Size of the union of all action sets (the largest action id + 1)."""
        return 1 + max(max(s) for s in self.action_sets)
