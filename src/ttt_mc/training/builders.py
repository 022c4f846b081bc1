"""Build the environment, the TensorDict policy modules, the PPO loss and the TTT hook from a config.

Keys written into every collected batch:
``cls_feature`` (pixel methods: the encoder's pre-norm CLS token, computed once per step and cached),
``embedding`` (image projection + joint embedding, or the oracle state), ``loc``/``scale``/``action``/
``action_log_prob`` (actor), ``state_value`` (critic).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from omegaconf import DictConfig
from tensordict.nn import TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.envs import EnvBase, RewardSum, TransformedEnv
from torchrl.modules import ActorValueOperator, IndependentNormal, ProbabilisticActor, ValueOperator
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from ttt_mc.envs import make_env
from ttt_mc.models import MaskedAutoencoderViT, build_mae
from ttt_mc.models.policy import (
    FrozenFeatureExtractor,
    GaussianActorHead,
    ImageProjector,
    JointEmbedder,
    ValueHead,
)
from ttt_mc.pretrain import warmup_decoder
from ttt_mc.training.config import physics_threads, resolve_device

# Task-config keys that describe training, not the scene; every other non-null key is an env option.
TASK_TRAINING_KEYS = ("name", "iterations", "lr_state", "lr_pixels")


def task_options(task_cfg: DictConfig) -> dict:
    """Scene options of a task config (e.g. ``distractor``, ``object``), without the null ones."""
    return {k: v for k, v in task_cfg.items() if k not in TASK_TRAINING_KEYS and v is not None}


def build_env(cfg: DictConfig) -> TransformedEnv:
    """The batched PixMC task on the CPU, with a per-episode return (``episode_reward``).

    With the policy on CUDA the pixels come in pinned memory, so the collector's one copy per step to the GPU
    is asynchronous.
    """
    env = make_env(
        cfg.task.name,
        num_envs=cfg.scale.num_envs,
        image_size=cfg.scale.image_size,
        pixels=cfg.method.pixels,
        seed=cfg.seed,
        num_workers=cfg.scale.num_workers,
        physics_threads=physics_threads(cfg),
        pin_memory=cfg.method.pixels and resolve_device(cfg.device).type == "cuda",
        **task_options(cfg.task),
    )
    return TransformedEnv(env, RewardSum())


class ConcatEmbeddings(nn.Module):
    """Image embedding and joint embedding side by side (MVP concatenates, 128 + 128)."""

    def forward(self, image_embedding: torch.Tensor, joint_embedding: torch.Tensor) -> torch.Tensor:
        return torch.cat([image_embedding, joint_embedding], dim=-1)


@dataclass
class PolicyModules:
    """What the PPO loop needs; ``rollout_policy`` = feature extractor (if any) followed by ``actor``."""

    actor: TensorDictModule
    critic: TensorDictModule
    rollout_policy: TensorDictModule
    feature_extractor: TensorDictModule | None
    mae: MaskedAutoencoderViT | None


def build_mae_for(cfg: DictConfig) -> MaskedAutoencoderViT:
    """The encoder-decoder of ``cfg.encoder`` at the wrist-camera resolution."""
    return build_mae(cfg.encoder.name, checkpoint=cfg.encoder.checkpoint, img_size=cfg.scale.image_size)


def random_action_frames(env: EnvBase, count: int) -> torch.Tensor:
    """``count`` uint8 wrist frames (N, 3, H, W) of a random-action rollout of the batched ``env``.

    Frames are taken time-major (all envs at step 0, then step 1, ...), so one env's frames are not consecutive.
    """
    num_envs = env.batch_size[0]
    with torch.no_grad():
        rollout = env.rollout(-(-count // num_envs), break_when_any_done=False)
    pixels = rollout["pixels"].transpose(0, 1)
    return pixels.reshape(-1, *pixels.shape[-3:])[:count]


def warm_up_decoder_if_missing(cfg: DictConfig, mae: MaskedAutoencoderViT, env: EnvBase) -> list[float]:
    """TTT needs a decoder that reconstructs; an encoder-only checkpoint gets one trained on task frames.

    The frames come from a random-action rollout of ``env``; the encoder stays frozen (``warmup_decoder``
    warns that it runs). Returns the warm-up losses (empty when the checkpoint had a decoder).
    """
    info = getattr(mae, "checkpoint_info", None)
    ttt = cfg.method.ttt
    if info is None or info.has_decoder or ttt is None or not ttt.enabled:
        return []
    frames = random_action_frames(env, ttt.decoder_warmup_frames)
    return warmup_decoder(mae, frames, ttt.decoder_warmup_steps, bf16=cfg.autocast)


def build_policy(
    cfg: DictConfig, env: EnvBase, device: torch.device, mae: MaskedAutoencoderViT | None
) -> PolicyModules:
    """Actor-critic for ``cfg.method``: pixels + proprio through ``mae.encoder``, or the oracle state directly."""
    ppo = cfg.ppo
    action_dim = env.action_spec.shape[-1]
    if cfg.method.pixels:
        if mae is None:
            raise ValueError(f"method {cfg.method.name!r} uses pixels and needs an encoder (mae=None given)")
        feature_extractor = TensorDictModule(
            FrozenFeatureExtractor(mae.encoder, autocast=cfg.autocast),
            in_keys=["pixels"],
            out_keys=["cls_feature"],
        )
        proprio_dim = env.observation_spec["proprio"].shape[-1]
        common = TensorDictSequential(
            TensorDictModule(ImageProjector(mae.encoder.norm, ppo.embed_dim), ["cls_feature"], ["image_embedding"]),
            TensorDictModule(JointEmbedder(proprio_dim, ppo.embed_dim), ["proprio"], ["joint_embedding"]),
            TensorDictModule(ConcatEmbeddings(), ["image_embedding", "joint_embedding"], ["embedding"]),
        )
        embed_dim = 2 * ppo.embed_dim
    else:
        feature_extractor = None
        common = TensorDictModule(nn.Identity(), in_keys=["state"], out_keys=["embedding"])
        embed_dim = env.observation_spec["state"].shape[-1]

    policy_head = ProbabilisticActor(
        TensorDictModule(
            GaussianActorHead(embed_dim, action_dim, ppo.hidden_sizes, ppo.init_log_std),
            in_keys=["embedding"],
            out_keys=["loc", "scale"],
        ),
        in_keys=["loc", "scale"],
        distribution_class=IndependentNormal,
        return_log_prob=True,
    )
    value_head = ValueOperator(ValueHead(embed_dim, ppo.hidden_sizes), in_keys=["embedding"])
    actor_critic = ActorValueOperator(common, policy_head, value_head).to(device)
    actor = actor_critic.get_policy_operator()
    critic = actor_critic.get_value_operator()
    rollout = actor if feature_extractor is None else TensorDictSequential(feature_extractor, actor)
    return PolicyModules(actor, critic, rollout, feature_extractor, mae)


def build_loss(cfg: DictConfig, policy: PolicyModules) -> tuple[ClipPPOLoss, GAE]:
    """ClipPPOLoss with PixMC's settings (no entropy, unclipped L2 value loss x2) and its GAE estimator."""
    ppo = cfg.ppo
    loss = ClipPPOLoss(
        actor_network=policy.actor,
        critic_network=policy.critic,
        clip_epsilon=ppo.clip_epsilon,
        entropy_bonus=ppo.entropy_coeff > 0,
        entropy_coeff=ppo.entropy_coeff if ppo.entropy_coeff > 0 else None,
        critic_coeff=ppo.value_coeff,
        loss_critic_type="l2",
        normalize_advantage=False,  # normalised over the whole batch instead, as MVP does
    )
    gae = GAE(gamma=ppo.gamma, lmbda=ppo.gae_lambda, value_network=policy.critic, average_gae=False)
    return loss, gae
