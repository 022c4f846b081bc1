"""Checks on a composed config, run before any work starts, with messages that name the bad value."""

from __future__ import annotations

import math
import os
import warnings

import torch
from omegaconf import DictConfig

POSITIVE_INTS = (
    ("scale.num_envs", lambda c: c.scale.num_envs),
    ("scale.horizon", lambda c: c.scale.horizon),
    ("scale.image_size", lambda c: c.scale.image_size),
    ("scale.checkpoint_every", lambda c: c.scale.checkpoint_every),
    ("ppo.epochs", lambda c: c.ppo.epochs),
    ("ppo.minibatches", lambda c: c.ppo.minibatches),
    ("ppo.success_window", lambda c: c.ppo.success_window),
)
LR_SCHEDULES = ("cos", "constant")


def _require_positive_int(name: str, value: object) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")


def total_iterations(cfg: DictConfig) -> int:
    """The scale preset's iteration count, or the task's PixMC count when the preset leaves it null."""
    return int(cfg.scale.iterations if cfg.scale.iterations is not None else cfg.task.iterations)


def ttt_steps_per_round(cfg: DictConfig) -> int:
    """``method.ttt.steps``: a positive count, or ``epoch`` = one pass over the batch just collected.

    ``epoch`` is ceil(num_envs x horizon / batch_size) steps: 16 x 64 images at the CPU preset (1,024 frames),
    128 x 64 at PixMC's scale (8,192 frames), the paper's round over the whole collected o^pix.
    """
    steps = cfg.method.ttt.steps
    if steps == "epoch":
        return math.ceil(cfg.scale.num_envs * cfg.scale.horizon / cfg.method.ttt.batch_size)
    if isinstance(steps, bool) or not isinstance(steps, int) or steps <= 0:
        raise ValueError(f"method.ttt.steps must be a positive integer or 'epoch', got {steps!r}")
    return steps


def physics_threads(cfg: DictConfig) -> int | str:
    """``scale.physics_threads``; run folders saved before it existed stepped with one thread per render worker."""
    return cfg.scale.get("physics_threads", cfg.scale.num_workers)


def validate_config(cfg: DictConfig) -> None:
    """Raise ``ValueError`` for counts that are not positive and for shapes that cannot work."""
    for name, getter in POSITIVE_INTS:
        _require_positive_int(name, getter(cfg))
    for name, value in (("num_workers", cfg.scale.num_workers), ("physics_threads", physics_threads(cfg))):
        if value != "auto":
            _require_positive_int(f"scale.{name} (or 'auto')", value)
    _require_positive_int("iterations (scale.iterations or task.iterations)", total_iterations(cfg))
    frames = cfg.scale.num_envs * cfg.scale.horizon
    if frames % cfg.ppo.minibatches:
        raise ValueError(
            f"num_envs x horizon = {frames} frames cannot be split into ppo.minibatches={cfg.ppo.minibatches}"
            " equal minibatches"
        )
    if cfg.method.ttt is not None and cfg.method.ttt.enabled:
        _require_positive_int("method.ttt.batch_size", cfg.method.ttt.batch_size)
        ttt_steps_per_round(cfg)
    if cfg.ppo.lr_schedule not in LR_SCHEDULES:
        raise ValueError(f"ppo.lr_schedule={cfg.ppo.lr_schedule!r}; expected one of {LR_SCHEDULES}")
    for name in ("clip_epsilon", "gamma", "gae_lambda"):
        value = cfg.ppo[name]
        if not 0.0 < value <= 1.0:
            raise ValueError(f"ppo.{name} must be in (0, 1], got {value!r}")


def set_torch_threads(cfg: DictConfig) -> None:
    """``scale.threads`` torch threads (null: torch's default); warns where they would spin against render workers.

    OpenMP threads busy-wait between parallel regions unless ``OMP_WAIT_POLICY=PASSIVE`` was set before torch
    loaded (``python -m ttt_mc`` sets it); on a small machine, spinning threads and render worker processes
    take each other's cores and a pixel iteration takes many times longer.
    """
    threads = cfg.scale.threads
    if not threads:
        return
    torch.set_num_threads(int(threads))
    passive = os.environ.get("OMP_WAIT_POLICY", "").upper() == "PASSIVE"
    if int(threads) > 1 and cfg.method.pixels and cfg.scale.num_workers != 1 and not passive:
        warnings.warn(
            f"scale.threads={threads} beside render workers without OMP_WAIT_POLICY=PASSIVE: torch's threads "
            "will spin against the workers. Set OMP_WAIT_POLICY=PASSIVE before starting Python, or scale.threads=1",
            stacklevel=2,
        )


def resolve_device(name: str) -> torch.device:
    """``auto`` picks CUDA when present, else the CPU; anything else is passed to ``torch.device``."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    device = torch.device(name)
    if device.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"device={name!r} asked for CUDA, but torch.cuda.is_available() is False")
    return device
