"""``python -m ttt_mc.report sweep=SWEEP_FOLDER [out=docs/results.md]``: the results report (markdown and figures)
of a sweep (:mod:`ttt_mc.experiments.report`), a Hydra app on ``conf/report.yaml``."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import hydra
from omegaconf import DictConfig

from ttt_mc._cli import run_command, run_typed, typed_settings
from ttt_mc._paths import HYDRA_VERSION_BASE, config_dir
from ttt_mc.errors import ConfigError
from ttt_mc.experiments.report import write_report


@dataclass
class ReportSettings:
    """``conf/report.yaml``: which sweep, where the markdown goes, the bootstrap's resamples and seed."""

    sweep: str
    out: str
    reps: int
    seed: int

    def __post_init__(self) -> None:
        if self.reps < 1:
            raise ConfigError(f"reps={self.reps}: expected a positive number of bootstrap resamples")


def report(settings: ReportSettings) -> None:
    print(write_report(settings.sweep, settings.out, settings.reps, settings.seed))


@hydra.main(config_path=str(config_dir()), config_name="report", version_base=HYDRA_VERSION_BASE)
def report_app(cfg: DictConfig) -> None:
    run_typed(report, cfg, ReportSettings)


def main(argv: Sequence[str] | None = None) -> None:
    """The command line (``argv``: default ``sys.argv[1:]``)."""
    run_command(report_app, lambda arguments: typed_settings("report", arguments, ReportSettings), argv)


if __name__ == "__main__":
    main()
