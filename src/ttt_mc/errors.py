"""The project's error for bad input: the command line prints its message as one line, without a traceback."""

from __future__ import annotations

import os
import sys
from typing import NoReturn

USER_ERROR_STATUS = 2


class UserError(ValueError):
    """Input the user can fix (a config value, a file, a run folder); the message names it and what was expected."""


class ConfigError(UserError):
    """A config value that is missing, of the wrong type, out of range, or that does not fit the others."""


def exit_on(error: Exception) -> NoReturn:
    """A command line's end on bad input (a :class:`UserError`, or what a command counts as one): one ``error:``
    line on stderr, exit status 2 (``HYDRA_FULL_ERROR=1``: the traceback instead). Every command ends this way."""
    if os.environ.get("HYDRA_FULL_ERROR") == "1":
        raise error
    print(f"error: {error}", file=sys.stderr)
    sys.exit(USER_ERROR_STATUS)
