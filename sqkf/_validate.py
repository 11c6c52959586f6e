"""Small argument checks shared by the learners and filters; each raises ConfigError with an exact message.

Every check takes a real number only: a bool, a string, None or anything else that is not an int, a float
or a numpy number is refused (``float("0.5")`` would otherwise pass a string through), and so are NaN and
±inf (``inf > 0`` holds, but no rate, variance or temperature here may be infinite).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from sqkf.errors import ConfigError


def _real(name: str, value: Any, accepted: str) -> float:
    """`value` as a finite float, or ConfigError naming `accepted`."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigError(f"{name} must be a finite number, got {value!r} ({type(value).__name__}); "
                          f"accepted: {accepted}")
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(f"{name} must be finite, got {value!r}; accepted: {accepted}")
    return v


def open_unit(name: str, value: float) -> float:
    """Return `value` as a float if 0 < value < 1, else raise ConfigError naming the accepted range."""
    v = _real(name, value, "a number in the open interval (0, 1)")
    if not 0.0 < v < 1.0:
        raise ConfigError(f"{name} must lie in the open interval (0, 1), got {value!r}")
    return v


def positive(name: str, value: float) -> float:
    """Return `value` as a float if it is a finite number > 0, else raise ConfigError."""
    v = _real(name, value, "a number > 0")
    if not v > 0.0:
        raise ConfigError(f"{name} must be > 0, got {value!r}")
    return v


def non_negative(name: str, value: float) -> float:
    """Return `value` as a float if it is a finite number >= 0, else raise ConfigError."""
    v = _real(name, value, "a number >= 0")
    if not v >= 0.0:
        raise ConfigError(f"{name} must be >= 0, got {value!r}")
    return v


def positive_int(name: str, value: int) -> int:
    """Return `value` as an int if it is an integer >= 1 (an integral float such as 3.0 counts), else raise
    ConfigError."""
    v = _real(name, value, "an integer >= 1")
    if not v.is_integer() or v < 1:
        raise ConfigError(f"{name} must be an integer >= 1, got {value!r}")
    return int(value)
