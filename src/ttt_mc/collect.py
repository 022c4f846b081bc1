"""``python -m ttt_mc.collect sweep=SWEEP_FOLDER [out=CSV]``: every run's metrics and evaluations in one tidy CSV
(:mod:`ttt_mc.experiments.collect`), a Hydra app on ``conf/collect.yaml``."""

from __future__ import annotations

from dataclasses import dataclass

from ttt_mc._cli import hydra_command
from ttt_mc.experiments.collect import collect


@dataclass
class CollectSettings:
    """``conf/collect.yaml``: which sweep, and where its CSV goes (``None``: ``SWEEP/results.csv``)."""

    sweep: str
    out: str | None


def collect_sweep(settings: CollectSettings) -> None:
    print(collect(settings.sweep, settings.out))


main = hydra_command("collect", CollectSettings, collect_sweep)


if __name__ == "__main__":
    main()
