"""One dataclass holds a training run's whole configuration.

Each field's docstring (the string literal right below it) is its ``--help`` text, so the docs cannot drift
from the code. Configs come from a TOML or JSON file (``--config``) and from flags; flags win. Unknown keys,
wrong types and out-of-range values raise `ConfigError` with one line saying what is accepted.
"""

from __future__ import annotations

import ast
import dataclasses
import functools
import inspect
import json
import textwrap
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from sqkf.errors import ConfigError

WORLDS = ("planar",)
"""Worlds that `sqkf train` can train in. The MuJoCo world is for deployment, not training."""

KEY_MODES = ("state", "state_action")


@dataclass(frozen=True)
class TrainConfig:
    """A training run: world, learner, budget, learning parameters and noise."""

    world: str = "planar"
    """World to train in (accepted: planar)."""
    learner: str = "sqkf"
    """Learner: sqkf, sequential_q, independent_q, independent_q_chang or team_q."""
    rounds: int = 10_000
    """Number of box-pushing rounds (the paper trained for 10,000)."""
    seed: int = 0
    """Seed of the run's one random generator (robot order, layouts, exploration, noise)."""
    learning_rate: float = 0.2
    """Learning rate epsilon of paper eq. (2), in (0, 1)."""
    discount: float = 0.9
    """Discount rate mu of paper eq. (2), in (0, 1)."""
    tau0: float = 0.99
    """Initial Boltzmann temperature tau (paper: 0.99), > 0."""
    tau_decay: float = 0.999
    """Factor applied to tau after every decision step (paper: 0.999), in (0, 1]."""
    tau_min: float = 0.01
    """Floor on tau that keeps Q/tau bounded, > 0."""
    key_mode: str = "state"
    """Kalman filter key for sqkf: state (the paper's) or state_action (key = (s, a_i))."""
    noise_window: int = 250
    """Window n (> 200) of the online noise estimator (paper III.C)."""
    chang_sigma2: float = 0.1
    """Fixed noise variance sigma_w^2 of the Chang et al. (2003) filter (independent_q_chang), > 0."""
    reward_noise_drift: float = 0.0
    """Drift mu of the random walk b_t added to the planar world's global reward (paper eq. 4)."""
    reward_noise_std: float = 0.0
    """Per-step standard deviation sigma_w of that random walk, >= 0 (0 turns the noise off)."""
    action_noise: float = 0.0
    """Probability that a robot's chosen pushing location is replaced by a random one, in [0, 1]."""
    reward_time: float = 0.1
    """Per-step time penalty w_time of the global reward, >= 0 (0 with reward_stall 0: the design's terms)."""
    reward_stall: float = 2.0
    """Penalty w_stall on the step where a stall ends the round, >= 0."""
    checkpoint_every: int = 500
    """Rounds between atomic checkpoints (0 checkpoints only at the end)."""
    trace_steps: int = 2000
    """Decision steps at the end of the run whose global, estimated and difference rewards are kept."""

    def __post_init__(self) -> None:
        _check_types(self)
        if self.world not in WORLDS:
            raise ConfigError(f"unknown world {self.world!r}; accepted: {', '.join(WORLDS)}")
        from sqkf import LEARNERS  # local: keeps config import cheap

        if self.learner not in LEARNERS:
            raise ConfigError(f"unknown learner {self.learner!r}; accepted: {', '.join(sorted(LEARNERS))}")
        if self.rounds < 1:
            raise ConfigError(f"rounds must be >= 1, got {self.rounds}")
        if self.seed < 0:
            raise ConfigError(f"seed must be >= 0, got {self.seed}")
        for name in ("learning_rate", "discount"):
            value = getattr(self, name)
            if not 0.0 < value < 1.0:
                raise ConfigError(f"{name} must lie in the open interval (0, 1), got {value}")
        if self.tau0 <= 0 or self.tau_min <= 0:
            raise ConfigError(f"tau0 and tau_min must be > 0, got {self.tau0} and {self.tau_min}")
        if not 0.0 < self.tau_decay <= 1.0:
            raise ConfigError(f"tau_decay must lie in (0, 1], got {self.tau_decay}")
        if self.key_mode not in KEY_MODES:
            raise ConfigError(f"unknown key_mode {self.key_mode!r}; accepted: {', '.join(KEY_MODES)}")
        if self.noise_window <= 200:
            raise ConfigError(f"noise_window must be > 200 (paper III.C), got {self.noise_window}")
        if self.chang_sigma2 <= 0:
            raise ConfigError(f"chang_sigma2 must be > 0, got {self.chang_sigma2}")
        if self.reward_noise_std < 0:
            raise ConfigError(f"reward_noise_std must be >= 0, got {self.reward_noise_std}")
        if not 0.0 <= self.action_noise <= 1.0:
            raise ConfigError(f"action_noise must lie in [0, 1], got {self.action_noise}")
        if self.reward_time < 0 or self.reward_stall < 0:
            raise ConfigError(f"reward_time and reward_stall must be >= 0, got {self.reward_time} and "
                              f"{self.reward_stall}")
        if self.checkpoint_every < 0 or self.trace_steps < 0:
            raise ConfigError("checkpoint_every and trace_steps must be >= 0")

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @property
    def variant(self) -> str:
        """Short label of the learner variant (sqkf runs carry their key mode)."""
        return f"{self.learner}[{self.key_mode}]" if self.learner == "sqkf" else self.learner


def _check_types(config: Any) -> None:
    for f in fields(config):
        value = getattr(config, f.name)
        expected = {"int": int, "float": float, "str": str, "bool": bool}[f.type]
        if expected is float and isinstance(value, int) and not isinstance(value, bool):
            object.__setattr__(config, f.name, float(value))
            continue
        if not isinstance(value, expected) or (expected is int and isinstance(value, bool)):
            raise ConfigError(f"{f.name} must be of type {f.type}, got {value!r}")


@functools.cache
def field_docs(cls: type = TrainConfig) -> dict[str, str]:
    """The docstring below each field of a dataclass, parsed from its source."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    body = tree.body[0].body  # type: ignore[attr-defined]
    docs: dict[str, str] = {}
    for node, nxt in zip(body, body[1:]):
        if (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
                and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant)
                and isinstance(nxt.value.value, str)):
            docs[node.target.id] = " ".join(nxt.value.value.split())
    return docs


def load_config_file(path: str | Path) -> dict[str, Any]:
    """Read a TOML or JSON config file into a dict of fields; unknown keys are an error."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config file {str(path)!r} does not exist")
    try:
        if path.suffix == ".toml":
            data = tomllib.loads(path.read_text())
        elif path.suffix == ".json":
            data = json.loads(path.read_text())
        else:
            raise ConfigError(f"config file {str(path)!r} must end in .toml or .json")
    except (tomllib.TOMLDecodeError, json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"config file {str(path)!r} is not valid: {exc}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"config file {str(path)!r} must hold a table of fields")
    check_keys(data, TrainConfig, source=str(path))
    return data


def check_keys(data: dict[str, Any], cls: type, source: str) -> None:
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ConfigError(f"unknown config key(s) {', '.join(unknown)} in {source}; accepted: "
                          + ", ".join(sorted(known)))


def make_config(file_values: dict[str, Any] | None = None, **overrides: Any) -> TrainConfig:
    """Build a validated config from file values, overridden by the flags that were given."""
    values = dict(file_values or {})
    values.update({k: v for k, v in overrides.items() if v is not None})
    check_keys(values, TrainConfig, source="flags")
    return TrainConfig(**values)
