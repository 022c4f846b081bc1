"""A run's config read into the explicit arguments of the builders: the env, the MAE, the policy, the loss and
the TTT hook.

Training (``ppo.build_training``), evaluation (``ttt_mc.evaluation``) and the benchmarks rebuild a run the same
way through these functions, so a config key is mapped to a builder argument in one place only. Each takes the
typed :class:`TrainConfig` (a run folder's: :meth:`~ttt_mc.assembly.run_dir.RunDir.train_config`).
"""

from __future__ import annotations

import torch
from torchrl.data import ReplayBuffer
from torchrl.envs import EnvBase, TransformedEnv
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from ttt_mc.assembly.builders import PolicyModules, build_env, build_loss, build_policy, task_options
from ttt_mc.assembly.config import AugmentationConfig, TrainConfig
from ttt_mc.assembly.run_dir import FROZEN_ENCODER
from ttt_mc.augment import Augmentation, build_augmentation
from ttt_mc.devices import resolve_device
from ttt_mc.errors import ConfigError
from ttt_mc.models import CheckpointInfo, MaskedAutoencoderViT, build_mae_with_info, weights_fingerprint
from ttt_mc.ttt import TTTHook


def env_from_config(cfg: TrainConfig, *, num_envs: int, seed: int) -> TransformedEnv:
    """``cfg.task`` (scene options and reward scales included) at ``cfg.scale.image_size``, ``num_envs`` copies;
    pixels pinned for a policy on CUDA.

    Not folded into :func:`build_env` (the return added, from explicit arguments, as tests call it) nor ``make_env``
    (the bare env, the probe's and pre-training's): each ``*_from_config`` only reads a config into its builder.

    ``sim.backend=warp``: MuJoCo Warp on the run's device (physics, frames and observations stay there)."""
    return build_env(
        cfg.task.name,
        num_envs=num_envs,
        image_size=cfg.scale.image_size,
        pixels=cfg.method.pixels,
        seed=seed,
        num_workers=cfg.scale.num_workers,
        physics_threads=cfg.scale.physics_threads,
        pin_memory=cfg.method.pixels and resolve_device(cfg.device).type == "cuda",
        options=task_options(cfg.task),
        backend=cfg.sim.backend,
        device=resolve_device(cfg.device),
    )


def mae_from_config(
    cfg: TrainConfig, device: torch.device
) -> tuple[MaskedAutoencoderViT | None, CheckpointInfo | None]:
    """The run's encoder-decoder at the wrist-camera resolution on ``device`` and what its checkpoint held (None
    without one); (None, None) for the oracle and the ConvNet."""
    if not cfg.method.pixels or convnet_settings(cfg) is not None:
        return None, None
    mae, info = build_mae_with_info(cfg.encoder.name, checkpoint=cfg.encoder.checkpoint, img_size=cfg.scale.image_size)
    return mae.to(device), info


def frozen_encoder_fingerprint(cfg: TrainConfig, mae: MaskedAutoencoderViT | None) -> str | None:
    """The fingerprint of an MAE that training never changes and the config rebuilds (no TTT, weights from a
    checkpoint file): a training checkpoint leaves such weights out. None for any other."""
    if mae is None or cfg.method.ttt is not None or cfg.encoder.checkpoint is None:
        return None
    return weights_fingerprint(mae.state_dict())


def check_frozen_encoder(cfg: TrainConfig, mae: MaskedAutoencoderViT, fingerprint: str) -> None:
    """``mae`` (built from ``cfg``) holds the weights a checkpoint left out by their ``fingerprint``."""
    if weights_fingerprint(mae.state_dict()) != fingerprint:
        raise ConfigError(
            f"encoder.checkpoint={cfg.encoder.checkpoint!r}: its weights are not the frozen encoder's the run was "
            "trained with (its checkpoint keeps their fingerprint); expected the same file"
        )


def trained_mae(cfg: TrainConfig, state: dict, device: torch.device) -> MaskedAutoencoderViT | None:
    """The run's MAE with the weights training ended with (``state``: :meth:`RunDir.model_state`): the
    checkpoint's, or the config's own for an encoder training kept frozen; None for the oracle."""
    mae, _ = mae_from_config(cfg, device)
    if mae is None:
        return None
    if state[FROZEN_ENCODER] is None:
        mae.load_state_dict(state["mae"])
    else:
        check_frozen_encoder(cfg, mae, state[FROZEN_ENCODER])
    return mae


def convnet_settings(cfg: TrainConfig) -> dict | None:
    """``method.convnet`` as :class:`~ttt_mc.models.convnet.ScratchConvNet`'s keywords; None for the ViT and the
    oracle."""
    convnet = cfg.method.convnet
    if convnet is None:
        return None
    return {
        "channels": convnet.channels,
        "kernels": list(convnet.kernels),
        "stride": convnet.stride,
        "min_output": convnet.min_output,
    }


def policy_from_config(
    cfg: TrainConfig,
    env: EnvBase,
    mae: MaskedAutoencoderViT | None,
    device: torch.device,
    compile_encoder: str | None = None,
    compile_sizes: tuple[int, ...] = (),
) -> PolicyModules:
    """The actor-critic of ``cfg.ppo`` over ``env``'s observations (through ``mae.encoder`` for pixels);
    ``compile_encoder``, ``compile_sizes``: see :func:`~ttt_mc.assembly.builders.build_policy`."""
    ppo = cfg.ppo
    return build_policy(
        env,
        mae,
        embed_dim=ppo.embed_dim,
        hidden_sizes=ppo.hidden_sizes,
        init_log_std=ppo.init_log_std,
        autocast=cfg.autocast,
        device=device,
        shared_embedding=ppo.shared_embedding,
        image_feature=ppo.image_feature,
        joint_input=ppo.joint_input,
        compile_encoder=compile_encoder,
        compile_sizes=compile_sizes,
        convnet=convnet_settings(cfg),
    )


def loss_from_config(cfg: TrainConfig, policy: PolicyModules) -> tuple[ClipPPOLoss, GAE]:
    """ClipPPOLoss and GAE with ``cfg.ppo``'s settings."""
    ppo = cfg.ppo
    return build_loss(
        policy,
        clip_epsilon=ppo.clip_epsilon,
        entropy_coeff=ppo.entropy_coeff,
        value_coeff=ppo.value_coeff,
        gamma=ppo.gamma,
        gae_lambda=ppo.gae_lambda,
    )


def augmentation_from_config(cfg: TrainConfig) -> Augmentation | None:
    """``method.augment`` with ``method.augmentation``'s settings at the run's frame size (the overlay's photo bank
    drawn from the run's seed); None without augmentation. Training's only: evaluation never augments."""
    return augmentation_from_settings(cfg.method.augment, cfg.method.augmentation, cfg.scale.image_size, cfg.seed)


def augmentation_from_settings(
    kind: str, settings: AugmentationConfig, image_size: int, seed: int
) -> Augmentation | None:
    """The augmentation ``kind`` with ``settings`` (``conf/augmentation``) for frames of ``image_size`` px, the
    overlay's photo bank drawn from ``seed``: what training builds, and what the probe's augmented read-outs see."""
    return build_augmentation(
        kind,
        image_size=image_size,
        shift_pad_at_84=settings.shift_pad_at_84,
        jitter=(settings.brightness, settings.contrast, settings.saturation, settings.hue),
        overlay_alpha=settings.overlay_alpha,
        overlay_photos=settings.overlay_photos,
        seed=seed,
    )


def ttt_hook_from_config(cfg: TrainConfig, mae: MaskedAutoencoderViT | None, buffer: ReplayBuffer) -> TTTHook | None:
    """The training loop's TTT hook: ``method.ttt``'s settings on ``buffer``'s pixels, seeded by the run; None when
    the encoder does not adapt."""
    settings = cfg.method.ttt
    if settings is None:
        return None
    return TTTHook(mae, buffer, settings, autocast=cfg.autocast, seed=cfg.seed)
