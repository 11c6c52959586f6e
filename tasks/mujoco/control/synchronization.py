"""Synchronization: the robots start pushing together once all are in place, or after a timeout.

This stands in for the paper's synchronization server, but each robot still decides for itself: robot i
knows which robots are ready (docked at their faces, or keeping their place) and which have given up, as
they announce it, and it starts its push when it is ready and every robot still expected is ready too, or,
ready, when the decision step has lasted ``timeout`` seconds (a peer that neither docks nor says it gave up,
e.g. whose messages are lost, is not waited for forever). The timeout counts from the step's start, not from
the moment a robot is ready: a robot that keeps its place is ready at once and must not push alone while
its peers still approach.
"""

from __future__ import annotations

import math

import numpy as np

from sqkf.errors import ConfigError

__all__ = ["PushSynchronizer"]


class PushSynchronizer:
    """Per-robot start decisions of the push.

    Args:
        n_robots: Team size.
        timeout: Time from the step's start after which a ready robot stops waiting for its peers [s].
    """

    def __init__(self, n_robots: int, timeout: float = 150.0):
        if not (isinstance(n_robots, (int, np.integer)) and n_robots >= 1):
            raise ConfigError(f"n_robots must be an integer >= 1, got {n_robots!r}")
        if not (isinstance(timeout, (int, float)) and math.isfinite(timeout) and timeout >= 0.0):
            raise ConfigError(f"synchronization timeout must be a finite number >= 0 [s], got {timeout!r}")
        self.n = int(n_robots)
        self.timeout = float(timeout)
        self.reset()

    def reset(self) -> None:
        """A new decision step: nobody is ready or pushing."""
        self.started = np.zeros(self.n, dtype=bool)
        #: Per robot, whether it started because it timed out (rather than with everyone in place).
        self.timed_out = np.zeros(self.n, dtype=bool)

    def update(self, time: float, ready, gave_up) -> np.ndarray:
        """The robots that start pushing now.

        Args:
            time: Time since the decision step began [s].
            ready: (n,) bools: docked or keeping its place.
            gave_up: (n,) bools: will not dock this step (no longer waited for).

        Returns:
            (n,) bools, True for each robot whose push starts at this call.
        """
        ready, gave_up = np.asarray(ready, dtype=bool), np.asarray(gave_up, dtype=bool)
        if ready.shape != (self.n,) or gave_up.shape != (self.n,):
            raise ConfigError(f"ready and gave_up must have shape ({self.n},), got {ready.shape}, {gave_up.shape}")
        everyone = bool(np.all(ready | gave_up))
        start = ready & ~self.started & (everyone or time >= self.timeout)
        if not everyone:
            self.timed_out |= start
        self.started |= start
        return start
