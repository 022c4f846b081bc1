"""``python -m ttt_mc.shift_suite sweep=SWEEP_FOLDER [shifts=first] [episodes=50 ...]``: every finished run of a
sweep under each test-time shift (:mod:`ttt_mc.experiments.shift_suite`), a Hydra app on
``conf/shift_suite.yaml``; the evaluation settings of ``conf/evaluate.yaml`` apply to every evaluation."""

from __future__ import annotations

from ttt_mc._cli import hydra_command
from ttt_mc.evaluation.settings import USER_ERRORS, evaluation_overrides
from ttt_mc.experiments.shift_suite import ShiftSuiteSettings, run_suite


def run_and_print(settings: ShiftSuiteSettings) -> None:
    done, skipped = run_suite(settings.sweep, settings.shifts, settings.modes, settings.evaluation())
    print(f"shift suite of {settings.sweep}: {done} evaluations run, {skipped} already there")


main = hydra_command("shift_suite", ShiftSuiteSettings, run_and_print, USER_ERRORS, evaluation_overrides)


if __name__ == "__main__":
    main()
