"""``python -m ttt_mc.pretrain.visualize [heldout=true] [num_images=6] [out=mae_reconstruction.png]``: MAE
reconstructions of natural photographs as a PNG grid, a Hydra app on ``conf/visualize.yaml``."""

from __future__ import annotations

from dataclasses import dataclass

from ttt_mc._cli import hydra_command
from ttt_mc.errors import ConfigError
from ttt_mc.models import build_mae
from ttt_mc.pretrain.data import center_crops, heldout_crops, load_image_pool
from ttt_mc.pretrain.reconstruction import reconstruction_grid


@dataclass
class VisualizeSettings:
    """``conf/visualize.yaml``: which MAE, which photographs, how many, how masked, where the PNG goes."""

    encoder: str = "vit_tiny"
    checkpoint: str = "builtin"
    img_size: int = 64
    folder: str | None = None  # None: the bundled training photographs
    heldout: bool = False
    num_images: int = 6
    mask_ratio: float = 0.75
    seed: int = 0
    out: str = "mae_reconstruction.png"

    def __post_init__(self) -> None:
        if self.num_images < 1:
            raise ConfigError(f"num_images={self.num_images}: expected a positive number of images")
        if self.img_size < 1:
            raise ConfigError(f"img_size={self.img_size}: expected a positive image size in pixels")
        if not 0 <= self.mask_ratio < 1:
            raise ConfigError(f"mask_ratio={self.mask_ratio}: expected a number in [0, 1)")


def visualize(settings: VisualizeSettings) -> None:
    mae = build_mae(settings.encoder, settings.checkpoint, img_size=settings.img_size)
    if settings.heldout:
        images, source = heldout_crops(settings.img_size, settings.num_images), "held-out photos"
    else:
        pool = load_image_pool(settings.folder, settings.img_size)
        images = center_crops(pool, settings.img_size, settings.num_images)
        source = settings.folder or "training photos"
    title = f"{settings.encoder} {settings.checkpoint} @ {settings.img_size}px, mask {settings.mask_ratio}, {source}"
    path = reconstruction_grid(mae, images, settings.out, settings.mask_ratio, settings.seed, title=title)
    print(f"wrote {path}")


main = hydra_command("visualize", VisualizeSettings, visualize)


if __name__ == "__main__":
    main()
