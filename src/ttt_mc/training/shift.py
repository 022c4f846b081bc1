"""The distribution shift TTT-MC attacks, made visible: MAE reconstruction before and after test-time training.

    python -m ttt_mc.training.shift [--task franka_reach] [--image-size 64] [--rounds 20] [--out docs/images]

It measures the masked-reconstruction loss of the packaged natural-image MAE on held-out natural photographs
and on held-out wrist-camera frames of a task, then runs TTT rounds (the ``TTTHook`` of the training loop) on
other frames of the same task and measures the task loss again, on the same held-out frames with the same
masks. It writes reconstruction grids (natural, task before TTT, task after TTT) and prints the three losses.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from ttt_mc.assembly.builders import random_action_frames
from ttt_mc.envs import make_env
from ttt_mc.models import build_mae
from ttt_mc.pretrain.data import center_crops, load_image_pool
from ttt_mc.pretrain.reconstruction import masked_loss, reconstruction_grid
from ttt_mc.ttt import TTTHook, TTTSettings

GRID_ROWS = 4


def wrist_frames(task: str, count: int, image_size: int, seed: int, num_envs: int = 16) -> torch.Tensor:
    """``count`` uint8 wrist frames (N, 3, H, W) from random-action rollouts of ``task``."""
    env = make_env(task, num_envs=num_envs, image_size=image_size, seed=seed)
    try:
        return random_action_frames(env, count)
    finally:
        env.close()


def main(argv: list[str] | None = None) -> dict[str, float]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="franka_reach")
    parser.add_argument("--image-size", type=int, default=64)
    parser.add_argument("--frames", type=int, default=512, help="TTT frames (another seed gives the held-out set)")
    parser.add_argument("--rounds", type=int, default=20, help="TTT rounds (each: the hook's steps)")
    parser.add_argument("--steps", type=int, default=16)
    parser.add_argument("--lr", type=float, default=1e-3)
    parser.add_argument("--optimizer", default="sgd")
    parser.add_argument("--out", type=Path, default=Path("docs/images"))
    args = parser.parse_args(argv)

    mae = build_mae("vit_tiny", checkpoint="builtin", img_size=args.image_size)
    natural = center_crops(load_image_pool(None, args.image_size), args.image_size, 64)
    train_frames = wrist_frames(args.task, args.frames, args.image_size, seed=1)
    heldout = wrist_frames(args.task, 256, args.image_size, seed=2)

    losses = {"natural_loss": masked_loss(mae, natural), "task_loss_before_ttt": masked_loss(mae, heldout)}
    args.out.mkdir(parents=True, exist_ok=True)
    reconstruction_grid(mae, natural[:GRID_ROWS], args.out / "mae_natural.png", title="natural photographs")
    before = args.out / "mae_task_before_ttt.png"
    reconstruction_grid(mae, heldout[:GRID_ROWS], before, title=f"{args.task}: before TTT")

    buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(len(train_frames)))
    buffer.extend(TensorDict({"pixels": train_frames}, [len(train_frames)]))
    settings = TTTSettings(every_k=1, steps=args.steps, batch_size=64, lr=args.lr, optimizer=args.optimizer)
    hook = TTTHook(mae, buffer, settings)
    for _ in range(args.rounds):
        hook()
    losses["task_loss_after_ttt"] = masked_loss(mae, heldout)
    after = args.out / "mae_task_after_ttt.png"
    reconstruction_grid(mae, heldout[:GRID_ROWS], after, title=f"{args.task}: after TTT")
    for name, value in losses.items():
        print(f"{name}={value:.4f}")
    return losses


if __name__ == "__main__":
    main()
