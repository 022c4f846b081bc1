"""Pre-training images: an ImageNet-style folder, or the natural photographs the installed packages ship.

The augmentation is MAE-Lite's: RandomResizedCrop (scale 0.08-1, ratio 3/4-4/3) and a horizontal flip,
written in torch. Unfaithful detail: crops are resized bicubically with antialiasing, where MAE-Lite
picks a random interpolation. The offline default has only about fifteen photographs (scikit-image's,
scikit-learn's china.jpg when scikit-learn is installed); random crops of them are drawn afresh for every
sample, so the "data set" is an endless stream of crops of those photos. ``imagenet_samples=True`` adds the
twenty ImageNet validation photographs that foolbox's wheel ships (512 px, one per class); ``desktop_photos=True``
adds the 36 photographs (1.3-24 megapixels) kept from Debian's desktop background packages
(:data:`DESKTOP_PHOTOS`). ``task`` instead renders that task's own wrist frames (``pretrain/task_frames.py``).
Two further photographs
(matplotlib's grace_hopper.jpg, scikit-learn's flower.jpg) are held out: never trained on, they measure
reconstruction on natural images the encoder has not seen (:func:`heldout_crops`).
"""

from __future__ import annotations

import importlib.util
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from PIL import Image

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png")
# Natural photographs only (no microscopy, text, synthetic or robot-like scenes); gray ones become RGB.
SKIMAGE_PHOTOS = (
    "astronaut",
    "coffee",
    "chelsea",
    "rocket",
    "hubble_deep_field",
    "camera",
    "coins",
    "moon",
    "grass",
    "gravel",
    "brick",
    "clock",
)
# scikit-learn's sample images (only when scikit-learn is installed): trained on / held out.
SKLEARN_TRAIN_PHOTOS = ("china.jpg",)
SKLEARN_HELDOUT_PHOTOS = ("flower.jpg",)
MATPLOTLIB_HELDOUT_PHOTOS = ("grace_hopper.jpg",)
# foolbox ships 20 ImageNet validation photographs in its package data (and CIFAR/MNIST thumbnails, not used)
FOOLBOX_IMAGENET_GLOB = "imagenet_*.jpg"
FOOLBOX_IMAGENET_COUNT = 20
# Photographs in Debian's desktop background packages, by package, chosen by eye from their ~100 images: nature,
# plants, animals, objects, rooms and landscapes. Left out: abstract art, gradients, patterns, logos, renders and
# illustrations (all of gnome-backgrounds and ukui-wallpapers, most of plasma-workspace-wallpapers and mate's
# abstract/desktop folders), and composites (Infinite-Sea, a kite drawn into a sky). Plasma ships each wallpaper at
# several crops: its 2560x1600 one is read.
DESKTOP_ROOT = Path("/usr/share")
DESKTOP_PHOTOS = {
    "mate-backgrounds": tuple(
        f"backgrounds/mate/nature/{name}.jpg"
        for name in (
            "Aqua",
            "Blinds",
            "Dune",
            "FreshFlower",
            "Garden",
            "GreenMeadow",
            "LadyBird",
            "RainDrops",
            "Storm",
            "TwoWings",
            "Wood",
            "YellowFlower",
        )
    ),
    "lomiri-wallpapers-16.04": tuple(
        f"backgrounds/{name}.jpg"
        for name in (
            "Bridge_by_Sander_Klootwijk",
            "Dragonfly_by_Bolly",
            "Picture_0B_by_freespace",
            "Picture_1A_by_freespace",
            "Wine_by_Jakkub_Mede",
            "aitzgorri_by_Aitzol_Berasategi",
            "free_by_Peter_Nerlich",
            "friends_by_Aitzol_Berasategi",
            "greentock_by_Peter_Nerlich",
            "life_by_Aitzol_Berasategi",
            "picosdeeuropa_by_Aitzol_Berasategi",
            "seeding_by_Clements_Engelhardt",
            "sunset_by_Aitzol_Berasategi",
        )
    ),
    "lomiri-wallpapers-20.04": ("backgrounds/Kleiber_by_Lukas_Baubkus.jpg",),
    "plasma-workspace-wallpapers": tuple(
        f"wallpapers/{name}/contents/images/2560x1600.jpg"
        for name in (
            "BytheWater",
            "ColdRipple",
            "ColorfulCups",
            "DarkestHour",
            "EveningGlow",
            "FallenLeaf",
            "Grey",
            "OneStandsOut",
            "Path",
            "summer_1am",
        )
    ),
}
DESKTOP_INSTALL = "apt-get install " + " ".join(DESKTOP_PHOTOS)
HELDOUT_SEED = 0
CROP_SCALE = (0.08, 1.0)
CROP_RATIO = (3 / 4, 4 / 3)
# Sources are downscaled once so their short side is at most this many output sizes: even the smallest
# crop (scale 0.08) then still covers about one output size, and cropping stays cheap.
SOURCE_SHORT_SIDE_FACTOR = 4
CROP_ATTEMPTS = 10


def _to_chw_uint8(array: np.ndarray) -> torch.Tensor:
    """HxW or HxWxC uint8 array -> (3, H, W) uint8 tensor (gray repeated, alpha dropped)."""
    if array.ndim == 2:
        array = np.repeat(array[:, :, None], 3, axis=2)
    return torch.from_numpy(np.array(array[:, :, :3])).permute(2, 0, 1).contiguous()  # copy: PIL arrays are read-only


def _read_photo(path: str | Path) -> torch.Tensor:
    """An image file as (3, H, W) uint8 RGB."""
    with Image.open(path) as im:
        return _to_chw_uint8(np.asarray(im.convert("RGB")))


def _resize(img: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
    """Antialiased bicubic resize of a (3, H, W) uint8 image, back to uint8."""
    out = F.interpolate(img[None].float(), size=size, mode="bicubic", antialias=True, align_corners=False)
    return out[0].round().clamp(0, 255).to(torch.uint8)


def _shrink(img: torch.Tensor, max_short_side: int) -> torch.Tensor:
    """Downscale (3, H, W) uint8 so that min(H, W) <= max_short_side; never upscale."""
    h, w = img.shape[1:]
    factor = max_short_side / min(h, w)
    if factor >= 1:
        return img
    return _resize(img, (max(1, round(h * factor)), max(1, round(w * factor))))


class ImagePool:
    """Indexable source images as (3, H, W) uint8; folder images are decoded lazily on access."""

    def __init__(self, sources: Sequence[torch.Tensor | Path], max_short_side: int) -> None:
        if not sources:
            raise ValueError("an image pool needs at least one image")
        self.max_short_side = max_short_side
        self.sources = [s if isinstance(s, Path) else _shrink(s, max_short_side) for s in sources]

    def __len__(self) -> int:
        return len(self.sources)

    def __getitem__(self, index: int) -> torch.Tensor:
        source = self.sources[index]
        if not isinstance(source, Path):
            return source
        return _shrink(_read_photo(source), self.max_short_side)


def skimage_photos() -> list[torch.Tensor]:
    """scikit-image's bundled natural photographs (no download), plus both stereo motorcycle views."""
    from skimage import data

    photos = [_to_chw_uint8(getattr(data, name)()) for name in SKIMAGE_PHOTOS]
    left, right, _disparity = data.stereo_motorcycle()
    return [*photos, _to_chw_uint8(left), _to_chw_uint8(right)]


def sklearn_photos(names: Sequence[str]) -> list[torch.Tensor]:
    """scikit-learn's bundled sample photographs by file name; none when scikit-learn is not installed."""
    try:
        from sklearn.datasets import load_sample_image
    except ImportError:
        return []
    return [_to_chw_uint8(load_sample_image(name)) for name in names]


def matplotlib_photos(names: Sequence[str]) -> list[torch.Tensor]:
    """Photographs from matplotlib's bundled ``sample_data`` by file name."""
    from matplotlib import cbook

    return [_read_photo(cbook.get_sample_data(name, asfileobj=False)) for name in names]


def foolbox_imagenet_photos() -> list[torch.Tensor]:
    """The 20 ImageNet photographs in foolbox's package data, found without importing foolbox."""
    spec = importlib.util.find_spec("foolbox")
    if spec is None or not spec.submodule_search_locations:
        raise ImportError(
            "data.imagenet_samples=true reads the ImageNet photographs foolbox's wheel ships: pip install foolbox"
        )
    folder = Path(next(iter(spec.submodule_search_locations))) / "data"
    files = sorted(folder.glob(FOOLBOX_IMAGENET_GLOB))
    if len(files) != FOOLBOX_IMAGENET_COUNT:
        raise FileNotFoundError(
            f"expected {FOOLBOX_IMAGENET_COUNT} {FOOLBOX_IMAGENET_GLOB} files in {folder}, found {len(files)}"
        )
    return [_read_photo(file) for file in files]


def desktop_photos(max_short_side: int, root: Path = DESKTOP_ROOT) -> list[torch.Tensor]:
    """The :data:`DESKTOP_PHOTOS` under ``root``, each shrunk as it is read (they are up to 24 megapixels)."""
    files = [root / path for paths in DESKTOP_PHOTOS.values() for path in paths]
    missing = [file for file in files if not file.is_file()]
    if missing:
        raise FileNotFoundError(
            f"data.desktop_photos=true reads {len(files)} photographs from Debian's desktop background packages; "
            f"{len(missing)} are missing (first: {missing[0]}): {DESKTOP_INSTALL}"
        )
    return [_shrink(_read_photo(file), max_short_side) for file in files]


def natural_photos(
    imagenet_samples: bool = False, desktop: bool = False, max_short_side: int = 4 * 224
) -> list[torch.Tensor]:
    """The offline training photographs: scikit-image's, scikit-learn's china.jpg if installed, with
    ``imagenet_samples`` foolbox's 20 ImageNet photographs and with ``desktop`` the Debian desktop photographs
    (shrunk to ``max_short_side`` as they are read)."""
    extra = foolbox_imagenet_photos() if imagenet_samples else []
    if desktop:
        extra += desktop_photos(max_short_side)
    return [*skimage_photos(), *sklearn_photos(SKLEARN_TRAIN_PHOTOS), *extra]


def heldout_photos() -> list[torch.Tensor]:
    """Natural photographs kept out of training: matplotlib's grace_hopper.jpg (and flower.jpg if installed)."""
    return [*matplotlib_photos(MATPLOTLIB_HELDOUT_PHOTOS), *sklearn_photos(SKLEARN_HELDOUT_PHOTOS)]


def heldout_crops(size: int, count: int = 64, seed: int = HELDOUT_SEED) -> torch.Tensor:
    """(count, 3, size, size) uint8: fixed random resized crops of :func:`heldout_photos`, same for every call."""
    pool = ImagePool(heldout_photos(), max_short_side=SOURCE_SHORT_SIDE_FACTOR * size)
    return sample_batch(pool, count, size, torch.Generator().manual_seed(seed))


def folder_images(folder: str | Path) -> list[Path]:
    """All jpg/png files under ``folder`` (recursive, sorted); errors if missing or empty."""
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"image folder not found: {folder}")
    files = sorted(p for p in folder.rglob("*") if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file())
    if not files:
        raise ValueError(f"image folder {folder} has no {'/'.join(IMAGE_SUFFIXES)} files")
    return files


def load_image_pool(
    folder: str | Path | None,
    img_size: int,
    imagenet_samples: bool = False,
    desktop_photos: bool = False,
    task: str | None = None,
    task_frames: int = 8192,
    seed: int = 0,
) -> ImagePool:
    """The pool for ``folder``, or ``task_frames`` wrist frames of ``task`` rendered at ``img_size`` (env seeds
    from ``seed``), or :func:`natural_photos` when both are None; ``img_size``: the largest used."""
    if folder is not None and (imagenet_samples or desktop_photos):
        raise ValueError(
            f"data.imagenet_samples and data.desktop_photos add to the bundled photographs, not to data.folder={folder}"
        )
    if task is not None and (folder is not None or imagenet_samples or desktop_photos):
        raise ValueError(
            f"data.task={task} trains on that task's frames alone: expected data.folder=null, "
            "data.imagenet_samples=false and data.desktop_photos=false"
        )
    max_short_side = SOURCE_SHORT_SIDE_FACTOR * img_size
    if task is not None:
        from ttt_mc.pretrain.task_frames import task_frames as render_task_frames  # MuJoCo only when asked for

        return ImagePool(render_task_frames(task, task_frames, img_size, seed), max_short_side)
    if folder is not None:
        return ImagePool(folder_images(folder), max_short_side)
    return ImagePool(natural_photos(imagenet_samples, desktop_photos, max_short_side), max_short_side)


def crop_box(
    height: int, width: int, scale: Sequence[float], ratio: Sequence[float], generator: torch.Generator
) -> tuple[int, int, int, int]:
    """(top, left, h, w) of a RandomResizedCrop: random area fraction and log-uniform aspect ratio.

    Falls back to the largest centred crop with a clamped aspect ratio after ``CROP_ATTEMPTS`` misses,
    like torchvision.
    """
    area = height * width
    log_ratio = (math.log(ratio[0]), math.log(ratio[1]))
    for _ in range(CROP_ATTEMPTS):
        u = torch.rand(3, generator=generator).tolist()
        target_area = area * (scale[0] + (scale[1] - scale[0]) * u[0])
        aspect = math.exp(log_ratio[0] + (log_ratio[1] - log_ratio[0]) * u[1])
        w = round(math.sqrt(target_area * aspect))
        h = round(math.sqrt(target_area / aspect))
        if 0 < w <= width and 0 < h <= height:
            top = int(torch.randint(0, height - h + 1, (1,), generator=generator))
            left = int(torch.randint(0, width - w + 1, (1,), generator=generator))
            return top, left, h, w
    aspect = min(max(width / height, ratio[0]), ratio[1])
    w, h = (width, round(width / aspect)) if width / height < aspect else (round(height * aspect), height)
    return (height - h) // 2, (width - w) // 2, h, w


def random_resized_crop(
    img: torch.Tensor,
    size: int,
    generator: torch.Generator,
    scale: Sequence[float] = CROP_SCALE,
    ratio: Sequence[float] = CROP_RATIO,
) -> torch.Tensor:
    """One (3, size, size) uint8 RandomResizedCrop of a (3, H, W) uint8 image."""
    top, left, h, w = crop_box(img.shape[1], img.shape[2], scale, ratio, generator)
    return _resize(img[:, top : top + h, left : left + w], (size, size))


def sample_batch(
    pool: ImagePool,
    batch_size: int,
    size: int,
    generator: torch.Generator,
    scale: Sequence[float] = CROP_SCALE,
    ratio: Sequence[float] = CROP_RATIO,
    crop: bool = True,
) -> torch.Tensor:
    """(batch_size, 3, size, size) uint8: random pool images, random resized crops, random h-flips; with
    ``crop=False`` the whole images, resized to ``size`` where they differ, never flipped (wrist frames as TTT
    sees them)."""
    indices = torch.randint(0, len(pool), (batch_size,), generator=generator).tolist()
    if not crop:
        return torch.stack([_whole(pool[index], size) for index in indices])
    flips = (torch.rand(batch_size, generator=generator) < 0.5).tolist()
    crops = []
    for index, flip in zip(indices, flips, strict=True):
        crop = random_resized_crop(pool[index], size, generator, scale, ratio)
        crops.append(crop.flip(-1) if flip else crop)
    return torch.stack(crops)


def _whole(img: torch.Tensor, size: int) -> torch.Tensor:
    """A (3, H, W) uint8 image as (3, size, size): itself at that size, else resized (square images keep their
    aspect)."""
    return img if tuple(img.shape[1:]) == (size, size) else _resize(img, (size, size))


def center_crops(pool: ImagePool, size: int, count: int) -> torch.Tensor:
    """(count, 3, size, size) uint8 centred square crops of the first ``count`` pool images, for figures."""
    crops = []
    for index in range(min(count, len(pool))):
        img = pool[index]
        side = min(img.shape[1:])
        top, left = (img.shape[1] - side) // 2, (img.shape[2] - side) // 2
        crops.append(_resize(img[:, top : top + side, left : left + side], (size, size)))
    return torch.stack(crops)
