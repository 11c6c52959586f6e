"""Build the world and the learner that a `TrainConfig` names (the one place config names meet APIs)."""

from __future__ import annotations

import numpy as np

from analysis.config import TrainConfig
from sqkf import make_learner
from sqkf.learner import Learner
from sqkf.spec import TaskSpec
from tasks.interface import DecisionWorld


def build_world(config: TrainConfig) -> DecisionWorld:
    """The world of `config.world`, built from the config's task definition and world settings."""
    if config.world == "planar":
        from tasks.planar import PlanarWorld

        return PlanarWorld(task=config.task, config=config.planar)
    raise AssertionError(f"TrainConfig validated an unknown world {config.world!r}")  # pragma: no cover


def learner_params(config: TrainConfig) -> dict[str, object]:
    """The learner keyword arguments of `config` (paper symbols: epsilon, mu, tau)."""
    params: dict[str, object] = {"epsilon": config.learning_rate, "mu": config.discount, "tau0": config.tau0,
                                 "tau_decay": config.tau_decay, "tau_min": config.tau_min}
    if config.learner == "sqkf":
        params.update(key_mode=config.key_mode, window=config.noise_window)
    elif config.learner == "independent_q_chang":
        params.update(sigma_w2=config.chang_sigma2)
    return params


def build_learner(config: TrainConfig, spec: TaskSpec, rng: np.random.Generator) -> Learner:
    return make_learner(config.learner, spec, rng, **learner_params(config))
