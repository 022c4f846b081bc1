"""The training config's schema, one dataclass per Hydra group, and the checks run before any work starts.

Each field carries its type and, where a type is not enough, the rule its value must meet. ``validate_config``
walks a composed config against the schema (missing values, wrong types, unknown keys, out-of-range values),
then checks what the values must agree on (task scene options, reward terms, minibatches, the encoder's patch
size and checkpoint, the run folder of ``resume``) and whether the run fits in memory. Every failure is one
:class:`ConfigError` line naming the key, the value and what was expected. The defaults live in ``conf/``; a key
added there needs its field here (unknown keys are refused, so a typo never passes silently).
"""

from __future__ import annotations

import dataclasses
import math
import os
import types
import typing
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from ttt_mc._openmp import SPIN_COUNT
from ttt_mc.devices import available_cpus, resolve_device
from ttt_mc.errors import ConfigError
from ttt_mc.models.checkpoints import BUILTIN, CheckpointError, check_checkpoint
from ttt_mc.models.mae import SIZES, ViTSize
from ttt_mc.models.policy import IMAGE_FEATURES
from ttt_mc.ttt.adaptation import OPTIMIZERS

MAX_COUNT = 10**9  # counts beyond this are typos (1e12), not settings
SEED_LIMIT = 2**32  # numpy's seed range
MEMORY_HEADROOM = 0.9  # refuse a run whose estimate exceeds this fraction of the free memory
RENDER_WORKER_BYTES = 512 * 2**20  # one spawned render process, libraries included (benchmarks/soak.py --peak)
LR_SCHEDULES = ("cos", "constant")
LOGGERS = ("csv", "tensorboard", "wandb", "none")  # TorchRL loggers under <run>/logs; metrics.csv is always written
MISSING = "???"  # OmegaConf's mark of a mandatory value left unset


@dataclass(frozen=True)
class Rule:
    """What a value must be, in words for the error message, and the test it must pass."""

    expected: str
    accepts: Callable[[Any], bool]


def setting(expected: str, accepts: Callable[[Any], bool] = lambda value: True, **kwargs: Any) -> Any:
    """A schema field with its rule (``kwargs`` go to ``dataclasses.field``, e.g. a default)."""
    return field(metadata={"rule": Rule(expected, accepts)}, **kwargs)


def count(minimum: int = 1) -> Any:
    word = "a positive integer" if minimum == 1 else f"an integer >= {minimum}"
    return setting(f"{word} (at most 1e9)", lambda value: minimum <= value <= MAX_COUNT)


def unit_interval(low_open: bool = True, high_open: bool = False) -> Any:
    text = f"a number in {'(' if low_open else '['}0, 1{')' if high_open else ']'}"
    return setting(text, lambda v: (v > 0 if low_open else v >= 0) and (v < 1 if high_open else v <= 1))


def learning_rate() -> Any:
    return setting("a learning rate in (0, 1]", lambda value: 0 < value <= 1)


def count_or(word: str) -> Any:
    """A positive integer or the keyword ``word`` (``auto``, ``epoch``)."""
    return setting(
        f"a positive integer (at most 1e9) or {word!r}",
        lambda value: value == word or (_is_instance(int, value) and 1 <= value <= MAX_COUNT),
    )


def one_of(names: tuple[str, ...] | list[str]) -> Any:
    return setting(f"one of {', '.join(names)}", lambda value: value in names)


@dataclass(kw_only=True)
class TaskConfig:
    """``conf/task``: which PixMC task, its PixMC training numbers, its scene options and reward scales."""

    name: str  # checked against the task registry (ttt_mc.envs.tasks)
    iterations: int = count()
    lr_state: float = learning_rate()
    lr_pixels: float = learning_rate()
    env: dict[str, Any] = setting("a mapping of scene options", default_factory=dict)
    reward_scales: dict[str, float] | None = setting("a mapping of reward term names to numbers", default=None)


@dataclass(kw_only=True)
class TTTConfig:
    """``method.ttt``: the test-time-training hook and the decoder warm-up for encoder-only checkpoints."""

    enabled: bool
    every_k: int = count()
    steps: int | str = count_or("epoch")  # epoch: one pass over the batch just collected
    batch_size: int = count()
    mask_ratio: float = unit_interval(high_open=True)
    optimizer: str = one_of(OPTIMIZERS)
    lr: float = learning_rate()
    decoder_warmup_steps: int = count(minimum=0)
    decoder_warmup_frames: int = count()


@dataclass(kw_only=True)
class MethodConfig:
    """``conf/method``: what the policy sees and whether the encoder adapts."""

    name: str
    pixels: bool
    ttt: TTTConfig | None


@dataclass(kw_only=True)
class EncoderConfig:
    """``conf/encoder``: the ViT size and the checkpoint it starts from (the resolution is ``scale.image_size``)."""

    name: str = one_of(list(SIZES))
    checkpoint: str | None = setting(f"a checkpoint file, {BUILTIN!r} or null")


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


@dataclass(kw_only=True)
class TrainConfig:
    """``conf/config.yaml``: one training run."""

    seed: int = setting("an integer in [0, 2**32)", lambda value: 0 <= value < SEED_LIMIT)
    device: str = setting("auto, cpu, cuda or cuda:N")
    resume: str | None = setting("a run folder or null")
    progress: bool
    autocast: bool
    task: TaskConfig
    method: MethodConfig
    encoder: EncoderConfig
    scale: ScaleConfig
    ppo: PPOConfig
    eval: EvalConfig
    logger: str = one_of(LOGGERS)


# ---- the schema walk: types, missing values, unknown keys, rules ----


class _WrongType(Exception):
    """Raised inside :func:`_typed` and reported by the caller with the field's rule."""


TYPE_WORDS = {bool: "true or false", int: "an integer", float: "a finite number", str: "a string"}


def _is_instance(kind: type, value: object) -> bool:
    if kind is bool:
        return isinstance(value, bool)
    if kind is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if kind is float:
        return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    return isinstance(value, kind)


def _optional_part(annotation: Any) -> tuple[Any, bool]:
    """``X | None`` -> (X, True); anything else -> (annotation, False)."""
    if isinstance(annotation, types.UnionType) or typing.get_origin(annotation) is typing.Union:
        args = [arg for arg in typing.get_args(annotation) if arg is not type(None)]
        if len(args) == 1:
            return args[0], True
    return annotation, False


def _describe(annotation: Any) -> str:
    inner, optional = _optional_part(annotation)
    if dataclasses.is_dataclass(inner):
        text = f"a group of settings ({', '.join(f.name for f in dataclasses.fields(inner))})"
    elif typing.get_origin(inner) is list:
        text = "a list"
    elif typing.get_origin(inner) is dict:
        text = "a mapping"
    else:
        text = TYPE_WORDS.get(inner, str(inner))
    return f"{text} or null" if optional else text


def _typed(annotation: Any, value: object, key: str) -> object:
    """``value`` checked against ``annotation`` (nested dataclasses are parsed); raises :class:`_WrongType`."""
    inner, optional = _optional_part(annotation)
    if inner is Any:
        return value
    if value is None:
        if optional:
            return None
        raise _WrongType
    if dataclasses.is_dataclass(inner):
        return parse_schema(inner, value, key)
    origin = typing.get_origin(inner)
    if origin is list:
        if not isinstance(value, list):
            raise _WrongType
        (item,) = typing.get_args(inner)
        return [_typed(item, entry, f"{key}[{i}]") for i, entry in enumerate(value)]
    if origin is dict:
        if not isinstance(value, Mapping) or not all(isinstance(name, str) for name in value):
            raise _WrongType
        _, item = typing.get_args(inner)
        return {name: _typed(item, entry, f"{key}.{name}") for name, entry in value.items()}
    if not _is_instance(inner, value):
        raise _WrongType
    return float(value) if inner is float else value


def parse_schema(schema: type, node: object, prefix: str = "") -> Any:
    """An instance of the dataclass ``schema`` built from the plain mapping ``node``, or a :class:`ConfigError`."""
    names = [f.name for f in dataclasses.fields(schema)]
    where = prefix or "the config"
    if not isinstance(node, Mapping):
        raise ConfigError(f"{where}={node!r}: expected {_describe(schema)}")
    unknown = sorted(set(node) - set(names))
    if unknown:
        key = f"{prefix}.{unknown[0]}" if prefix else unknown[0]
        raise ConfigError(f"{key}: unknown setting; expected one of {', '.join(names)}")
    hints = typing.get_type_hints(schema)
    values = {}
    for spec in dataclasses.fields(schema):
        key = f"{prefix}.{spec.name}" if prefix else spec.name
        rule = spec.metadata.get("rule")
        expected = rule.expected if rule is not None else _describe(hints[spec.name])
        value = node.get(spec.name, MISSING)
        if isinstance(value, str) and value == MISSING:
            has_default = spec.default is not dataclasses.MISSING or spec.default_factory is not dataclasses.MISSING
            if has_default:
                continue
            raise ConfigError(f"{key} is missing: expected {expected}")
        try:
            typed = _typed(hints[spec.name], value, key)
        except _WrongType:
            raise ConfigError(f"{key}={value!r}: expected {expected}") from None
        if typed is not None and rule is not None and not rule.accepts(typed):
            raise ConfigError(f"{key}={value!r}: expected {expected}")
        values[spec.name] = typed
    return schema(**values)


def plain_config(cfg: DictConfig | Mapping) -> dict:
    """``cfg`` as plain containers, interpolations resolved (a broken one is a ConfigError)."""
    if not isinstance(cfg, DictConfig):
        return dict(cfg)
    try:
        return OmegaConf.to_container(cfg, resolve=True, throw_on_missing=False)
    except OmegaConfBaseException as error:
        raise ConfigError(f"{error.full_key}: {str(error).splitlines()[0]}") from None


# ---- checks across values ----


def total_iterations(cfg: DictConfig | TrainConfig) -> int:
    """The scale preset's iteration count, or the task's PixMC count when the preset leaves it null."""
    return int(cfg.scale.iterations if cfg.scale.iterations is not None else cfg.task.iterations)


def ttt_steps_per_round(steps: int | str, frames_per_batch: int, batch_size: int) -> int:
    """``method.ttt.steps``: a count, or ``epoch`` = ceil(frames / batch_size), one pass over the batch just
    collected (16 x 64 images at the CPU preset, 128 x 64 at PixMC's scale: the paper's round over o^pix)."""
    return math.ceil(frames_per_batch / batch_size) if steps == "epoch" else int(steps)


def set_torch_threads(threads: int | None, *, pixels: bool, num_workers: int | str) -> None:
    """``scale.threads`` torch threads (null: torch's default); warns where they would spin against render workers.

    Idle OpenMP threads busy-wait (libgomp: 300,000 spins) before they sleep, unless ``GOMP_SPINCOUNT`` bounds it
    (``python -m ttt_mc`` sets :data:`ttt_mc._openmp.SPIN_COUNT`) or ``OMP_WAIT_POLICY=PASSIVE``; both must be set
    before torch loads. On a small machine, long-spinning threads and render worker processes take each other's
    cores.
    """
    if not threads:
        return
    torch.set_num_threads(int(threads))
    bounded = "GOMP_SPINCOUNT" in os.environ or os.environ.get("OMP_WAIT_POLICY", "").upper() == "PASSIVE"
    if int(threads) > 1 and pixels and num_workers != 1 and not bounded:
        warnings.warn(
            f"scale.threads={threads} beside render workers with OpenMP's default spin: torch's threads will spin "
            f"against the workers. Set GOMP_SPINCOUNT={SPIN_COUNT} before starting Python (python -m ttt_mc does), or "
            "scale.threads=1",
            stacklevel=2,
        )


def check_task(config: TrainConfig) -> None:
    """A known task; its scene options (``task.env``) and reward-scale names are ones that task has."""
    from ttt_mc.envs.factory import ENV_OPTIONS
    from ttt_mc.envs.tasks import TASKS

    name = config.task.name
    if name not in TASKS:
        raise ConfigError(f"task.name={name!r}: expected one of {', '.join(sorted(TASKS))}")
    task = TASKS[name]
    for option, value in config.task.env.items():
        key = f"task.env.{option}"
        if option in task.options:
            if value is not None:
                try:
                    task = task.options[option](task, value)
                except ValueError as error:
                    raise ConfigError(f"{key}={value!r}: {error}") from None
        elif option in ENV_OPTIONS:
            if value is not None and not (_is_instance(int, value) and 0 < value <= MAX_COUNT):
                raise ConfigError(f"{key}={value!r}: expected a positive integer or null")
        else:
            valid = ", ".join(sorted({*ENV_OPTIONS, *task.options}))
            raise ConfigError(f"{key}: {name} has no such scene option; expected one of {valid}")
    for term in config.task.reward_scales or {}:
        if term not in task.reward_terms:
            valid = ", ".join(task.reward_terms)
            raise ConfigError(f"task.reward_scales.{term}: {name} has no such reward term; expected one of {valid}")


def check_method_and_encoder(config: TrainConfig) -> None:
    """TTT needs pixels; a pixel run needs an image size the encoder and the renderer can take."""
    from ttt_mc.envs.constants import OFFSCREEN_MAX_PX

    method, scale = config.method, config.scale
    if method.ttt is not None and method.ttt.enabled and not method.pixels:
        raise ConfigError(f"method.pixels=false: method {method.name!r} adapts the encoder (method.ttt), expected true")
    if not method.pixels:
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


# Values a checkpoint depends on: a resumed run must keep them (other settings may change on resume).
RESUME_FIXED = (
    "task.name",
    "task.env",
    "task.reward_scales",
    "method.name",
    "method.pixels",
    "encoder.name",
    "scale.num_envs",
    "scale.image_size",
    "ppo.embed_dim",
    "ppo.shared_embedding",
    "ppo.image_feature",
    "ppo.hidden_sizes",
)


def saved_run_config(resume: str) -> DictConfig:
    """The config saved in the run folder ``resume``, once the folder holds a readable training checkpoint."""
    from ttt_mc.training.run_dir import CHECKPOINT_FILE, CONFIG_FILE

    folder = Path(resume)
    if not folder.is_dir():
        found = "found a file" if folder.exists() else "found nothing"
        raise ConfigError(f"resume={resume!r}: expected a run folder holding {CONFIG_FILE} and a checkpoint, {found}")
    if not (folder / CONFIG_FILE).is_file():
        raise ConfigError(f"resume={resume!r}: expected a ttt_mc run folder, it holds no {CONFIG_FILE}")
    checkpoint = folder / CHECKPOINT_FILE
    if not checkpoint.is_file():
        raise ConfigError(
            f"resume={resume!r}: expected a {CHECKPOINT_FILE} in it (the run stopped before its first one; start anew)"
        )
    try:
        state = torch.load(checkpoint, map_location="cpu", weights_only=False, mmap=True)
    except Exception as error:  # a torn or foreign file can fail anywhere in the unpickler
        reason = (str(error).splitlines() or [""])[0]
        raise ConfigError(
            f"resume={resume!r}: expected a readable checkpoint, {checkpoint} is not ({reason})"
        ) from None
    if not isinstance(state, dict) or "iteration" not in state:
        raise ConfigError(f"resume={resume!r}: expected a ttt_mc training checkpoint, {checkpoint} is not one")
    try:
        return OmegaConf.load(folder / CONFIG_FILE)
    except Exception as error:  # YAML errors span several lines
        reason = (str(error).splitlines() or [""])[0]
        raise ConfigError(f"resume={resume!r}: expected a readable {CONFIG_FILE} ({reason})") from None


def check_resume(cfg: DictConfig | Mapping, resume: str) -> None:
    """``resume`` is a run folder whose checkpoint this config can continue (same task, method, shapes)."""
    saved = saved_run_config(resume)
    ours = OmegaConf.create(plain_config(cfg))
    absent = object()
    for key in RESUME_FIXED:
        theirs, mine = OmegaConf.select(saved, key, default=absent), OmegaConf.select(ours, key)
        if theirs is absent:  # a setting newer than the run: resumed with its default (the run's behaviour)
            continue
        theirs, mine = (OmegaConf.to_container(v) if OmegaConf.is_config(v) else v for v in (theirs, mine))
        if theirs != mine:
            raise ConfigError(f"{key}={mine!r}: expected {theirs!r}, the value of the run in resume={resume!r}")


# ---- memory: refuse a run that cannot fit before it starts ----


@dataclass(frozen=True)
class MemoryEstimate:
    """Bytes a run needs, by part; ``on_device`` names the parts that live on the training device."""

    parts: dict[str, int]
    on_device: tuple[str, ...]

    def total(self, on_device: bool) -> int:
        return sum(b for name, b in self.parts.items() if (name in self.on_device) == on_device)


def vit_activation_bytes(size: ViTSize, image_size: int, images: int, mask_ratio: float, training: bool) -> int:
    """Activations of ``images`` through the encoder (and, training, the decoder), fp32.

    Inference keeps about one block alive at a time; training keeps every block's inputs, MLP hidden
    layer and attention maps for the backward pass, on the visible tokens (encoder) or all tokens (decoder).
    """
    patches = (image_size // size.patch_size) ** 2
    if not training:
        tokens = patches + 1
        per_image = tokens * size.embed_dim * (3 + size.mlp_ratio) + 2 * size.num_heads * tokens**2
        return int(4 * images * per_image)
    visible = int(patches * (1 - mask_ratio)) + 1
    encoder = size.depth * (visible * size.embed_dim * (8 + 2 * size.mlp_ratio) + 2 * size.num_heads * visible**2)
    tokens = patches + 1
    decoder = size.decoder_depth * (
        tokens * size.decoder_embed_dim * (8 + 2 * size.mlp_ratio) + 2 * size.decoder_num_heads * tokens**2
    )
    return int(4 * images * (encoder + decoder + 3 * patches * 3 * size.patch_size**2))


def mae_parameter_count(size: ViTSize, image_size: int) -> int:
    tokens = (image_size // size.patch_size) ** 2 + 1
    patch_pixels = 3 * size.patch_size**2
    encoder = size.depth * 12 * size.embed_dim**2 + (patch_pixels + tokens) * size.embed_dim
    decoder = size.decoder_depth * 12 * size.decoder_embed_dim**2
    decoder += (size.embed_dim + patch_pixels + tokens) * size.decoder_embed_dim
    return encoder + decoder


def estimate_memory(config: TrainConfig) -> MemoryEstimate:
    """A conservative estimate of the run's peak memory: pixel buffers, rollout tensors, ViT, models, workers.

    It leaves out this process's interpreter and libraries: they are loaded when the free memory is read.
    """
    scale, method, ppo = config.scale, config.method, config.ppo
    frames = scale.num_envs * scale.horizon
    size = SIZES[config.encoder.name]
    tokens = 1 if ppo.image_feature == "cls" else (scale.image_size // size.patch_size) ** 2
    feature = tokens * size.embed_dim if method.pixels else 0
    # per frame: observation and next observation (proprio + state <= 128 floats), action stats, cached features
    floats_per_frame = 2 * 128 + 4 * 32 + 2 * feature + 16
    parts = {"rollout tensors": 2 * frames * floats_per_frame * 4}
    widths = [2 * ppo.embed_dim if method.pixels else 128, *ppo.hidden_sizes, 32]
    mlp = sum(a * b for a, b in zip(widths, widths[1:], strict=False))
    policy = 2 * mlp + (feature + 128) * ppo.embed_dim
    parts["policy and optimizer"] = 4 * 4 * policy  # weights, gradients, Adam's two moments
    if method.pixels:
        frame = 3 * scale.image_size**2
        ttt = method.ttt if method.ttt is not None and method.ttt.enabled else None
        # the collected batch holds pixels and next pixels, the replay buffer one copy
        parts["pixel buffers"] = 3 * frames * frame
        # the renderer's frames (shared memory and the env's output), and the decoder warm-up's rollout
        parts["render buffers"] = 2 * scale.num_envs * frame + (2 * ttt.decoder_warmup_frames * frame if ttt else 0)
        workers = min(available_cpus() if scale.num_workers == "auto" else scale.num_workers, scale.num_envs)
        if workers > 1:
            parts["render workers"] = workers * RENDER_WORKER_BYTES
        weights = 4 * mae_parameter_count(size, scale.image_size)
        parts["MAE and TTT optimizer"] = weights * (4 if ttt else 1)
        activations = vit_activation_bytes(size, scale.image_size, 2 * scale.num_envs, 0.0, training=False)
        if ttt:
            trained = vit_activation_bytes(size, scale.image_size, max(ttt.batch_size, 64), ttt.mask_ratio, True)
            activations = max(activations, trained)
        parts["ViT activations"] = activations
    on_device = ("rollout tensors", "policy and optimizer", "pixel buffers", "MAE and TTT optimizer", "ViT activations")
    return MemoryEstimate(parts, on_device)


def available_memory(device: torch.device) -> int:
    """Free bytes: the GPU's for a CUDA device, else the host's (MemAvailable)."""
    if device.type == "cuda":
        return torch.cuda.mem_get_info(device)[0]
    try:
        with open("/proc/meminfo") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")


def _gib(n: int) -> str:
    return f"{n / 2**30:.1f} GiB"


def check_memory(config: TrainConfig, device: torch.device) -> MemoryEstimate:
    """Refuse a run whose estimated peak does not fit in the free memory of its device (and of the host)."""
    estimate = estimate_memory(config)
    host = torch.device("cpu")
    if device.type == "cuda":
        pools = [(device, estimate.total(on_device=True)), (host, estimate.total(on_device=False))]
    else:
        pools = [(host, sum(estimate.parts.values()))]
    for pool, need in pools:
        free = available_memory(pool)
        if need > MEMORY_HEADROOM * free:
            scale = config.scale
            parts = ", ".join(f"{name} {_gib(b)}" for name, b in estimate.parts.items() if b >= 2**26)
            raise ConfigError(
                f"scale.num_envs={scale.num_envs} x scale.horizon={scale.horizon}"
                f" at scale.image_size={scale.image_size} needs about {_gib(need)} of {pool.type} memory ({parts}):"
                f" expected at most {_gib(free)} (free now);"
                " lower scale.num_envs, scale.horizon or scale.image_size"
            )
    return estimate


def validate_config(cfg: DictConfig | Mapping) -> TrainConfig:
    """The typed config of ``cfg``, or a :class:`ConfigError` naming the first bad value; nothing is written."""
    config = parse_schema(TrainConfig, plain_config(cfg))
    device = resolve_device(config.device)
    check_task(config)
    check_method_and_encoder(config)
    check_scale(config)
    if config.resume is not None:
        check_resume(cfg, config.resume)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_memory(config, device)
    return config
