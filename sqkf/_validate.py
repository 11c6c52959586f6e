"""Small argument checks shared by the learners and filters; each raises ConfigError with an exact message."""

from __future__ import annotations

from sqkf.errors import ConfigError


def open_unit(name: str, value: float) -> float:
    """Return `value` as a float if 0 < value < 1, else raise ConfigError naming the accepted range."""
    v = float(value)
    if not 0.0 < v < 1.0:
        raise ConfigError(f"{name} must lie in the open interval (0, 1), got {value!r}")
    return v


def positive(name: str, value: float) -> float:
    """Return `value` as a float if it is > 0, else raise ConfigError."""
    v = float(value)
    if not v > 0.0:
        raise ConfigError(f"{name} must be > 0, got {value!r}")
    return v


def non_negative(name: str, value: float) -> float:
    """Return `value` as a float if it is >= 0, else raise ConfigError."""
    v = float(value)
    if not v >= 0.0:
        raise ConfigError(f"{name} must be >= 0, got {value!r}")
    return v


def positive_int(name: str, value: int) -> int:
    """Return `value` as an int if it is an integer >= 1, else raise ConfigError."""
    if int(value) != value or int(value) < 1:
        raise ConfigError(f"{name} must be an integer >= 1, got {value!r}")
    return int(value)
