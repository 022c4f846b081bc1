"""The training config: one dataclass per Hydra group, read by OmegaConf, and the checks types cannot express.

:func:`validate_config` reads a composed config into :class:`TrainConfig` (:func:`ttt_mc.typed_config.typed_config`:
types, missing values, unknown keys and each field's range), then checks what the values must agree on (task scene
options, reward terms, minibatches, the encoder's patch size and checkpoint, the device, the CPUs, the run folder
of ``resume``) and whether the run fits in memory (:mod:`ttt_mc.assembly.memory`). Every failure is one
:class:`ConfigError` line naming the key, the value and what was expected. The defaults live in ``conf/``; a key
added there needs its field here (unknown keys are refused, so a typo never passes silently).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass

from omegaconf import DictConfig

from ttt_mc.assembly.memory import check_memory
from ttt_mc.augment import AUGMENTS
from ttt_mc.devices import available_cpus, resolve_device
from ttt_mc.envs.factory import scene_options, task_with_options
from ttt_mc.envs.task_config import TaskConfig
from ttt_mc.envs.tasks import TASKS
from ttt_mc.errors import ConfigError
from ttt_mc.models.checkpoints import CheckpointError, check_checkpoint
from ttt_mc.models.convnet import conv_sizes
from ttt_mc.models.encoder_config import EncoderConfig
from ttt_mc.models.mae import SIZES
from ttt_mc.models.policy import IMAGE_FEATURES
from ttt_mc.ttt.settings import TTTSettings
from ttt_mc.typed_config import (
    MAX_COUNT,
    count,
    count_or,
    one_of,
    setting,
    typed_config,
    unit_interval,
)

SEED_LIMIT = 2**32  # numpy's seed range
LR_SCHEDULES = ("cos", "constant")
PERF_PATHS = ("fast", "exact")  # perf: the fast path, or the reference path bit for bit
LOGGERS = ("csv", "tensorboard", "wandb", "none")  # TorchRL loggers under <run>/logs; metrics.csv is always written
# ppo.joint_input: the env key a pixel policy's joint embedding reads, its proprioception (MVP) or the whole oracle
# state (proprioception and the task's objects), a diagnostic that tells what the pixels miss from what control needs
JOINT_INPUTS = ("proprio", "state")
CONSISTENCIES = ("paper", "drac", "svea")  # method.augmentation.consistency; paper: svea for overlay, else drac
NONNEGATIVE = ("a number >= 0", lambda value: value >= 0)


@dataclass(kw_only=True)
class AugmentationConfig:
    """``method.augmentation`` (``conf/augmentation``): the settings of ``method.augment`` and its consistency term.

    drac (Raileanu et al. 2021): the PPO loss on the clean frames, plus ``policy_weight`` x KL(pi(clean) || pi(aug))
    and ``value_weight`` x (V(aug) - V(clean))^2, the clean side held fixed; svea (Hansen et al. 2021): the PPO loss
    on both views, ``clean_weight`` x clean + ``augmented_weight`` x augmented."""

    consistency: str = one_of(CONSISTENCIES)
    policy_weight: float = setting(*NONNEGATIVE)
    value_weight: float = setting(*NONNEGATIVE)
    clean_weight: float = setting(*NONNEGATIVE)
    augmented_weight: float = setting(*NONNEGATIVE)
    shift_pad_at_84: int = count()
    brightness: float = unit_interval(low_open=False)
    contrast: float = unit_interval(low_open=False)
    saturation: float = unit_interval(low_open=False)
    hue: float = setting("a number in [0, 0.5] (a fraction of a turn)", lambda value: 0 <= value <= 0.5)
    overlay_alpha: float = unit_interval()
    overlay_photos: int = count()

    def consistency_for(self, augment: str) -> str:
        """The consistency term ``augment`` trains with: ``consistency``, or its paper's (``paper``)."""
        if self.consistency != "paper":
            return self.consistency
        return "svea" if augment == "overlay" else "drac"


@dataclass(kw_only=True)
class ConvNetConfig:
    """``method.convnet``: the ConvNet trained end to end by PPO (``method=scratch_conv``;
    :class:`~ttt_mc.models.convnet.ScratchConvNet`)."""

    channels: int = count()
    kernels: list[int] = setting(
        "a non-empty list of odd kernel sizes", lambda sizes: bool(sizes) and all(0 < k < 64 and k % 2 for k in sizes)
    )
    stride: int = count()
    min_output: int = count()  # layers are stacked while the feature map stays at least this wide


@dataclass(kw_only=True)
class MethodConfig:
    """``conf/method``: what the policy sees, whether the encoder adapts, and how training augments the frames."""

    name: str
    pixels: bool
    ttt: TTTSettings | None  # null: the encoder does not adapt
    convnet: ConvNetConfig | None  # null: the pixels go through the pre-trained ViT of ``encoder``
    augment: str = one_of(AUGMENTS)  # never at evaluation
    augmentation: AugmentationConfig


@dataclass(kw_only=True)
class ScaleConfig:
    """``conf/scale``: how big a run is (cpu or paper preset)."""

    name: str
    num_envs: int = count()
    horizon: int = count()
    image_size: int = count()  # the wrist-camera resolution, which the encoder is built at
    iterations: int | None = count()  # null: the task's PixMC iteration count
    num_workers: int | str = count_or("auto")  # render worker processes; auto: one per available core
    physics_threads: int | str = count_or("auto")  # MuJoCo threads stepping the batch; auto: all available cores
    checkpoint_every: int = count()
    threads: int | None = count()

    @property
    def frames_per_batch(self) -> int:
        return self.num_envs * self.horizon


@dataclass(kw_only=True)
class PPOConfig:
    """``ppo``: PixMC's PPO settings."""

    clip_epsilon: float = unit_interval()
    gamma: float = unit_interval()
    gae_lambda: float = unit_interval(low_open=False)
    value_coeff: float = setting("a number >= 0", lambda value: value >= 0)
    entropy_coeff: float = setting("a number >= 0", lambda value: value >= 0)
    max_grad_norm: float = setting("a number > 0", lambda value: value > 0)
    epochs: int = count()
    minibatches: int = count()
    lr_schedule: str = one_of(LR_SCHEDULES)
    init_log_std: float = setting("a number in [-10, 10]", lambda value: -10 <= value <= 10)
    embed_dim: int = count()
    shared_embedding: bool
    image_feature: str = one_of(IMAGE_FEATURES)
    joint_input: str = one_of(JOINT_INPUTS)
    hidden_sizes: list[int] = setting(
        "a non-empty list of positive integers", lambda sizes: bool(sizes) and all(0 < s <= MAX_COUNT for s in sizes)
    )
    timeout_is_terminal: bool
    success_window: int = count()


@dataclass(kw_only=True)
class EvalConfig:
    """``eval``: the periodic deterministic evaluation (mean action) on a separate env."""

    every: int = count(minimum=0)  # 0: never
    episodes: int = count()


SIM_BACKENDS = ("mujoco", "warp")


@dataclass
class SimConfig:
    """``sim``: which simulator steps the envs (``warp``: MuJoCo Warp, ``pip install ".[warp]"``, docs/warp.md)."""

    backend: str = one_of(SIM_BACKENDS)


@dataclass(kw_only=True)
class TrainConfig:
    """``conf/config.yaml``: one training run (fields in the order ``config.yaml`` composes them)."""

    task: TaskConfig
    method: MethodConfig
    encoder: EncoderConfig
    scale: ScaleConfig
    seed: int = setting("an integer in [0, 2**32)", lambda value: 0 <= value < SEED_LIMIT)
    device: str = setting("auto, cpu, cuda or cuda:N")
    resume: str | None = setting("a run folder or null")
    progress: bool
    autocast: bool
    perf: str = one_of(PERF_PATHS)
    feature_moments_frames: int = count(minimum=2)
    ppo: PPOConfig
    eval: EvalConfig
    sim: SimConfig
    logger: str = one_of(LOGGERS)

    @property
    def fast(self) -> bool:
        """``perf=fast``: the lean PPO update and the compiled encoder."""
        return self.perf == "fast"


# ---- checks across values ----


def total_iterations(cfg: DictConfig | TrainConfig) -> int:
    """The scale preset's iteration count, or the task's PixMC count when the preset leaves it null."""
    return int(cfg.scale.iterations if cfg.scale.iterations is not None else cfg.task.iterations)


def check_method_and_encoder(config: TrainConfig) -> None:
    """TTT needs pixels and the ViT; augmentation and a ConvNet need pixels; a pixel run needs an image size the
    encoder and the renderer can take."""
    from ttt_mc.envs.constants import OFFSCREEN_MAX_PX

    method, scale = config.method, config.scale
    if method.ttt is not None and not method.pixels:
        raise ConfigError(f"method.pixels=false: method {method.name!r} adapts the encoder (method.ttt), expected true")
    if method.ttt is not None and method.convnet is not None:
        raise ConfigError(f"method.convnet: method {method.name!r} adapts the ViT encoder (method.ttt), expected null")
    for key, used in (("augment", method.augment != "none"), ("convnet", method.convnet is not None)):
        if used and not method.pixels:
            raise ConfigError(f"method.pixels=false: method.{key} needs pixels, expected true")
    depth = SIZES[config.encoder.name].depth
    if method.ttt is not None and method.ttt.trainable == "last_blocks" and method.ttt.last_blocks > depth:
        raise ConfigError(
            f"method.ttt.last_blocks={method.ttt.last_blocks}: expected at most {config.encoder.name}'s {depth} blocks"
        )
    if not method.pixels:
        return
    if method.convnet is not None:  # no ViT: the encoder group is not read
        convnet = method.convnet
        if not conv_sizes(scale.image_size, convnet.kernels, convnet.stride, convnet.min_output):
            raise ConfigError(
                f"method.convnet: no convolution of kernels {list(convnet.kernels)} and stride {convnet.stride} "
                f"leaves a map of at least {convnet.min_output} px at scale.image_size={scale.image_size}; "
                "expected a larger frame"
            )
        return
    patch = SIZES[config.encoder.name].patch_size
    if scale.image_size % patch:
        raise ConfigError(
            f"scale.image_size={scale.image_size}: expected a multiple of {config.encoder.name}'s patch size {patch}"
        )
    if scale.image_size > OFFSCREEN_MAX_PX:
        raise ConfigError(
            f"scale.image_size={scale.image_size}: expected at most {OFFSCREEN_MAX_PX} (the scene's offscreen buffer)"
        )
    checkpoint = config.encoder.checkpoint
    if checkpoint is not None:
        try:
            check_checkpoint(config.encoder.name, checkpoint, scale.image_size)
        except CheckpointError as error:
            expected = f"expected a {config.encoder.name} checkpoint"
            raise ConfigError(f"encoder.checkpoint={checkpoint!r}: {expected} ({error})") from None


def check_scale(config: TrainConfig) -> None:
    """Minibatches that split the batch evenly; workers and threads that the CPUs can run."""
    frames = config.scale.num_envs * config.scale.horizon
    if frames % config.ppo.minibatches:
        raise ConfigError(
            f"ppo.minibatches={config.ppo.minibatches}: expected a divisor of scale.num_envs x scale.horizon = {frames}"
        )
    cpus = available_cpus()
    for name in ("num_workers", "physics_threads", "threads"):
        value = getattr(config.scale, name)
        if isinstance(value, int) and value > cpus:
            raise ConfigError(f"scale.{name}={value}: expected at most the {cpus} CPU cores of this machine")


def validate_config(cfg: DictConfig | Mapping) -> TrainConfig:
    """The typed config of ``cfg``, or a :class:`ConfigError` naming the first bad value; nothing is written."""
    config = typed_config(TrainConfig, cfg)
    device = resolve_device(config.device)
    if config.task.name not in TASKS:
        raise ConfigError(f"task.name={config.task.name!r}: expected one of {', '.join(sorted(TASKS))}")
    try:  # the scene options and reward scales, read by the envs' own reader (what make_env applies)
        task_with_options(config.task.name, scene_options(config.task), config.task.reward_scales)
    except ValueError as error:
        raise ConfigError(f"task.env, task.reward_scales: {error}") from None
    check_method_and_encoder(config)
    check_scale(config)
    if config.resume is not None:
        from ttt_mc.assembly.run_dir import check_resume  # run_dir reads a run's config into TrainConfig

        check_resume(cfg, config.resume)
        if config.sim.backend == "warp":
            raise ConfigError(
                f"resume={config.resume!r} with sim.backend=warp: a MuJoCo Warp run does not resume exactly (its GPU "
                "reductions are not bit-deterministic, and nothing checks the restore); start a new run, or train "
                "on sim.backend=mujoco"
            )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_memory(config, device)
    return config
