"""Pre-training on a task's own wrist frames (``python -m ttt_mc.pretrain data.task=franka_reach``).

The frames are rendered here, as the probe renders its own (``envs/scripted/rollout.py``: scripted reaching mixed
with uniform random actions, per env and step; one frame per env every few steps), but from env seeds that neither the
probe (``seed + 1``, ``seed + 2``, seed 0) nor evaluation (training's ``seed + 1_000_003``, the evaluation CLI's
1000) uses, so that an encoder pre-trained on them is probed and evaluated on frames it has not seen.

Crops (``data.task_crop``): MAE's RandomResizedCrop of a natural photograph is a view of the world at another scale;
a crop of a wrist frame is not a view the policy ever gets: the camera is fixed on the hand, the goal sphere is a
few pixels wide, and a scale-0.08 crop enlarges it several times (a flip mirrors the gripper too). Test-time
training adapts on whole, unflipped frames at the policy's resolution, so ``data.task_crop=false`` (whole frames,
resized only where the step's resolution differs from the rendered one) is the faithful TTT setting; the default
keeps MAE's recipe.
"""

from __future__ import annotations

import torch

from ttt_mc.envs import make_env
from ttt_mc.envs.scripted import scripted_random_rollout
from ttt_mc.envs.tasks import TASKS

TASK_FRAME_SEED_OFFSET = 7_000_000  # env seed = this + train.seed: apart from the probe's and evaluation's seeds
TASK_FRAME_ENVS = 16  # as the probe: envs stepped together
TASK_EPISODE_LENGTH = 64  # short episodes: many goal positions
TASK_FRAME_EVERY = 4  # one frame per env every this many steps (consecutive frames are near-duplicates)
TASK_SCRIPTED_PROB = 0.5  # per env and step: the scripted action with this probability, else a random one


def task_frames(task: str, count: int, image_size: int, seed: int = 0) -> list[torch.Tensor]:
    """``count`` uint8 (3, image_size, image_size) wrist frames of ``task``, from env seed
    ``TASK_FRAME_SEED_OFFSET + seed``."""
    if task not in TASKS:
        raise ValueError(f"data.task={task!r}: unknown task; expected one of {', '.join(sorted(TASKS))}")
    if isinstance(count, bool) or not isinstance(count, int) or count <= 0:
        raise ValueError(f"data.task_frames={count!r}: expected a positive integer")
    env = make_env(
        task,
        num_envs=min(TASK_FRAME_ENVS, count),
        image_size=image_size,
        seed=TASK_FRAME_SEED_OFFSET + seed,
        episode_length=TASK_EPISODE_LENGTH,
    )
    frames: list[torch.Tensor] = []
    try:
        for td in scripted_random_rollout(env, TASK_SCRIPTED_PROB, TASK_FRAME_EVERY, TASK_FRAME_SEED_OFFSET + seed):
            frames.extend(td["pixels"].clone().unbind(0))
            if len(frames) >= count:
                break
    finally:
        env.close()
    return frames[:count]
