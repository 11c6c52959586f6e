"""One nested dataclass holds a training run's whole configuration.

:class:`TrainConfig` holds the run (world, learner, budget, learning parameters) and, nested, the task
definition (:class:`~tasks.box_task.BoxPushingTask`, with its reward weights), the planar world's
physics and noise (:class:`~tasks.planar.config.PlanarConfig`): box mass and friction, push forces,
obstacle counts, reward weights, noise; and the MuJoCo world's settings (:class:`MujocoSettings`: noise
preset, state source, wheel friction, push duration). ``config.json`` records all of it, and ``--resume`` and
``compare`` compare all of it.

A field's ``--help`` text is its docstring: the string literal right below a TrainConfig field, and the
``Attributes:`` entry of the nested classes' docstrings, so the docs cannot drift from the code. Nested
fields have dotted names (``task.goal_radius``, ``task.reward_weights.time``, ``planar.box_mass``,
``mujoco.state``), which are the flags (``--task.goal-radius``) and the TOML tables (``[task]``,
``[task.reward_weights]``, ``[planar]``, ``[mujoco]``). Configs come from a TOML or JSON file
(``--config``) and from flags; flags win. Unknown keys, wrong types and out-of-range values raise
`ConfigError` with one line saying what is accepted.
"""

from __future__ import annotations

import ast
import dataclasses
import functools
import inspect
import json
import textwrap
import tomllib
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import Any

from sqkf.errors import ConfigError
from tasks.box_task import BoxPushingTask
from tasks.planar.config import PlanarConfig

WORLDS = ("planar", "mujoco")
"""Worlds that `sqkf train` can train in: the planar world, and the MuJoCo world for short fine-tuning."""

STATE_SOURCES = ("privileged", "sensed", "perceived")
"""World-state sources of the MuJoCo world (``tasks.mujoco.state_sources.STATE_SOURCES``; a test keeps
them equal, this copy keeps the config free of MuJoCo imports)."""

NOISE_PRESETS = ("perfect", "realistic", "noisy")
"""Sensor noise presets of the MuJoCo world (``tasks.mujoco.preset_names()``; a test keeps them equal)."""


@dataclass(frozen=True)
class MujocoSettings:
    """The MuJoCo world's settings (used with ``world = "mujoco"``).

    Attributes:
        preset: Sensor noise preset: perfect, realistic or noisy.
        state: World-state source: privileged (ground truth, ground-truth localization) or sensed (laser
            scans and dead reckoning; obstacles unknown until a robot sensed them within 1.5 m).
        wheel_friction: Fixed wheel-floor friction; 0 keeps the randomized range (0.7 to 1.0).
        push_duration: How long the robots push in each decision step [s].
    """

    preset: str = "realistic"
    state: str = "privileged"
    wheel_friction: float = 0.0
    push_duration: float = 4.0

    def __post_init__(self) -> None:
        _check_types(self)
        if self.preset not in NOISE_PRESETS:
            raise ConfigError(f"unknown noise preset {self.preset!r}; accepted: {', '.join(NOISE_PRESETS)}")
        if self.state not in STATE_SOURCES:
            raise ConfigError(f"unknown state source {self.state!r}; accepted: {', '.join(STATE_SOURCES)}")
        if not 0.0 <= self.wheel_friction < 10.0:
            raise ConfigError(f"wheel_friction must be 0 (randomized) or in (0, 10), got {self.wheel_friction}")
        if not 0.0 < self.push_duration <= 60.0:
            raise ConfigError(f"push_duration must lie in (0, 60] s, got {self.push_duration}")

KEY_MODES = ("state", "state_action", "index")
"""Kalman filter keys of sqkf (``index``: beyond the paper, `sqkf.index_filter`)."""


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
    """Run seed: robot order, exploration and noise from one generator; layouts from their own stream."""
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
    """Kalman filter key for sqkf: state (the paper's), state_action (key = (s, a_i)) or index (beyond the paper:
    key = robot i's Q-table index (s, a^1..a^i), observation noise estimated online; sqkf/index_filter.py)."""
    noise_window: int = 250
    """Window n (> 200) of the online noise estimator (paper III.C)."""
    kalman_keys: int = 0
    """sqkf only, beyond the paper: keep the Kalman covariance of at most this many keys per filter, the least
    recently observed key leaving with its estimate and variance (an approximation, for the state_action key's
    speed); 0: every key, the exact filter. Refused for other learners and the index key; ``sqkf compare``
    applies it to its sqkf[state] and sqkf[state_action] variants only."""
    chang_sigma2: float = 0.1
    """Fixed noise variance sigma_w^2 of the Chang et al. (2003) filter (independent_q_chang), > 0."""
    init_qtables: str = ""
    """Run directory (or qtables.npz) whose learner state starts this run, to fine-tune planar-trained tables
    in the MuJoCo world; empty: tables start at zero."""
    checkpoint_every: int = 500
    """Rounds between atomic checkpoints (0 checkpoints only at the end)."""
    trace_steps: int = 2000
    """Decision steps at the end of the run whose global, estimated and difference rewards are kept."""
    bootstrap: str = "reachable"
    """Max of eq. (2) for the sequential learners: reachable (over the index tuples Delta allows; our reading of
    the paper) or all_tuples (the max as printed, over every tuple including unreachable ones)."""
    eval_every: int = 500
    """Rounds between evaluations of greedy and threshold-keep play on fixed unseen layouts (planar world;
    0: none). Written to evaluation.csv; training is the same with or without it."""
    eval_layouts: int = 100
    """Evaluation layouts per policy and evaluation, >= 1."""
    task: BoxPushingTask = field(default_factory=BoxPushingTask)
    """The task definition shared by both worlds (arena, box, goal, obstacles, round rules, reward weights)."""
    planar: PlanarConfig = field(default_factory=PlanarConfig)
    """The planar world's physics and noise (box mass and friction, push forces, reward and action noise)."""
    mujoco: MujocoSettings = field(default_factory=MujocoSettings)
    """The MuJoCo world's noise preset, state source, wheel friction and push duration."""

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
        if self.kalman_keys < 0:
            raise ConfigError(f"kalman_keys must be >= 0 (0: every key, the exact filter), got {self.kalman_keys}")
        if self.kalman_keys and self.key_mode == "index" and self.learner == "sqkf":
            raise ConfigError("kalman_keys applies to the state and state_action keys' exact filter; with key_mode "
                              f"index leave it at 0, got {self.kalman_keys}")
        if self.kalman_keys and self.learner != "sqkf":
            raise ConfigError(f"kalman_keys applies to sqkf's exact filter (key_mode state or state_action); "
                              f"learner {self.learner} has none, leave it at 0, got {self.kalman_keys}")
        if self.chang_sigma2 <= 0:
            raise ConfigError(f"chang_sigma2 must be > 0, got {self.chang_sigma2}")
        if self.checkpoint_every < 0 or self.trace_steps < 0:
            raise ConfigError("checkpoint_every and trace_steps must be >= 0")
        from sqkf.sequential import BOOTSTRAPS

        if self.bootstrap not in BOOTSTRAPS:
            raise ConfigError(f"unknown bootstrap {self.bootstrap!r}; accepted: {', '.join(BOOTSTRAPS)}")
        if self.eval_every < 0:
            raise ConfigError(f"eval_every must be >= 0 (0: no evaluation), got {self.eval_every}")
        if self.eval_layouts < 1:
            raise ConfigError(f"eval_layouts must be >= 1, got {self.eval_layouts}")

    def to_dict(self) -> dict[str, Any]:
        """The whole config as nested dicts (what ``config.json`` records)."""
        return dataclasses.asdict(self)

    def flat(self) -> dict[str, Any]:
        """Every leaf field by its dotted name, e.g. ``{"planar.box_mass": 12.0, ...}``."""
        return flatten(self)

    @property
    def variant(self) -> str:
        """Short label of the learner variant (sqkf runs carry their key mode)."""
        if self.learner != "sqkf":
            return self.learner
        return f"sqkf[{self.key_mode},keys{self.kalman_keys}]" if self.kalman_keys else f"sqkf[{self.key_mode}]"



_SCALARS = {"int": int, "float": float, "str": str, "bool": bool}


def _check_types(config: Any) -> None:
    for f in fields(config):
        value = getattr(config, f.name)
        if f.type not in _SCALARS:
            default = _default(f)
            if not isinstance(value, type(default)):
                raise ConfigError(f"{f.name} must be a {type(default).__name__}, got {type(value).__name__}")
            continue
        expected = _SCALARS[f.type]
        if expected is float and isinstance(value, int) and not isinstance(value, bool):
            object.__setattr__(config, f.name, float(value))
            continue
        if not isinstance(value, expected) or (expected is int and isinstance(value, bool)):
            raise ConfigError(f"{f.name} must be of type {f.type}, got {value!r}")


def _default(f: dataclasses.Field) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    return f.default_factory()  # type: ignore[misc]


@functools.cache
def field_docs(cls: type = TrainConfig) -> dict[str, str]:
    """The docs of a dataclass's fields: the string literal below each field, else its ``Attributes:`` entry."""
    docs = _attribute_docs(cls)
    tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    body = tree.body[0].body  # type: ignore[attr-defined]
    for node, nxt in zip(body, body[1:]):
        if (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
                and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant)
                and isinstance(nxt.value.value, str)):
            docs[node.target.id] = " ".join(nxt.value.value.split())
    return docs


def _attribute_docs(cls: type) -> dict[str, str]:
    """The entries of the Google-style ``Attributes:`` section of a class docstring."""
    lines = inspect.cleandoc(cls.__doc__ or "").splitlines()
    docs: dict[str, str] = {}
    if "Attributes:" not in lines:
        return docs
    names = {f.name for f in fields(cls)}
    current = None
    for line in lines[lines.index("Attributes:") + 1:]:
        if line.strip() and not line.startswith(" "):
            break  # the next section
        head, _, rest = line.strip().partition(": ")
        if line.startswith("    ") and not line.startswith("     ") and head in names:
            current = head
            docs[current] = rest.strip()
        elif current and line.strip():
            docs[current] += " " + line.strip()
    return docs


@dataclass(frozen=True)
class Leaf:
    """One leaf field of the nested config.

    Attributes:
        name: Dotted name, e.g. ``task.reward_weights.time``.
        default: Its default value.
        doc: Its docstring.
    """

    name: str
    default: Any
    doc: str


def leaves(cls: type = TrainConfig, prefix: str = "") -> list[Leaf]:
    """Every leaf field of the nested config, in field order (the flags of ``sqkf train``)."""
    out: list[Leaf] = []
    docs = field_docs(cls)
    for f in fields(cls):
        default = _default(f)
        if is_dataclass(default):
            out.extend(leaves(type(default), f"{prefix}{f.name}."))
        else:
            out.append(Leaf(prefix + f.name, default, docs.get(f.name, "")))
    return out


def flatten(config: Any, prefix: str = "") -> dict[str, Any]:
    """Every leaf value of a nested dataclass by its dotted name."""
    out: dict[str, Any] = {}
    for f in fields(config):
        value = getattr(config, f.name)
        if is_dataclass(value):
            out.update(flatten(value, f"{prefix}{f.name}."))
        else:
            out[prefix + f.name] = value
    return out


def differences(saved: TrainConfig, given: TrainConfig) -> str:
    """The fields in which two configs differ, as ``name (saved a, given b), ...``; empty when equal."""
    a, b = flatten(saved), flatten(given)
    return ", ".join(f"{k} (saved {a[k]!r}, given {b[k]!r})" for k in a if a[k] != b[k])


def _build(cls: type, data: Any, prefix: str, source: str) -> Any:
    """An instance of dataclass `cls` from nested dicts, with every key and type checked."""
    where = prefix.rstrip(".") or "the config"
    if not isinstance(data, dict):
        raise ConfigError(f"{where} in {source} must be a table of fields, got {data!r}")
    by_name = {f.name: f for f in fields(cls)}
    unknown = sorted(set(data) - set(by_name))
    if unknown:
        raise ConfigError(f"unknown config key(s) {', '.join(prefix + k for k in unknown)} in {source}; "
                          "accepted: " + ", ".join(prefix + k for k in by_name))
    kwargs = {}
    for name, value in data.items():
        default = _default(by_name[name])
        kwargs[name] = _value(default, value, prefix + name, source)
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        if not prefix:
            raise
        raise ConfigError(f"{where}: {exc}") from None


def _value(default: Any, value: Any, name: str, source: str) -> Any:
    """`value` converted to the type of `default`, or a ConfigError naming the field."""
    if is_dataclass(default):
        return value if isinstance(value, type(default)) else _build(type(default), value, name + ".", source)
    if isinstance(default, tuple):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{name} must be a list, got {value!r}")
        element = type(default[0]) if default else None
        return tuple(_scalar(element, v, name) if element else v for v in value)
    return _scalar(type(default), value, name)


def _scalar(kind: type, value: Any, name: str) -> Any:
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if not isinstance(value, kind) or (kind in (int, float) and isinstance(value, bool)):
        raise ConfigError(f"{name} must be of type {kind.__name__}, got {value!r}")
    return value


def config_from_dict(data: dict[str, Any], source: str = "the config") -> TrainConfig:
    """A validated TrainConfig from nested dicts (a config file, ``config.json``)."""
    return _build(TrainConfig, data, "", source)


def load_config_file(path: str | Path) -> dict[str, Any]:
    """Read a TOML or JSON config file into nested dicts of fields; unknown keys are an error."""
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
    config_from_dict(data, source=str(path))  # checks keys, types and values now, naming the file
    return data


def merge(base: dict[str, Any], update: dict[str, Any]) -> dict[str, Any]:
    """Nested dicts `base` with the values of `update` put in, table by table."""
    out = dict(base)
    for key, value in update.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value)
        else:
            out[key] = value
    return out


def make_config(file_values: dict[str, Any] | None = None, **overrides: Any) -> TrainConfig:
    """A validated config from nested file values, overridden by the flags that were given.

    Flags may name nested fields with dotted names (``**{"planar.box_mass": 15.0}``); None means not given.
    """
    values = dict(file_values or {})
    for name, value in overrides.items():
        if value is None:
            continue
        *tables, leaf = name.split(".")
        nested: dict[str, Any] = {leaf: value}
        for table in reversed(tables):
            nested = {table: nested}
        values = merge(values, nested)
    return config_from_dict(values, source="flags")
