"""``python -m ttt_mc task=franka_reach method=ttt``: train one method on one PixMC task (Hydra CLI)."""

from __future__ import annotations

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from ttt_mc._paths import config_dir


@hydra.main(config_path=str(config_dir()), config_name="config", version_base=None)
def main(cfg: DictConfig) -> None:
    from ttt_mc.training import train  # heavy imports after Hydra has parsed the command line

    run_dir = HydraConfig.get().runtime.output_dir
    if cfg.resume:
        from ttt_mc.training.run_dir import RunDir

        saved = RunDir(cfg.resume).load_config()
        saved.resume = cfg.resume
        cfg, run_dir = saved, cfg.resume
    rows = train(cfg, run_dir)
    last = rows[-1] if rows else {}
    print(
        f"run folder: {run_dir}\n"
        f"frames={last.get('frames', 0)} success_rate={last.get('success_rate', 0.0):.3f} "
        f"fps={last.get('fps', 0.0)}"
    )


if __name__ == "__main__":
    main()
