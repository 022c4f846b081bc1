"""What every command line shares: its config composed as Hydra composes it, and bad input as one line.

Each command (``ttt-mc``, ``ttt-mc-evaluate``, ``ttt-mc-report``, ...) is a Hydra app on its ``conf/`` file.
Before the app runs, :func:`run_command` composes the same command line with Hydra's compose API, so that an
unknown name or a value of the wrong type is reported as one ``error:`` line on stderr with exit status 2
(``HYDRA_FULL_ERROR=1`` shows the traceback) before Hydra writes anything; the app then runs on what that check
read. :func:`hydra_command` builds such a command from its config name, its settings dataclass and the function
that does its work.
"""

from __future__ import annotations

import functools
import re
import sys
from collections.abc import Callable, Sequence
from contextlib import nullcontext
from typing import TypeVar

import hydra
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.core.hydra_config import HydraConfig
from hydra.errors import HydraException, MissingConfigException
from hydra.types import RunMode
from omegaconf import DictConfig
from omegaconf.errors import ConfigKeyError, OmegaConfBaseException

from ttt_mc._paths import HYDRA_VERSION_BASE, config_dir
from ttt_mc.errors import ConfigError, UserError, exit_on
from ttt_mc.typed_config import typed_config

T = TypeVar("T")


def one_line(error: BaseException) -> str:
    """An error's message and the first line of its cause, joined on one line."""
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    if error.__cause__ is not None:
        lines += [line.strip() for line in str(error.__cause__).splitlines()[:1] if line.strip()]
    return " ".join(lines)


USER_ERRORS = (UserError, FileNotFoundError)  # what a command reports as one line: input the user can fix


def _unknown_key_error(cause: OmegaConfBaseException) -> ConfigError | None:
    """OmegaConf's error for an override of a key the config does not have, as one line; None for others."""
    if isinstance(cause, (ConfigKeyError, AttributeError)):
        parent = cause.parent_node
        known = [key for key in parent if key != "hydra"] if isinstance(parent, DictConfig) else []
        return ConfigError(f"{cause.full_key}: unknown setting; expected one of {', '.join(map(str, known))}")
    return None


def _composition_error(error: HydraException) -> ConfigError:
    """Hydra's multi-line composition error as one line naming the key (or group) and what was expected."""
    if isinstance(error, MissingConfigException) and error.missing_cfg_file and error.options:
        group, _, name = error.missing_cfg_file.rpartition("/")
        return ConfigError(f"{group}={name}: unknown {group}; expected one of {', '.join(error.options)}")
    cause = error.__cause__
    converted = _unknown_key_error(cause) if isinstance(cause, OmegaConfBaseException) else None
    return converted or ConfigError(one_line(error))


PLAIN_VALUE = re.compile(r"[\w./+:@%-]*")  # what Hydra reads as one bare value (no = , quotes, brackets, spaces)


def override(key: str, value: object) -> str:
    """``key=value`` as a command line to paste into a shell: quoted for Hydra where the value holds its syntax (a
    grid's run folder ``method=mvp,seed=0,...``), so the command runs as printed."""
    text = str(value)
    return f"{key}={text}" if PLAIN_VALUE.fullmatch(text) else f"\"{key}='{text}'\""


def job_overrides(overrides: Sequence[str]) -> list[str]:
    """The overrides of the job's config: all but Hydra's own (``hydra.run.dir=...``)."""
    return [o for o in overrides if not o.lstrip("+~").startswith("hydra.")]


def compose_config(config_name: str, overrides: Sequence[str]) -> DictConfig:
    """``conf/<config_name>.yaml`` with the command line's :func:`job_overrides`, as the app will see it; a
    :class:`ConfigError` for what Hydra cannot compose."""
    inside_an_app = GlobalHydra.instance().is_initialized()  # a running app on conf/ (evaluating the scripted task)
    context = (
        nullcontext() if inside_an_app else initialize_config_dir(str(config_dir()), version_base=HYDRA_VERSION_BASE)
    )
    try:
        with context:
            return compose(config_name, overrides=job_overrides(overrides))
    except HydraException as error:
        raise _composition_error(error) from None


def typed_settings(config_name: str, overrides: Sequence[str], schema: type[T]) -> T:
    """The command line's settings: :func:`~ttt_mc.typed_config.typed_config` of :func:`compose_config`, or a
    :class:`ConfigError`."""
    return typed_config(schema, compose_config(config_name, overrides))


def checked_for_this_job(checked: T | None) -> T | None:
    """What the early check read of the command line, where Hydra runs that command line as one job; None in a
    multirun (``hydra.mode=MULTIRUN``), whose jobs each compose their own."""
    return checked if HydraConfig.get().mode == RunMode.RUN else None


def run_command(
    app_for: Callable[[T | None], Callable[[], None]],
    check: Callable[[list[str]], T],
    argv: Sequence[str] | None = None,
    rewrite: Callable[[list[str]], list[str]] | None = None,
) -> None:
    """Read the command line with ``check`` (bad input: one ``error:`` line, exit 2), then run the Hydra app
    ``app_for(checked)``, ``checked`` being what ``check`` read: the app uses it (:func:`checked_for_this_job`)
    rather than read the same command line again.

    ``rewrite`` turns a command's short forms into Hydra overrides first. Flags (``--help``, ``--cfg``, ``-m``)
    are left to Hydra (``checked`` is None then). ``argv`` (default ``sys.argv[1:]``) replaces the process's
    arguments, so that a test can run a command in-process.
    """
    arguments = list(sys.argv[1:] if argv is None else argv)
    checked = None
    if not any(argument.startswith("-") for argument in arguments):
        try:
            arguments = rewrite(arguments) if rewrite is not None else arguments
            checked = check(arguments)
        except UserError as error:
            exit_on(error)
    sys.argv = [sys.argv[0], *arguments]
    app_for(checked)()


def hydra_command(
    config_name: str,
    schema: type[T],
    work: Callable[[T], object],
    user_errors: tuple[type[Exception], ...] = USER_ERRORS,
    rewrite: Callable[[list[str]], list[str]] | None = None,
) -> Callable[[Sequence[str] | None], None]:
    """The entry point ``main(argv=None)`` of the Hydra app on ``conf/<config_name>.yaml`` that runs ``work`` on
    the settings typed as ``schema``; ``user_errors`` are one ``error:`` line, ``rewrite`` is :func:`run_command`'s.

    The app wraps ``work``, and Hydra names the job after the module of the function it unwraps to (its
    ``__wrapped__``): each command's job, output folder and ``--help`` keep their module's name.
    """

    def app_for(checked: T | None) -> Callable[[], None]:
        @hydra.main(config_path=str(config_dir()), config_name=config_name, version_base=HYDRA_VERSION_BASE)
        @functools.wraps(work)
        def app(cfg: DictConfig) -> None:
            settings = checked_for_this_job(checked)
            try:
                work(typed_config(schema, cfg) if settings is None else settings)
            except user_errors as error:
                exit_on(error)

        return app

    def main(argv: Sequence[str] | None = None) -> None:
        """The command line (``argv``: default ``sys.argv[1:]``)."""
        run_command(app_for, lambda arguments: typed_settings(config_name, arguments, schema), argv, rewrite)

    return main
