"""A few iterations of each method at PixMC's scale on a GPU machine (``scale=paper device=cuda``): steps/s.

The encoder, policy and TTT run on CUDA, the physics and render workers on the CPU (one worker per available
core, ``scale.num_workers=auto``); pixels reach the GPU once per step, from pinned memory. A TTT round is one
pass over the batch just collected (``method.ttt.steps=epoch``: 8,192 frames / 64 = 128 steps at this scale),
and ``method.ttt.every_k=1`` makes every timed iteration include one.

    python benchmarks/gpu_check.py [--iterations 4] [overrides ...]
    python benchmarks/gpu_check.py --smoke      # no GPU needed: a tiny CPU run that exercises the same code

Without CUDA (and without ``--smoke``) it stops with a message saying so.
"""

from __future__ import annotations

import argparse
import sys

import torch
from stages import compose_config, load_note, timed_run

METHODS = ("oracle", "mvp", "ttt")
SMOKE = [
    "device=cpu",
    "scale.num_envs=4",
    "scale.horizon=8",
    "scale.image_size=32",
    "scale.threads=1",
    "ppo.minibatches=2",
    "ppo.epochs=1",
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=4, help="timed iterations (one more is run first)")
    parser.add_argument("--smoke", action="store_true", help="a tiny CPU run instead (checks the script)")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides applied to every method")
    args = parser.parse_args()
    if not args.smoke and not torch.cuda.is_available():
        sys.exit(
            "gpu_check: no CUDA device (torch.cuda.is_available() is False); run it on a GPU machine, or "
            "pass --smoke for a tiny CPU run that checks the script"
        )

    print(load_note(), "|", torch.cuda.get_device_name() if torch.cuda.is_available() else "CPU smoke run")
    device = [] if args.smoke else ["device=cuda"]
    results = {}
    for method in METHODS:
        ttt = ["method.ttt.every_k=1", "method.ttt.steps=epoch"] if method == "ttt" else []
        cfg = compose_config(
            [
                f"method={method}",
                "scale=paper",
                f"scale.iterations={args.iterations + 1}",
                *ttt,
                *device,
                *(SMOKE if args.smoke else []),
                *args.overrides,
            ]
        )
        rows, _ = timed_run(cfg)
        timed = rows[1:]
        wall = sum(r["collect_s"] + r["update_s"] + r["ttt_s"] for r in timed)
        frames = timed[-1]["frames"] - rows[0]["frames"]
        split = {key: sum(r[key] for r in timed) / len(timed) for key in ("collect_s", "update_s", "ttt_s")}
        print(
            f"{method:>6}: {frames / wall:10.1f} steps/s  per iteration: "
            + "  ".join(f"{key} {value:.3f}" for key, value in split.items())
        )
        results[method] = frames / wall
    for method, value in results.items():
        print(f"gpu_{method}_steps_per_s={value:.1f}")


if __name__ == "__main__":
    main()
