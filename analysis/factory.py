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
    if config.world == "mujoco":
        return build_mujoco_world(config.task, config.mujoco)
    raise AssertionError(f"TrainConfig validated an unknown world {config.world!r}")  # pragma: no cover


def build_mujoco_world(task, settings) -> DecisionWorld:
    """The decision-level MuJoCo world of a task definition and ``analysis.config.MujocoSettings``."""
    import dataclasses

    from tasks.mujoco.control.executor import ExecutorConfig
    from tasks.mujoco.decision_world import KEEP_TOLERANCE, MujocoDecisionWorld

    executor = dataclasses.replace(ExecutorConfig(keep_tolerance=KEEP_TOLERANCE), push_duration=settings.push_duration)
    return MujocoDecisionWorld(task=task, preset=settings.preset, state=settings.state,
                               wheel_friction=settings.wheel_friction or None, executor=executor)


def learner_params(config: TrainConfig) -> dict[str, object]:
    """The learner keyword arguments of `config` (paper symbols: epsilon, mu, tau)."""
    params: dict[str, object] = {"epsilon": config.learning_rate, "mu": config.discount, "tau0": config.tau0,
                                 "tau_decay": config.tau_decay, "tau_min": config.tau_min}
    if config.learner in ("sqkf", "sequential_q", "sqkf_credit"):
        params.update(bootstrap=config.bootstrap)
    if config.learner == "sqkf":
        params.update(key_mode=config.key_mode, window=config.noise_window)
        if config.kalman_keys:
            params.update(max_active_keys=config.kalman_keys)
    elif config.learner == "independent_q_chang":
        params.update(sigma_w2=config.chang_sigma2)
    return params


def build_learner(config: TrainConfig, spec: TaskSpec, rng: np.random.Generator) -> Learner:
    return make_learner(config.learner, spec, rng, **learner_params(config))
