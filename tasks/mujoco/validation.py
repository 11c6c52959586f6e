"""Checks of the MuJoCo world's configuration fields: each raises one one-line ``ConfigError`` that names the
field and says what is accepted."""

from __future__ import annotations

import math

import numpy as np

from sqkf.errors import ConfigError

__all__ = ["check_number", "check_integer", "check_bool", "check_type"]


def _is_real(value) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


def check_number(name: str, value, low: float = -math.inf, high: float = math.inf, *, low_open: bool = False,
                 high_open: bool = False, unit: str = "") -> None:
    """``value`` must be a finite real number within [low, high] (or open at either end).

    Args:
        name: The field's name, for the message.
        value: The value to check.
        low: Lower bound (``-inf``: none).
        high: Upper bound (``inf``: none).
        low_open: Exclude ``low`` itself.
        high_open: Exclude ``high`` itself.
        unit: Unit for the message, e.g. " [s]".

    Raises:
        ConfigError: ``value`` is not a finite number within the bounds.
    """
    ok = _is_real(value) and math.isfinite(value)
    if ok:
        ok = (value > low if low_open else value >= low) and (value < high if high_open else value <= high)
    if not ok:
        raise ConfigError(f"{name} must be a finite number{_bounds(low, high, low_open, high_open)}{unit}, "
                          f"got {value!r}")


def check_integer(name: str, value, low: int = 0, unit: str = "") -> None:
    """``value`` must be an integer (not a bool) >= ``low``.

    Raises:
        ConfigError: it is not.
    """
    if not (isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_)) and value >= low):
        raise ConfigError(f"{name} must be an integer >= {low}{unit}, got {value!r}")


def check_bool(name: str, value) -> None:
    """``value`` must be True or False.

    Raises:
        ConfigError: it is not a bool.
    """
    if not isinstance(value, (bool, np.bool_)):
        raise ConfigError(f"{name} must be True or False, got {value!r}")


def check_type(name: str, value, kind: type, accepted: str) -> None:
    """``value`` must be an instance of ``kind``; ``accepted`` says what is accepted, for the message.

    Raises:
        ConfigError: it is not.
    """
    if not isinstance(value, kind):
        raise ConfigError(f"{name} must be {accepted}, got {type(value).__name__} {value!r}")


def _bounds(low, high, low_open, high_open) -> str:
    parts = []
    if math.isfinite(low):
        parts.append(f"{'>' if low_open else '>='} {low:g}")
    if math.isfinite(high):
        parts.append(f"{'<' if high_open else '<='} {high:g}")
    return (" " + " and ".join(parts)) if parts else ""
