"""``python -m ttt_mc.pretrain``: MAE pre-training from the Hydra config ``conf/pretrain.yaml``."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import OmegaConf

from ttt_mc._cli import hydra_command
from ttt_mc.errors import ConfigError
from ttt_mc.models import build_mae_with_info, save_mae_checkpoint
from ttt_mc.models.encoder_config import EncoderConfig
from ttt_mc.pretrain.data import heldout_crops, load_image_pool
from ttt_mc.pretrain.train import PretrainSettings, pretrain
from ttt_mc.typed_config import count, one_of

EXPORT_DTYPES = {"float32": torch.float32, "float16": torch.float16, "bfloat16": torch.bfloat16}


@dataclass(kw_only=True)
class PretrainEncoderConfig(EncoderConfig):
    """``encoder``: the ViT size, its starting checkpoint and the pre-training resolution."""

    img_size: int = count()


@dataclass(kw_only=True)
class DataConfig:
    """``data``: the image folder (null: the bundled photographs), foolbox's ImageNet samples, Debian's desktop
    photographs, or the task's own wrist frames (``task``: their number and whether MAE's crops apply)."""

    folder: str | None
    imagenet_samples: bool
    desktop_photos: bool
    task: str | None
    task_frames: int = count()
    task_crop: bool


@dataclass(kw_only=True)
class PretrainConfig:
    """``conf/pretrain.yaml``: one pre-training run."""

    encoder: PretrainEncoderConfig
    data: DataConfig
    train: PretrainSettings
    heldout_crops: int = count(minimum=0)
    out_dir: str | None
    resume: str | None
    export: str | None
    export_dtype: str = one_of(list(EXPORT_DTYPES))
    threads: int | None = count()
    device: str


def run(cfg: PretrainConfig, out_dir: Path) -> None:
    """Check what the types cannot, then pre-train and report; callable without Hydra (tests, notebooks:
    ``typed_config(PretrainConfig, cfg)``)."""
    data = cfg.data
    if data.task is None and not data.task_crop:
        raise ConfigError("data.task_crop=false trains on whole task frames: expected data.task=TASK with it")
    settings = replace(cfg.train, crop=data.task_crop)
    if cfg.threads is not None:
        torch.set_num_threads(int(cfg.threads))
    enc = cfg.encoder
    sizes = sorted({size for size, _ in settings.resolutions or [(enc.img_size, 0)]})
    pool = load_image_pool(
        data.folder,
        max(sizes),
        imagenet_samples=bool(data.imagenet_samples),
        desktop_photos=bool(data.desktop_photos),
        task=data.task,
        task_frames=data.task_frames,
        seed=settings.seed,
    )
    heldout = {size: heldout_crops(size, cfg.heldout_crops) for size in sizes} if cfg.heldout_crops else None
    mae, info = build_mae_with_info(enc.name, enc.checkpoint, img_size=enc.img_size)
    mae = mae.to(cfg.device)
    if info is not None:
        print(f"initialised from {info.path} ({info.format} format, decoder: {info.has_decoder})")
    config = OmegaConf.to_container(OmegaConf.structured(cfg))
    result = pretrain(mae, pool, settings, out_dir, resume=cfg.resume, extra={"config": config}, heldout=heldout)
    if result.losses:
        print(f"loss: first step {result.losses[0]:.4f}, last step {result.losses[-1]:.4f}")
    print(f"checkpoint: {result.checkpoint}")
    print(f"throughput: {result.imgs_per_s:.1f} img/s (batch {settings.batch_size}, {len(pool)} source images)")
    if cfg.export is not None:
        meta = {"encoder": enc.name, "img_size": enc.img_size, "steps": settings.steps, "config": config}
        path = save_mae_checkpoint(cfg.export, mae, dtype=EXPORT_DTYPES[cfg.export_dtype], meta=meta)
        print(f"exported: {path} ({path.stat().st_size / 2**20:.1f} MiB)")


def run_in_output_folder(cfg: PretrainConfig) -> None:
    """:func:`run` into ``cfg.out_dir``, by default the output folder Hydra made for this job."""
    run(cfg, Path(cfg.out_dir) if cfg.out_dir is not None else Path(HydraConfig.get().runtime.output_dir))


main = hydra_command("pretrain", PretrainConfig, run_in_output_folder)


if __name__ == "__main__":
    main()
