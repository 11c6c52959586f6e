"""Learners by name, for the command line and Q-table files."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from sqkf.credit_filter import CreditSQKFLearner
from sqkf.errors import ConfigError
from sqkf.independent import ChangFilterQLearner, IndependentQLearner
from sqkf.learner import Learner
from sqkf.sequential import SequentialQLearner, SQKFLearner
from sqkf.spec import TaskSpec
from sqkf.team import TeamQLearner

#: name → factory(spec, rng, **params)
LEARNERS: dict[str, Callable[..., Learner]] = {
    cls.name: cls
    for cls in (SQKFLearner, SequentialQLearner, IndependentQLearner, ChangFilterQLearner, TeamQLearner,
                CreditSQKFLearner)
}


def make_learner(name: str, spec: TaskSpec, rng: np.random.Generator, **params: Any) -> Learner:
    """Build the learner registered under `name` with keyword parameters `params`.

    Raises:
        ConfigError: Unknown name or parameter.
    """
    try:
        factory = LEARNERS[name]
    except KeyError:
        raise ConfigError(f"unknown learner {name!r}; accepted: {sorted(LEARNERS)}") from None
    try:
        return factory(spec, rng, **params)
    except TypeError as exc:
        raise ConfigError(f"bad parameters for learner {name!r}: {exc}") from None
