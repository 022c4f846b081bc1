"""``python -m ttt_mc.collect sweep=SWEEP_FOLDER [out=CSV]``: every run's metrics and evaluations in one tidy CSV
(:mod:`ttt_mc.experiments.collect`), a Hydra app on ``conf/collect.yaml``."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import hydra
from omegaconf import DictConfig

from ttt_mc._cli import run_command, run_typed, typed_settings
from ttt_mc._paths import HYDRA_VERSION_BASE, config_dir
from ttt_mc.experiments.collect import collect


@dataclass
class CollectSettings:
    """``conf/collect.yaml``: which sweep, and where its CSV goes (``None``: ``SWEEP/results.csv``)."""

    sweep: str
    out: str | None


def collect_sweep(settings: CollectSettings) -> None:
    print(collect(settings.sweep, settings.out))


@hydra.main(config_path=str(config_dir()), config_name="collect", version_base=HYDRA_VERSION_BASE)
def collect_app(cfg: DictConfig) -> None:
    run_typed(collect_sweep, cfg, CollectSettings)


def main(argv: Sequence[str] | None = None) -> None:
    """The command line (``argv``: default ``sys.argv[1:]``)."""
    run_command(collect_app, lambda arguments: typed_settings("collect", arguments, CollectSettings), argv)


if __name__ == "__main__":
    main()
