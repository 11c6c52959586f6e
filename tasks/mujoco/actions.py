"""The robots' wheel commands: checked, then written into ``data.ctrl`` in one write.

An action is a sequence with one wheel-velocity command per robot, each of shape (2,) [rad/s] (a (n, 2) array
works too). Anything else (another count, another shape, a string, a non-finite value) raises ``ActionError``
before the physics advances, saying what is expected. Finite commands beyond the spec's bounds are clipped
by MuJoCo to the actuators' ``ctrlrange`` (the spec's bounds).
"""

from __future__ import annotations

import math

import numpy as np

from sqkf.errors import ConfigError

__all__ = ["ActionError", "WheelCommands"]


class ActionError(ConfigError):
    """An action that is not one finite (2,) wheel-velocity command per robot."""


class WheelCommands:
    """Checks the team's actions and writes them into the wheel actuators.

    Args:
        robots: The robots (``entities.Robot``), bound to the compiled model.
        n_actuators: Actuators in the compiled model.
    """

    def __init__(self, robots, n_actuators: int):
        self._robots = list(robots)
        self._n = len(self._robots)
        self._ctrl_ids = np.concatenate([rb.actuator_ids for rb in self._robots])
        # Per actuator, the index of its command in the joined actions.
        self._ctrl_map = np.concatenate([rb.wheel_command_index + 2 * i for i, rb in enumerate(self._robots)])
        self._all_actuators = np.array_equal(self._ctrl_ids, np.arange(n_actuators))  # ctrl in robot order
        self._zeros = np.zeros(2 * self._n)
        limits = ", ".join(f"{rb.name} |v| <= {rb.max_wheel_speed:.4g}" for rb in self._robots)
        self._expected = (f"expected a list of {self._n} wheel-velocity commands, one per robot, each a finite "
                          f"float array of shape (2,) [rad/s] (clipped to {limits})")

    def write(self, physics, action) -> None:
        """Check ``action`` and write it into ``physics.data.ctrl``.

        Raises:
            ActionError: the action is not one finite (2,) command per robot; nothing is written.
        """
        try:
            if isinstance(action, (str, bytes)) or len(action) != self._n or any(len(a) != 2 for a in action):
                raise TypeError
            flat = np.concatenate(action, dtype=float)
        except (TypeError, ValueError):
            raise ActionError(f"got {self._describe(action)}; {self._expected}") from None
        if flat.shape != self._zeros.shape:  # e.g. (2, 1) commands
            raise ActionError(f"got {self._describe(action)}; {self._expected}")
        if not all(map(math.isfinite, flat.tolist())):  # cheaper than numpy's on 6 numbers
            raise ActionError(f"got non-finite commands {flat.tolist()}; {self._expected}")
        ctrl = physics.data.ptr.ctrl
        if self._all_actuators:
            ctrl[:] = flat[self._ctrl_map]
        else:
            ctrl[self._ctrl_ids] = flat[self._ctrl_map]

    @staticmethod
    def _describe(action) -> str:
        if isinstance(action, (str, bytes)):
            return f"a string {action!r}"
        try:
            shapes = [np.shape(a) if not isinstance(a, (str, bytes)) else "a string" for a in action]
        except TypeError:
            return f"{type(action).__name__} {action!r}"
        return f"{len(shapes)} command(s) of shape(s) {shapes}"
