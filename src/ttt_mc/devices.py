"""What this machine lends a run: the CPU cores this process may use, and the torch device a config names.

One home below all their users (envs, training, evaluation, experiments). torch loads only inside
:func:`resolve_device`: render workers import ``ttt_mc.envs`` (and so this module) without paying for it.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

from ttt_mc.errors import ConfigError

if TYPE_CHECKING:
    import torch


def available_cpus() -> int:
    """CPU cores this process may run on: its affinity mask (which a batch scheduler narrows), not the machine's."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def resolve_device(name: str) -> torch.device:
    """``auto`` picks CUDA when present, else the CPU; ``cpu``, ``cuda`` and ``cuda:N`` are checked."""
    import torch

    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        device = torch.device(name)
    except RuntimeError:
        raise ConfigError(f"device={name!r}: expected auto, cpu, cuda or cuda:N") from None
    if device.type not in ("cpu", "cuda"):
        raise ConfigError(f"device={name!r}: expected auto, cpu, cuda or cuda:N")
    if device.type == "cuda":
        if not torch.cuda.is_available():
            raise ConfigError(f"device={name!r}: expected auto or cpu, torch.cuda.is_available() is False")
        if device.index is not None and device.index >= torch.cuda.device_count():
            raise ConfigError(f"device={name!r}: expected an index below {torch.cuda.device_count()}")
    return device
