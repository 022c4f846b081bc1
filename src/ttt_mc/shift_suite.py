"""``python -m ttt_mc.shift_suite sweep=SWEEP_FOLDER [shifts=first] [episodes=50 ...]``: every finished run of a
sweep under each test-time shift (:mod:`ttt_mc.experiments.shift_suite`), a Hydra app on
``conf/shift_suite.yaml``; the evaluation settings of ``conf/evaluate.yaml`` apply to every evaluation."""

from __future__ import annotations

import os
from collections.abc import Sequence

import hydra
from omegaconf import DictConfig

from ttt_mc._cli import run_command
from ttt_mc._paths import HYDRA_VERSION_BASE, config_dir
from ttt_mc.errors import exit_on

# the scene's own checks (an unknown shift value) raise ValueError: input the user can fix, as a missing file
USER_ERRORS = (ValueError, FileNotFoundError)


@hydra.main(config_path=str(config_dir()), config_name="shift_suite", version_base=HYDRA_VERSION_BASE)
def shift_suite_app(cfg: DictConfig) -> None:
    from ttt_mc.experiments.shift_suite import run_suite, suite_settings

    try:
        suite, evaluation = suite_settings(cfg)
        done, skipped = run_suite(suite.sweep, suite.shifts, suite.modes, evaluation)
    except USER_ERRORS as error:
        exit_on(error)
    print(f"shift suite of {suite.sweep}: {done} evaluations run, {skipped} already there")


def main(argv: Sequence[str] | None = None) -> None:
    """The command line (``argv``: default ``sys.argv[1:]``); MuJoCo renders headless (EGL) unless told."""
    os.environ.setdefault("MUJOCO_GL", "egl")  # before MuJoCo is first imported
    from ttt_mc._cli import compose_config
    from ttt_mc.evaluation.settings import evaluation_overrides
    from ttt_mc.experiments.shift_suite import suite_settings

    run_command(
        shift_suite_app,
        lambda overrides: suite_settings(compose_config("shift_suite", overrides)),
        argv,
        rewrite=evaluation_overrides,
    )


if __name__ == "__main__":
    main()
