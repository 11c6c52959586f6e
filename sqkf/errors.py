"""Typed errors raised on bad input. Each message says what was wrong and what is accepted."""


class SQKFError(Exception):
    """Base class of the project's input errors; the CLI prints these in one line and exits with 2."""


class ConfigError(SQKFError, ValueError):
    """A parameter or configuration value is outside what is accepted."""


class NoAvailableActionError(SQKFError, RuntimeError):
    """Δ_i turned empty: a robot has no action left after the robots before it chose."""


class QTableFileError(SQKFError, ValueError):
    """A Q-table file is corrupt, or its metadata does not match what the caller expects."""
