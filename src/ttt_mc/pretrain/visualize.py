"""``python -m ttt_mc.pretrain.visualize``: MAE reconstructions of natural photographs as a PNG grid."""

from __future__ import annotations

import argparse

from ttt_mc.models import build_mae
from ttt_mc.pretrain.data import center_crops, heldout_crops, load_image_pool
from ttt_mc.pretrain.reconstruction import reconstruction_grid


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--encoder", default="vit_tiny", help="size name (ttt_mc.models.SIZES)")
    parser.add_argument("--checkpoint", default="builtin", help="MAE checkpoint with decoder, or 'builtin'")
    parser.add_argument("--img-size", type=int, default=64)
    parser.add_argument("--folder", default=None, help="image folder; default: the bundled training photographs")
    parser.add_argument("--heldout", action="store_true", help="fixed crops of the held-out photographs instead")
    parser.add_argument("--num-images", type=int, default=6)
    parser.add_argument("--mask-ratio", type=float, default=0.75)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="mae_reconstruction.png")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    if args.num_images <= 0:
        raise SystemExit(f"--num-images must be positive, got {args.num_images}")
    mae = build_mae(args.encoder, args.checkpoint, img_size=args.img_size)
    if args.heldout:
        images, source = heldout_crops(args.img_size, args.num_images), "held-out photos"
    else:
        images = center_crops(load_image_pool(args.folder, args.img_size), args.img_size, args.num_images)
        source = args.folder or "training photos"
    title = f"{args.encoder} {args.checkpoint} @ {args.img_size}px, mask {args.mask_ratio}, {source}"
    path = reconstruction_grid(mae, images, args.out, args.mask_ratio, args.seed, title=title)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
