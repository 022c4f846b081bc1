"""Masked-training throughput of the ViT-Tiny MAE (fwd + bwd + AdamW step) at 112 and 224 px.

Also measures the machine's bf16 (or fp32 without bf16 support) matmul rate on one large matmul and
reports which fraction of it MAE training reaches, counting FLOPs analytically: patch embedding on all
patches, encoder blocks on the visible tokens plus cls, decoder on all tokens plus cls, times 3 for
forward + backward. Elementwise work (norms, GELU, softmax, AdamW) is not counted. Runs in under a minute.

    PYTHONPATH=src python benchmarks/pretrain_throughput.py [--threads N]  # default 1 thread

The last line is ``mae_tiny_train_imgs_per_s_224=<number>``.
"""

from __future__ import annotations

import argparse
import time

import torch
from flops import MATMUL_SIZE, matmul_peak, training_flops_per_image

from ttt_mc.models import build_mae
from ttt_mc.models.mae import vit_size
from ttt_mc.models.precision import bf16_supported
from ttt_mc.pretrain.train import PretrainSettings, make_optimizer, train_step

MASK_RATIO = 0.75
BATCH = {112: 64, 224: 32}
TIMED_STEPS = 4
# One thread by default: on a shared 2-core machine two OpenMP threads wait on each other and run 5-10x
# slower than one (measured 2.5 vs 21.6 img/s at 224 px while other jobs ran).
DEFAULT_THREADS = 1


def train_imgs_per_s(img_size: int, bf16: bool) -> float:
    """Images per second of full MAE training steps on random pixels (after one warm-up step)."""
    torch.manual_seed(0)
    mae = build_mae("vit_tiny", img_size=img_size)
    optimizer = make_optimizer(mae, PretrainSettings())
    pixels = torch.randint(0, 256, (BATCH[img_size], 3, img_size, img_size), dtype=torch.uint8)
    train_step(mae, optimizer, pixels, MASK_RATIO, bf16)
    start = time.perf_counter()
    for _ in range(TIMED_STEPS):
        train_step(mae, optimizer, pixels, MASK_RATIO, bf16)
    return BATCH[img_size] * TIMED_STEPS / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--threads", type=int, default=DEFAULT_THREADS, help="torch threads; 0 = torch's choice")
    args = parser.parse_args()
    if args.threads > 0:
        torch.set_num_threads(args.threads)
    bf16 = bf16_supported("cpu")
    peak = matmul_peak(torch.bfloat16 if bf16 else torch.float32)
    precision = "bf16 autocast" if bf16 else "fp32 (no fast bf16 on this CPU)"
    print(f"threads={torch.get_num_threads()} precision={precision}")
    print(f"matmul_peak_gflops={peak / 1e9:.1f} ({MATMUL_SIZE}^3, {'bf16' if bf16 else 'fp32'})")
    size = vit_size("vit_tiny")
    rates = {}
    for img_size in sorted(BATCH):
        rates[img_size] = train_imgs_per_s(img_size, bf16)
        flops = training_flops_per_image(size, img_size, MASK_RATIO)
        achieved = rates[img_size] * flops
        print(
            f"img_size={img_size} batch={BATCH[img_size]} imgs_per_s={rates[img_size]:.1f} "
            f"gflop_per_img={flops / 1e9:.3f} achieved_gflops={achieved / 1e9:.1f} "
            f"fraction_of_peak={achieved / peak:.3f}"
        )
    print(f"mae_tiny_train_imgs_per_s_224={rates[224]:.1f}")


if __name__ == "__main__":
    main()
