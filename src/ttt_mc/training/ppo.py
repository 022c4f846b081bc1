"""The PPO loop of TTT-MC, readable top to bottom (CleanRL style, TorchRL parts).

One iteration: collect ``num_envs x horizon`` steps with TorchRL's ``Collector`` (the ViT runs once per step and
its CLS feature is cached in the batch) -> GAE once -> ``epochs x minibatches`` ClipPPOLoss steps with PixMC's
cosine learning rate -> the TTT hook (every K iterations, encoder-only masked reconstruction on the pixels of
the replay buffer) -> metrics, checkpoint. The defaults are PixMC's (spec section 3); see ``conf/config.yaml``.
"""

from __future__ import annotations

import math
import random
import time
from collections import deque
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.data.replay_buffers.samplers import SamplerWithoutReplacement
from tqdm import tqdm

from ttt_mc.training.builders import (
    build_env,
    build_loss,
    build_mae_for,
    build_policy,
    warm_up_decoder_if_missing,
)
from ttt_mc.training.config import (
    resolve_device,
    set_torch_threads,
    total_iterations,
    ttt_steps_per_round,
    validate_config,
)
from ttt_mc.training.run_dir import RunDir
from ttt_mc.ttt import TTTHook


class TrainingDiverged(RuntimeError):
    """A non-finite PPO loss: training stops and the last good checkpoint is kept."""


def cosine_lr(lr0: float, iteration: float, max_iterations: int) -> float:
    """PixMC's schedule, set every epoch: lr0 * 0.5 * (1 + cos(pi * (iter + epoch/epochs) / max_iter))."""
    return lr0 * 0.5 * (1.0 + math.cos(math.pi * iteration / max_iterations))


def add_next_features(batch: TensorDictBase, extractor: TensorDictModule) -> None:
    """Fill ``("next", "cls_feature")`` for GAE without re-encoding the whole batch.

    Inside a trajectory the next observation is the following step's observation, whose feature is already
    cached; only the last step of the batch and episode ends (where the env was reset) need the ViT.
    """
    features = batch["cls_feature"]
    next_features = torch.cat([features[:, 1:], torch.zeros_like(features[:, :1])], dim=1)
    needs_encoding = batch["next", "done"].squeeze(-1).clone()
    needs_encoding[:, -1] = True
    pixels = batch["next", "pixels"][needs_encoding]
    next_features[needs_encoding] = extractor.module(pixels)
    batch["next", "cls_feature"] = next_features


def normalize_advantage(batch: TensorDictBase) -> None:
    """Advantages normalised over the whole batch (MVP), not per minibatch."""
    advantage = batch["advantage"]
    batch["advantage"] = (advantage - advantage.mean()) / (advantage.std() + 1e-8)


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def train(cfg: DictConfig, run_dir: str | Path) -> list[dict]:
    """Train ``cfg.method`` on ``cfg.task``; write config, metrics, checkpoints and curves into ``run_dir``."""
    validate_config(cfg)
    run = RunDir(run_dir)
    device = resolve_device(cfg.device)
    set_torch_threads(cfg)
    seed_everything(cfg.seed)

    # ---- models first: a bad encoder name or checkpoint fails before any environment starts ----
    mae = build_mae_for(cfg).to(device) if cfg.method.pixels else None
    env = build_env(cfg)
    if mae is not None and not cfg.resume:
        warm_up_decoder_if_missing(cfg, mae, env)
    policy = build_policy(cfg, env, device, mae)
    loss_module, gae = build_loss(cfg, policy)
    lr0 = cfg.task.lr_pixels if cfg.method.pixels else cfg.task.lr_state
    optimizer = torch.optim.Adam(loss_module.parameters(), lr=lr0, fused=True)  # one kernel, not a loop per tensor

    iterations = total_iterations(cfg)
    frames_per_batch = cfg.scale.num_envs * cfg.scale.horizon
    buffer = TensorDictReplayBuffer(
        storage=LazyTensorStorage(frames_per_batch, device=device),
        sampler=SamplerWithoutReplacement(shuffle=False),  # MVP's 'sequential' minibatches
        batch_size=frames_per_batch // cfg.ppo.minibatches,
    )
    ttt_cfg = cfg.method.ttt
    ttt = None
    if ttt_cfg is not None and ttt_cfg.enabled:
        ttt = TTTHook(
            mae,
            buffer,
            every_k=ttt_cfg.every_k,
            steps=ttt_steps_per_round(cfg),
            batch_size=ttt_cfg.batch_size,
            mask_ratio=ttt_cfg.mask_ratio,
            optimizer=ttt_cfg.optimizer,
            lr=ttt_cfg.lr,
            autocast=cfg.autocast,
        )

    # ---- state that a checkpoint carries ----
    start_iteration, frames, elapsed = 0, 0, 0.0
    rows: list[dict] = []
    successes: deque[float] = deque(maxlen=cfg.ppo.success_window)
    returns: deque[float] = deque(maxlen=cfg.ppo.success_window)
    if cfg.resume:
        state = run.load_checkpoint()
        policy.actor.load_state_dict(state["actor"])
        policy.critic.load_state_dict(state["critic"])
        optimizer.load_state_dict(state["optimizer"])
        if mae is not None:
            mae.load_state_dict(state["mae"])
        if ttt is not None:
            ttt.load_state_dict(state["ttt"])
        start_iteration, frames, elapsed = state["iteration"], state["frames"], state["elapsed"]
        rows, successes, returns = (
            state["rows"],
            deque(state["successes"], successes.maxlen),
            deque(state["returns"], returns.maxlen),
        )
        torch.set_rng_state(state["torch_rng"])
    else:
        run.save_config(cfg)
    if start_iteration >= iterations:
        env.close()
        return rows

    def checkpoint(iteration: int) -> None:
        run.save_checkpoint(
            {
                "iteration": iteration,
                "frames": frames,
                "elapsed": elapsed,
                "actor": policy.actor.state_dict(),
                "critic": policy.critic.state_dict(),
                "optimizer": optimizer.state_dict(),
                "mae": None if mae is None else mae.state_dict(),
                "ttt": None if ttt is None else ttt.state_dict(),
                "rows": rows,
                "successes": list(successes),
                "returns": list(returns),
                "torch_rng": torch.get_rng_state(),
            }
        )

    collector = Collector(
        env,
        policy.rollout_policy,
        frames_per_batch=frames_per_batch,
        total_frames=(iterations - start_iteration) * frames_per_batch,
        device=device,
        env_device="cpu",
        storing_device=device,
        auto_register_policy_transforms=False,
    )
    if ttt is not None:
        ttt.on_update = collector.update_policy_weights_
    progress = tqdm(
        total=iterations * frames_per_batch,
        initial=frames,
        unit="frames",
        disable=not cfg.progress,
        desc=f"{cfg.task.name}/{cfg.method.name}",
    )
    tic = time.perf_counter()
    try:
        for iteration, batch in enumerate(collector, start=start_iteration):
            collected = time.perf_counter()
            # ---- episode statistics (PixMC: success of the last 200 finished episodes) ----
            done = batch["next", "done"].squeeze(-1)
            successes.extend(batch["next", "success"][done].float().flatten().tolist())
            returns.extend(batch["next", "episode_reward"][done].flatten().tolist())

            # ---- advantages, once per iteration ----
            if cfg.ppo.timeout_is_terminal:
                batch["next", "terminated"] = batch["next", "done"].clone()
            if policy.feature_extractor is not None:
                add_next_features(batch, policy.feature_extractor)
                batch = batch.exclude(("next", "pixels"))
            with torch.no_grad():
                gae(batch)
            normalize_advantage(batch)
            buffer.extend(batch.transpose(0, 1).reshape(-1))  # time-major, as MVP flattens its storage

            # ---- PPO epochs ----
            stats = {"loss_objective": 0.0, "loss_critic": 0.0}
            for epoch in range(cfg.ppo.epochs):
                lr = lr0
                if cfg.ppo.lr_schedule == "cos":
                    lr = cosine_lr(lr0, iteration + epoch / cfg.ppo.epochs, iterations)
                for group in optimizer.param_groups:
                    group["lr"] = lr
                for minibatch in buffer:
                    losses = loss_module(minibatch)
                    loss = losses["loss_objective"] + losses["loss_critic"]
                    if "loss_entropy" in losses:
                        loss = loss + losses["loss_entropy"]
                    if not torch.isfinite(loss):
                        raise TrainingDiverged(
                            f"non-finite PPO loss ({loss.item()}) at iteration {iteration + 1}, epoch {epoch + 1}; "
                            f"training stopped, the last good checkpoint is kept at {run.checkpoint}"
                        )
                    optimizer.zero_grad(set_to_none=True)
                    loss.backward()
                    torch.nn.utils.clip_grad_norm_(loss_module.parameters(), cfg.ppo.max_grad_norm)
                    optimizer.step()
                    stats["loss_objective"] += losses["loss_objective"].item()
                    stats["loss_critic"] += losses["loss_critic"].item()

            # ---- test-time training of the encoder (every K iterations) ----
            updated = time.perf_counter()
            if ttt is not None:
                ttt()
            collector.update_policy_weights_()

            # ---- bookkeeping ----
            frames += frames_per_batch
            now = time.perf_counter()
            seconds = {"collect_s": collected - tic, "update_s": updated - collected, "ttt_s": now - updated}
            elapsed += now - tic
            tic = now
            n_updates = cfg.ppo.epochs * cfg.ppo.minibatches
            row = {
                "iteration": iteration + 1,
                "frames": frames,
                "wall_time_s": round(elapsed, 3),
                "fps": round(frames / max(elapsed, 1e-9), 1),
                **{name: round(value, 3) for name, value in seconds.items()},
                "reward_mean": batch["next", "reward"].mean().item(),
                "episode_return": float(np.mean(returns)) if returns else float("nan"),
                "success_rate": float(np.mean(successes)) if successes else 0.0,
                "episodes": len(successes),
                "loss_objective": stats["loss_objective"] / n_updates,
                "loss_critic": stats["loss_critic"] / n_updates,
                "lr": lr,
                "ttt_loss": "" if ttt is None or ttt.last_loss is None else ttt.last_loss,
            }
            rows.append(row)
            run.save_metrics(rows)
            progress.update(frames_per_batch)
            postfix = {"fps": row["fps"], "reward": f"{row['reward_mean']:.3f}"}
            postfix["success"] = f"{100 * row['success_rate']:.0f}%"
            if row["ttt_loss"] != "":
                postfix["ttt_loss"] = f"{row['ttt_loss']:.3f}"
            progress.set_postfix(postfix)
            last = iteration + 1 == iterations
            if last or (iteration + 1) % cfg.scale.checkpoint_every == 0:
                checkpoint(iteration + 1)
                run.save_curves(rows, f"{cfg.task.name} / {cfg.method.name}")
    finally:
        progress.close()
        collector.shutdown()
    return rows
