"""``python -m ttt_mc task=franka_reach method=ttt``: train one method on one PixMC task (Hydra CLI).

``resume=RUN_FOLDER`` continues a run with the configuration saved in that folder; dotted overrides given
with it (``scale.iterations=300``) are applied on top, group choices (``task=...``) must match the saved run.
"""

from __future__ import annotations

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from ttt_mc._paths import config_dir
from ttt_mc.experiments.runner import prepare_sweep_run  # also registers the sweep resolvers

# hydra.run.dir: a resumed run writes into the folder it continues, a new run into runs/<task>_<method>_<time>.
OmegaConf.register_new_resolver("resume_or", lambda resume, default: default if resume is None else resume)


def resumed_config(cfg: DictConfig, overrides: list[str]) -> DictConfig:
    """The saved config of ``cfg.resume`` with the command line's dotted overrides applied."""
    from ttt_mc.training.run_dir import RunDir

    saved = RunDir(cfg.resume).load_config()
    dotted = []
    for override in overrides:
        key, _, value = override.lstrip("+~").partition("=")
        if key == "resume":
            continue
        if "." not in key:
            if key in saved and isinstance(saved[key], DictConfig) and saved[key].get("name") != value:
                raise ValueError(f"cannot resume {cfg.resume} with {key}={value}: it was run with {saved[key].name}")
            continue
        dotted.append(f"{key}={value}")
    merged = OmegaConf.merge(saved, OmegaConf.from_dotlist(dotted))
    merged.resume = cfg.resume
    return merged


@hydra.main(config_path=str(config_dir()), config_name="config", version_base=None)
def main(cfg: DictConfig) -> None:
    from ttt_mc.training import train  # heavy imports after Hydra has parsed the command line

    run_dir = HydraConfig.get().runtime.output_dir
    if cfg.resume:
        cfg, run_dir = resumed_config(cfg, list(HydraConfig.get().overrides.task)), cfg.resume
    elif HydraConfig.get().mode == RunMode.MULTIRUN:
        cfg = prepare_sweep_run(cfg, run_dir)
        if cfg is None:
            return  # this run of the grid finished earlier
    rows = train(cfg, run_dir)
    last = rows[-1] if rows else {}
    print(
        f"run folder: {run_dir}\n"
        f"frames={last.get('frames', 0)} success_rate={last.get('success_rate', 0.0):.3f} fps={last.get('fps', 0.0)}"
    )


if __name__ == "__main__":
    main()
