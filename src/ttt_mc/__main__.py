"""``python -m ttt_mc task=franka_reach method=ttt``: train one method on one PixMC task (Hydra CLI).

``resume=RUN_FOLDER`` continues a run with the configuration saved in that folder; dotted overrides given
with it (``scale.iterations=300``) are applied on top, group choices (``task=...``) must match the saved run.

The command line is composed and validated before Hydra creates the run folder, so bad input (an unknown
name, a value of the wrong type or range, a missing or foreign checkpoint, a run that cannot fit in memory)
leaves nothing behind; it is reported as one ``error:`` line on stderr with exit status 2
(``HYDRA_FULL_ERROR=1`` shows the traceback instead).
"""

from __future__ import annotations

import sys

import hydra
from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig
from hydra.errors import HydraException, MissingConfigException
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from ttt_mc._openmp import bound_openmp_spin
from ttt_mc._paths import config_dir
from ttt_mc.errors import ConfigError, UserError, exit_on
from ttt_mc.experiments.runner import prepare_sweep_run  # also registers the sweep resolvers

RUN_GROUPS = ("task", "method", "encoder")  # a resumed run keeps its saved choice of these, whole


def resume_or(resume: str | None, default: str) -> str:
    """``hydra.run.dir``: a resumed run writes into the folder it continues, a new run into ``default``."""
    return default if resume is None else resume


def resumed_config(cfg: DictConfig, overrides: list[str]) -> DictConfig:
    """The saved config of ``cfg.resume`` with the command line's dotted overrides applied.

    A setting added to ttt_mc after the run was saved (outside the task, method and encoder groups, which the
    run's own choice decides) takes its default from ``cfg``, the behaviour the run had, so older run folders
    stay resumable."""
    from ttt_mc.training.config import saved_run_config

    saved = saved_run_config(cfg.resume)
    dotted = []
    for override in overrides:
        key, _, value = override.lstrip("+~").partition("=")
        if key == "resume":
            continue
        if "." not in key:
            if key in saved and isinstance(saved[key], DictConfig) and saved[key].get("name") != value:
                raise ConfigError(
                    f"{key}={value}: expected {saved[key].name}, the {key} of the run in resume={cfg.resume!r}"
                )
            continue
        dotted.append(f"{key}={value}")
    defaults = OmegaConf.masked_copy(cfg, [key for key in cfg if key not in RUN_GROUPS])
    merged = OmegaConf.merge(defaults, saved, OmegaConf.from_dotlist(dotted))
    merged.resume = cfg.resume
    return merged


def _one_line(error: BaseException) -> str:
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    if error.__cause__ is not None:
        lines += [line.strip() for line in str(error.__cause__).splitlines()[:1] if line.strip()]
    return " ".join(lines)


def compose_command_line(overrides: list[str]) -> DictConfig:
    """The config that ``python -m ttt_mc OVERRIDES`` trains with, composed as Hydra composes it."""
    job_overrides = [o for o in overrides if not o.lstrip("+~").startswith("hydra.")]
    try:
        with initialize_config_dir(str(config_dir()), version_base=None):
            cfg = compose("config", overrides=job_overrides)
    except MissingConfigException as error:
        if error.missing_cfg_file and "/" in error.missing_cfg_file and error.options:
            group, name = error.missing_cfg_file.rsplit("/", 1)
            raise ConfigError(f"{group}={name}: unknown {group}; expected one of {', '.join(error.options)}") from None
        raise ConfigError(_one_line(error)) from None
    except HydraException as error:
        raise ConfigError(_one_line(error)) from None
    return resumed_config(cfg, job_overrides) if cfg.resume else cfg


def check_command_line(arguments: list[str]) -> None:
    """Validate a plain run's configuration; flags (``--help``, ``--cfg``, ``-m``) are left to Hydra."""
    if any(argument.startswith("-") for argument in arguments):
        return
    from ttt_mc.training.config import validate_config

    validate_config(compose_command_line(arguments))


@hydra.main(config_path=str(config_dir()), config_name="config", version_base=None)
def train_app(cfg: DictConfig) -> None:
    from ttt_mc.training import TrainingInterrupted, train  # heavy imports after Hydra has parsed the command line
    from ttt_mc.training.config import validate_config

    run_dir = HydraConfig.get().runtime.output_dir
    try:
        if cfg.resume:
            cfg, run_dir = resumed_config(cfg, list(HydraConfig.get().overrides.task)), cfg.resume
        elif HydraConfig.get().mode == RunMode.MULTIRUN:
            cfg = prepare_sweep_run(cfg, run_dir)
            if cfg is None:
                return  # this run of the grid finished earlier
        rows = train(validate_config(cfg), run_dir)  # the typed config, read once
    except UserError as error:
        exit_on(error)
    except TrainingInterrupted as stopped:  # SIGINT/SIGTERM: checkpointed at the last finished iteration
        print(stopped, file=sys.stderr)
        sys.exit(stopped.exit_code)
    last = rows[-1] if rows else {}
    print(
        f"run folder: {run_dir}\n"
        f"frames={last.get('frames', 0)} success_rate={last.get('success_rate', 0.0):.3f} fps={last.get('fps', 0.0)}"
    )


def main() -> None:
    """The CLI: bound the OpenMP spin (:mod:`ttt_mc._openmp`, before anything imports torch), register the
    run-folder resolver, check the command line, then run the app."""
    bound_openmp_spin()
    OmegaConf.register_new_resolver("resume_or", resume_or, replace=True)
    try:
        check_command_line(sys.argv[1:])
    except UserError as error:
        exit_on(error)
    train_app()


if __name__ == "__main__":
    main()
