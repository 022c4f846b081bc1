"""Small builders with explicit arguments (TorchRL sota-implementations style): env, policy, loss, buffer.

Keys written into every collected batch:
``image_feature`` (pixel methods: the encoder's pre-norm CLS token, or its patch tokens with
``image_feature="patch_grid"``, computed once per step and cached),
``image_feature`` is the trained ConvNet's output instead with ``method.convnet`` (``scratch_conv``), recomputed
from ``pixels`` wherever the policy runs; ``augmented_image_feature`` (training with ``method.augment`` on a frozen
or adapting ViT: the feature of one augmented view of the frame, by the encoder of the moment),
``embedding`` (image projection + joint embedding, or the oracle state; ``value_embedding`` too when the critic
has its own), ``loc``/``scale``/``action``/
``action_log_prob`` (actor), ``state_value`` (critic).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import torch
from tensordict.nn import TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.data.replay_buffers.samplers import SamplerWithoutReplacement
from torchrl.envs import EnvBase, RewardSum, TransformedEnv
from torchrl.modules import ActorValueOperator, IndependentNormal, ProbabilisticActor, ValueOperator
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE
from torchrl.record.loggers import Logger, get_logger

from ttt_mc.augment import Augmentation
from ttt_mc.envs import make_env
from ttt_mc.envs.backend import SimBackend
from ttt_mc.envs.factory import scene_options
from ttt_mc.models import CheckpointInfo, MaskedAutoencoderViT
from ttt_mc.models.convnet import ScratchConvNet
from ttt_mc.models.policy import (
    FrozenFeatureExtractor,
    GaussianActorHead,
    ImageProjector,
    JointEmbedder,
    ValueHead,
)
from ttt_mc.pretrain import warmup_decoder

if TYPE_CHECKING:
    from ttt_mc.envs.task_config import TaskConfig


def task_options(task: TaskConfig) -> dict:
    """``make_env`` keywords of a task config: its scene options (null ones dropped) and its ``reward_scales``."""
    options = scene_options(task)
    if task.reward_scales is not None:
        options["reward_scales"] = dict(task.reward_scales)
    return options


def build_env(
    task: str,
    *,
    num_envs: int,
    image_size: int,
    pixels: bool,
    seed: int,
    num_workers: int | str,
    physics_threads: int | str = 1,
    pin_memory: bool = False,
    options: dict | None = None,
    backend: str = "mujoco",
    device: str | torch.device = "cpu",
) -> TransformedEnv:
    """The batched PixMC task, with a per-episode return (``episode_reward``).

    ``backend="mujoco"``: on the CPU, physics with ``physics_threads``, ``num_workers`` render processes;
    ``pin_memory``: pixels in page-locked memory, so that the collector's one copy per step to a CUDA policy is
    asynchronous. ``backend="warp"``: MuJoCo Warp, physics and frames on ``device`` (those three unused).
    """
    if backend == "mujoco":
        sim = {"num_workers": num_workers, "physics_threads": physics_threads, "pin_memory": pin_memory}
    else:
        sim = {"device": device, "backend": sim_backend(backend)}
    env = make_env(task, num_envs, image_size, pixels=pixels, seed=seed, **sim, **(options or {}))
    return TransformedEnv(env, RewardSum())


def sim_backend(name: str) -> SimBackend:
    """The simulator backend ``sim.backend=name`` selects other than MuJoCo (``warp``: the ``warp`` extra)."""
    if name != "warp":
        raise ValueError(f"unknown sim backend {name!r}; expected 'mujoco' or 'warp'")
    from ttt_mc.sim_warp.backend import WarpBackend  # only here: MuJoCo Warp is an optional extra

    return WarpBackend()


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


def random_action_frames(env: EnvBase, count: int) -> torch.Tensor:
    """``count`` uint8 wrist frames (N, 3, H, W) of a random-action rollout of the batched ``env``.

    Frames are taken time-major (all envs at step 0, then step 1, ...), so one env's frames are not consecutive.
    """
    num_envs = env.batch_size[0]
    with torch.no_grad():
        rollout = env.rollout(-(-count // num_envs), break_when_any_done=False)
    pixels = rollout["pixels"].transpose(0, 1)
    return pixels.reshape(-1, *pixels.shape[-3:])[:count]


def warm_up_decoder_if_missing(
    mae: MaskedAutoencoderViT, info: CheckpointInfo | None, env: EnvBase, *, frames: int, steps: int, autocast: bool
) -> list[float]:
    """TTT needs a decoder that reconstructs; an encoder-only checkpoint (``info``) gets one trained on task frames.

    The ``frames`` come from a random-action rollout of ``env``; the encoder stays frozen (``warmup_decoder``
    warns that it runs). Returns the warm-up losses (empty when the checkpoint had a decoder).
    """
    if info is None or info.has_decoder:
        return []
    reason = f"{info.path} has no decoder"
    return warmup_decoder(mae, random_action_frames(env, frames), steps, bf16=autocast, reason=reason)


def image_module(
    env: EnvBase,
    mae: MaskedAutoencoderViT | None,
    embed_dim: int,
    image_key: str,
    image_feature: str,
    convnet: Mapping | None,
) -> TensorDictModule:
    """``image_feature`` -> the image projection under ``image_key``; with ``convnet`` (ScratchConvNet's settings)
    pixels -> a ConvNet trained by PPO -> ``image_feature`` first, then a fresh LayerNorm and the projection."""
    if convnet is None:
        num_tokens = 1 if image_feature == "cls" else mae.encoder.num_patches
        projector = ImageProjector(mae.encoder.norm, embed_dim, num_tokens)
        return TensorDictModule(projector, ["image_feature"], [image_key])
    net = ScratchConvNet(env.observation_spec["pixels"].shape[-1], **convnet)
    return TensorDictSequential(
        TensorDictModule(net, ["pixels"], ["image_feature"]),
        TensorDictModule(ImageProjector(nn.LayerNorm(net.out_dim), embed_dim), ["image_feature"], [image_key]),
    )


def embedding_module(
    env: EnvBase,
    mae: MaskedAutoencoderViT | None,
    embed_dim: int,
    out_key: str,
    image_feature: str = "cls",
    convnet: Mapping | None = None,
    joint_input: str = "proprio",
) -> TensorDictModule:
    """What the heads read, written under ``out_key``: image projection beside the joint embedding of ``env``'s
    ``joint_input`` (pixels, through the ViT's cached feature or the ConvNet), or the oracle state itself."""
    if mae is None and convnet is None:
        return TensorDictModule(nn.Identity(), in_keys=["state"], out_keys=[out_key])
    joint_dim = env.observation_spec[joint_input].shape[-1]
    image_key, joint_key = f"{out_key}_image", f"{out_key}_joint"
    return TensorDictSequential(
        image_module(env, mae, embed_dim, image_key, image_feature, convnet),
        TensorDictModule(JointEmbedder(joint_dim, embed_dim), [joint_input], [joint_key]),
        TensorDictModule(ConcatEmbeddings(), [image_key, joint_key], [out_key]),
    )


def build_policy(
    env: EnvBase,
    mae: MaskedAutoencoderViT | None,
    *,
    embed_dim: int,
    hidden_sizes: Sequence[int],
    init_log_std: float,
    autocast: bool,
    device: torch.device,
    shared_embedding: bool = True,
    image_feature: str = "cls",
    joint_input: str = "proprio",
    compile_encoder: str | None = None,
    compile_sizes: tuple[int, ...] = (),
    convnet: Mapping | None = None,
) -> PolicyModules:
    """Actor-critic: pixels + proprio through ``mae.encoder`` when ``mae`` is given, through a ConvNet trained by
    PPO with ``convnet`` (:class:`ScratchConvNet`'s settings; no feature extractor then), else the oracle state.

    ``shared_embedding`` (MVP): actor and critic read one image projection and joint embedding, which the value
    loss trains too; otherwise the critic has its own (``value_embedding``) and the actor's is trained by the
    policy loss alone. ``image_feature``: what the image projection reads, MVP's ``"cls"`` token or every patch
    token side by side (``"patch_grid"``). ``joint_input``: what the joint embedding reads, ``"proprio"`` (MVP) or
    the whole oracle state (``"state"``, a diagnostic). ``compile_encoder``: the fast path's compiled encoder forward
    (:class:`FrozenFeatureExtractor`'s ``compile``, a graph for each batch size of ``compile_sizes``), None for the
    exact eager one.
    """
    action_dim = env.action_spec.shape[-1]
    if convnet is not None:
        feature_extractor, head_dim = None, 2 * embed_dim
    elif mae is None:
        feature_extractor, head_dim = None, env.observation_spec["state"].shape[-1]
    else:
        feature_extractor = TensorDictModule(
            FrozenFeatureExtractor(
                mae.encoder,
                autocast=autocast,
                feature=image_feature,
                compile=compile_encoder,
                compile_sizes=compile_sizes,
            ),
            in_keys=["pixels"],
            out_keys=["image_feature"],
        )
        head_dim = 2 * embed_dim
    value_key = "embedding" if shared_embedding else "value_embedding"
    common = embedding_module(env, mae, embed_dim, "embedding", image_feature, convnet, joint_input)
    actor_head = TensorDictModule(
        GaussianActorHead(head_dim, action_dim, hidden_sizes, init_log_std),
        in_keys=["embedding"],
        out_keys=["loc", "scale"],
    )

    def gaussian(module: TensorDictModule) -> ProbabilisticActor:
        return ProbabilisticActor(
            module, in_keys=["loc", "scale"], distribution_class=IndependentNormal, return_log_prob=True
        )

    value_head = ValueOperator(ValueHead(head_dim, hidden_sizes), in_keys=[value_key])
    if shared_embedding:
        actor_critic = ActorValueOperator(common, gaussian(actor_head), value_head).to(device)
        actor, critic = actor_critic.get_policy_operator(), actor_critic.get_value_operator()
    else:
        actor = gaussian(TensorDictSequential(common, actor_head)).to(device)
        value_embedding = embedding_module(env, mae, embed_dim, value_key, image_feature, convnet, joint_input)
        critic = TensorDictSequential(value_embedding, value_head).to(device)
    rollout = actor if feature_extractor is None else TensorDictSequential(feature_extractor, actor)
    return PolicyModules(actor, critic, rollout, feature_extractor, mae)


AUGMENTED_FEATURE_KEY = "augmented_image_feature"


class AugmentedFeature(nn.Module):
    """uint8 pixels -> ``extractor``'s feature of one ``augmentation`` of them, without gradients (the frozen or
    adapting ViT's, as it is at collection time)."""

    def __init__(self, extractor: nn.Module, augmentation: Augmentation) -> None:
        super().__init__()
        self.extractor, self.augmentation = extractor, augmentation

    @torch.no_grad()
    def forward(self, pixels: torch.Tensor) -> torch.Tensor:
        return self.extractor(self.augmentation(pixels))


def collection_policy(policy: PolicyModules, augmentation: Augmentation | None) -> TensorDictModule:
    """The training collector's policy: ``rollout_policy``, which also writes ``augmented_image_feature`` beside the
    clean feature when ``augmentation`` trains over a cached feature (the actor acts on the clean one).

    The ConvNet's augmentation happens in the loss instead, and evaluation always runs ``rollout_policy``."""
    if augmentation is None or policy.feature_extractor is None:
        return policy.rollout_policy
    augmented = TensorDictModule(
        AugmentedFeature(policy.feature_extractor.module, augmentation), ["pixels"], [AUGMENTED_FEATURE_KEY]
    )
    return TensorDictSequential(policy.feature_extractor, augmented, policy.actor)


def build_loss(
    policy: PolicyModules,
    *,
    clip_epsilon: float,
    entropy_coeff: float,
    value_coeff: float,
    gamma: float,
    gae_lambda: float,
) -> tuple[ClipPPOLoss, GAE]:
    """ClipPPOLoss (PixMC: no entropy bonus, unclipped L2 value loss x ``value_coeff``) and its GAE estimator.

    The loss also reports the diagnostics CleanRL logs: ``kl_approx``, ``clip_fraction``, ``entropy`` and
    ``explained_variance``.
    """
    loss = ClipPPOLoss(
        actor_network=policy.actor,
        critic_network=policy.critic,
        clip_epsilon=clip_epsilon,
        entropy_bonus=True,  # computes "entropy" for the logs; it adds to the loss only when entropy_coeff > 0
        entropy_coeff=entropy_coeff,
        critic_coeff=value_coeff,
        loss_critic_type="l2",
        normalize_advantage=False,  # normalised over the whole batch instead, as MVP does
        log_explained_variance=True,
    )
    gae = GAE(gamma=gamma, lmbda=gae_lambda, value_network=policy.critic, average_gae=False)
    return loss, gae


def build_buffer(frames_per_batch: int, minibatches: int, device: torch.device) -> TensorDictReplayBuffer:
    """One iteration's batch, read back in ``minibatches`` sequential minibatches (MVP's sampler)."""
    return TensorDictReplayBuffer(
        storage=LazyTensorStorage(frames_per_batch, device=device),
        sampler=SamplerWithoutReplacement(shuffle=False),
        batch_size=frames_per_batch // minibatches,
    )


def build_collector(
    env: EnvBase, policy: TensorDictModule, *, frames_per_batch: int, device: torch.device, total_frames: int = -1
) -> Collector:
    """TorchRL's single-process collector: physics and rendering on the env's device (the CPU for MuJoCo), the
    policy on ``device``.

    ``total_frames=-1``: endless; the loop decides when to stop (a resumed run continues the same iterator).
    """
    return Collector(
        env,
        policy,
        frames_per_batch=frames_per_batch,
        total_frames=total_frames,
        device=device,
        env_device=env.device,
        storing_device=device,
        auto_register_policy_transforms=False,
    )


def build_logger(kind: str, run_root: Path, *, state: Mapping | None = None) -> Logger | None:
    """A TorchRL logger writing under ``run_root/logs`` (``none``: metrics.csv only); ``state`` resumes one.

    The logger gets the same numbers as ``metrics.csv``, which stays the run's tidy table.

    TensorBoard and W&B need the optional extras (``pip install "ttt-mc[tensorboard]"`` or ``[wandb]``).
    """
    if kind == "none":
        return None
    name, experiment = (run_root / "logs", run_root.name) if kind == "wandb" else (run_root, "logs")
    if state is not None and "log_dir" in state:  # where the run is now: a folder resumed elsewhere logs there
        state = {**state, "log_dir": str(name)}
    return get_logger(kind, logger_name=str(name), experiment_name=experiment, state_dict=state)
