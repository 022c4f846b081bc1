"""Mixed precision for the encoder: bf16 autocast where the hardware runs bf16 matmuls natively.

On CPUs with AMX or AVX512-BF16 (oneDNN kernels), bf16 matmuls are several times faster than fp32; on
other CPUs, or where ``ONEDNN_MAX_CPU_ISA`` caps oneDNN below those instructions, bf16 is emulated and
slower, so autocast stays off there. Losses stay fp32
(``MaskedAutoencoderViT.forward`` computes its loss outside autocast).
"""

from __future__ import annotations

import contextlib
import copy
import os
from contextlib import AbstractContextManager

import torch
from torch import nn

# oneDNN's ISA caps (ONEDNN_MAX_CPU_ISA, or its older name DNNL_MAX_CPU_ISA) that keep native bf16 dot products
NATIVE_BF16_ISA_CAPS = frozenset(
    {
        "ALL",
        "DEFAULT",
        "AVX512_CORE_BF16",
        "AVX512_CORE_FP16",
        "AVX10_1_512",
        "AVX512_CORE_AMX",
        "AVX10_1_512_AMX",
        "AVX512_CORE_AMX_FP16",
        "AVX10_1_512_AMX_FP16",
        "AVX10_2_512",
        "AVX10_2_512_AMX_2",
    }
)


def onednn_isa_cap_allows_bf16() -> bool:
    """False when the environment caps oneDNN below native bf16 (e.g. ``ONEDNN_MAX_CPU_ISA=AVX2``)."""
    cap = os.environ.get("ONEDNN_MAX_CPU_ISA") or os.environ.get("DNNL_MAX_CPU_ISA")
    return cap is None or cap.strip().upper() in NATIVE_BF16_ISA_CAPS


def cpu_has_fast_bf16() -> bool:
    """True when the CPU has AMX tiles or AVX512-BF16 (what oneDNN uses for fast bf16 matmuls) and may use them."""
    probes = ("_is_amx_tile_supported", "_is_avx512_bf16_supported")
    has_native = any(getattr(torch.cpu, probe, lambda: False)() for probe in probes)
    return has_native and onednn_isa_cap_allows_bf16()


def bf16_supported(device: torch.device | str) -> bool:
    """Whether bf16 autocast is worth using on ``device``."""
    device = torch.device(device)
    if device.type == "cuda":
        return torch.cuda.is_available() and torch.cuda.is_bf16_supported()
    if device.type == "cpu":
        return cpu_has_fast_bf16()
    return False


def encoder_autocast(device: torch.device | str, enabled: bool = True) -> AbstractContextManager:
    """bf16 autocast on ``device`` when supported and ``enabled``, else a no-op context."""
    device = torch.device(device)
    if enabled and bf16_supported(device):
        return torch.autocast(device_type=device.type, dtype=torch.bfloat16)
    return contextlib.nullcontext()


def with_bf16_matmul_weights(module: nn.Module) -> nn.Module:
    """A copy of ``module`` whose Linear and Conv2d weights and biases are stored in bf16 (norms stay fp32).

    Under bf16 autocast its outputs are bit-identical to ``module``'s: autocast would cast the same fp32 weights
    to bf16 on every call (a quarter of a 64-px ViT-Tiny forward on this CPU); the copy casts them once.
    """
    frozen = copy.deepcopy(module).requires_grad_(False)
    for layer in frozen.modules():
        if isinstance(layer, nn.Linear | nn.Conv2d):
            layer.to(torch.bfloat16)
    return frozen
