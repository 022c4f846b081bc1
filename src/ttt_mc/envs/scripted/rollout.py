"""An endless rollout that mixes the scripted controller with uniform random actions, per env and step: the hand
both wanders and homes in on the goal. The probe's frames (``probe/frames.py``) and pre-training's task frames
(``pretrain/task_frames.py``) both come from it."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import torch
from tensordict import TensorDictBase

from ttt_mc.envs.pixmc_env import PixMCEnv
from ttt_mc.envs.scripted.controller import ScriptedController


def scripted_random_rollout(
    env: PixMCEnv, scripted_prob: float = 0.5, every: int = 4, seed: int = 0
) -> Iterator[TensorDictBase]:
    """The observation of ``env`` every ``every`` steps of an endless rollout (the env still at that step while the
    caller holds it); per env and step the action is the scripted controller's with probability ``scripted_prob``,
    else uniform random (``seed`` draws which and the random actions). Bad settings are refused here, not at
    the first frame."""
    if not 0.0 <= scripted_prob <= 1.0:
        raise ValueError(f"scripted_prob must be in [0, 1], got {scripted_prob}")
    if every <= 0:
        raise ValueError(f"every must be positive, got {every}")
    return _rollout(env, scripted_prob, every, np.random.default_rng(seed))


def _rollout(env: PixMCEnv, scripted_prob: float, every: int, rng: np.random.Generator) -> Iterator[TensorDictBase]:
    controller = ScriptedController(env)
    td = env.reset()
    step = 0
    while True:
        if step % every == 0:
            yield td
        controller(td)
        random_envs = torch.as_tensor(rng.random(env.num_envs) >= scripted_prob)
        noise = torch.as_tensor(rng.uniform(-1.0, 1.0, td["action"].shape), dtype=td["action"].dtype)
        td["action"] = torch.where(random_envs.unsqueeze(1), noise, td["action"])
        stepped, td = env.step_and_maybe_reset(td)
        done = stepped["next", "done"].reshape(-1).cpu().numpy()
        if done.any():
            controller.reset(np.flatnonzero(done).tolist())
        step += 1
