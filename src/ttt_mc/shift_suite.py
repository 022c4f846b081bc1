"""``python -m ttt_mc.shift_suite sweep=SWEEP_FOLDER [shifts=first] [episodes=50 ...]``: every finished run of a
sweep under each test-time shift (:mod:`ttt_mc.experiments.shift_suite`), a Hydra app on
``conf/shift_suite.yaml``; the evaluation settings of ``conf/evaluate.yaml`` apply to every evaluation."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING

from ttt_mc._cli import hydra_command

if TYPE_CHECKING:
    from ttt_mc.experiments.shift_suite import ShiftSuiteSettings

# the scene's own checks (an unknown shift value) raise ValueError: input the user can fix, as a missing file
USER_ERRORS = (ValueError, FileNotFoundError)


def run_and_print(settings: ShiftSuiteSettings) -> None:
    from ttt_mc.experiments.shift_suite import run_suite

    done, skipped = run_suite(settings.sweep, settings.shifts, settings.modes, settings.evaluation())
    print(f"shift suite of {settings.sweep}: {done} evaluations run, {skipped} already there")


def main(argv: Sequence[str] | None = None) -> None:
    """The command line (``argv``: default ``sys.argv[1:]``); MuJoCo renders headless (EGL) unless told. The
    command is built here, not on import: its settings' module imports MuJoCo, which must see ``MUJOCO_GL``."""
    os.environ.setdefault("MUJOCO_GL", "egl")  # before MuJoCo is first imported
    from ttt_mc.evaluation.settings import evaluation_overrides
    from ttt_mc.experiments.shift_suite import ShiftSuiteSettings

    hydra_command("shift_suite", ShiftSuiteSettings, run_and_print, USER_ERRORS, evaluation_overrides)(argv)


if __name__ == "__main__":
    main()
