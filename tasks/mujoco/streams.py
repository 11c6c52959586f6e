"""The random streams of one episode: one independent generator per random process.

At each episode start the task draws one fixed-size seed from the environment's random state (always the
same number of draws, whatever the configuration) and spawns one child per process named in ``STREAMS``
(``numpy.random.SeedSequence.spawn``). Each process draws from its own stream only, so an ablation of one
(an ideal instead of a lossy channel, a sensor switched off, no noise) changes nothing in the others: with
one seed, every configuration meets the same layouts and the same physics in the same order.

The physics and robots streams are ``numpy.random.RandomState`` objects (dm_control's ``variation``
distributions call ``randint``); the others are ``numpy.random.Generator`` objects, which draw normals
several times faster. The ``layout`` stream serves only a task without a ``tasks.layout.LayoutStream`` (a
task built without a layout seed); ``make_env`` gives every task one, derived from its integer seed.
"""

from __future__ import annotations

import numpy as np

__all__ = ["STREAMS", "episode_streams"]

#: The episode's random processes, in spawn order (append new ones at the end: the others keep their draws).
STREAMS = ("layout", "physics", "robots", "proprioception", "laser", "sonar", "comms", "odometry")
_LEGACY = frozenset({"physics", "robots"})  # called through dm_control's variation distributions


def episode_streams(random_state: np.random.RandomState) -> dict:
    """One independent stream per name in ``STREAMS``, seeded from four draws of ``random_state``."""
    entropy = random_state.randint(2**32, size=4, dtype=np.uint64).tolist()
    children = np.random.SeedSequence(entropy).spawn(len(STREAMS))
    return {name: np.random.RandomState(np.random.MT19937(seed)) if name in _LEGACY
            else np.random.Generator(np.random.PCG64(seed))
            for name, seed in zip(STREAMS, children)}
