"""The project's error for bad input: the command line prints its message as one line, without a traceback."""

from __future__ import annotations


class UserError(ValueError):
    """Input the user can fix (a config value, a file, a run folder); the message names it and what was expected."""


class ConfigError(UserError):
    """A config value that is missing, of the wrong type, out of range, or that does not fit the others."""
