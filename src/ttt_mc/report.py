"""``python -m ttt_mc.report sweep=SWEEP_FOLDER [out=docs/results.md]``: the results report (markdown and figures)
of a sweep (:mod:`ttt_mc.experiments.report`), a Hydra app on ``conf/report.yaml``."""

from __future__ import annotations

from dataclasses import dataclass

from ttt_mc._cli import hydra_command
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


main = hydra_command("report", ReportSettings, report)


if __name__ == "__main__":
    main()
