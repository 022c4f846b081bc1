"""A run's config read into the explicit arguments of the builders: the env, the MAE and the policy.

Training (``ppo.build_training``) and evaluation (``ttt_mc.evaluation``) rebuild a run the same way through
these three functions, so a config key is mapped to a builder argument in one place only.
"""

from __future__ import annotations

import torch
from omegaconf import DictConfig
from torchrl.envs import EnvBase, TransformedEnv

from ttt_mc.models import CheckpointInfo, MaskedAutoencoderViT
from ttt_mc.training.builders import PolicyModules, build_env, build_mae_for, build_policy, task_options


def env_from_config(cfg: DictConfig, *, num_envs: int, seed: int, num_workers: int | None = None) -> TransformedEnv:
    """``cfg.task`` (scene options and reward scales included) at ``cfg.scale.image_size``, ``num_envs`` copies."""
    return build_env(
        cfg.task.name,
        num_envs=num_envs,
        image_size=cfg.scale.image_size,
        pixels=cfg.method.pixels,
        seed=seed,
        num_workers=cfg.scale.num_workers if num_workers is None else num_workers,
        options=task_options(cfg.task),
    )


def mae_from_config(cfg: DictConfig, device: torch.device) -> tuple[MaskedAutoencoderViT | None, CheckpointInfo | None]:
    """The run's encoder-decoder on ``device`` and what its checkpoint held; (None, None) for the oracle."""
    if not cfg.method.pixels:
        return None, None
    mae, info = build_mae_for(cfg.encoder.name, cfg.encoder.checkpoint, cfg.scale.image_size)
    return mae.to(device), info


def policy_from_config(
    cfg: DictConfig, env: EnvBase, mae: MaskedAutoencoderViT | None, device: torch.device
) -> PolicyModules:
    """The actor-critic of ``cfg.ppo`` over ``env``'s observations (through ``mae.encoder`` for pixels)."""
    ppo = cfg.ppo
    return build_policy(
        env,
        mae,
        embed_dim=ppo.embed_dim,
        hidden_sizes=ppo.hidden_sizes,
        init_log_std=ppo.init_log_std,
        autocast=cfg.autocast,
        device=device,
    )
