"""Analytic FLOPs of the ViT/MAE and the machine's practical matmul peak: the arithmetic floor of a stage.

Only matrix products are counted (patch embedding, qkv, projection, MLP, QK^T and AV); norms, GELU, softmax and the
optimiser are not. Shared by ``pretrain_throughput.py`` and ``throughput.py``.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import torch

from ttt_mc.models.mae import ViTEncoder, ViTSize

MATMUL_SIZE = 2048
MATMUL_REPEATS = 10


def block_flops(tokens: int, width: int, mlp_ratio: float) -> float:
    """Multiply-adds x 2 of one transformer block: qkv, proj, two MLP layers, QK^T and AV."""
    linear = 2 * tokens * width * width * (3 + 1 + 2 * mlp_ratio)
    attention = 2 * 2 * tokens * tokens * width
    return linear + attention


def encoder_flops_per_image(size: ViTSize, img_size: int) -> float:
    """Forward FLOPs of the encoder on one whole image (every patch plus cls), as the policy runs it."""
    patches = (img_size // size.patch_size) ** 2
    patch_embedding = 2 * patches * size.patch_size**2 * 3 * size.embed_dim
    return patch_embedding + size.depth * block_flops(patches + 1, size.embed_dim, size.mlp_ratio)


def training_flops_per_image(size: ViTSize, img_size: int, mask_ratio: float) -> float:
    """Analytic forward FLOPs of one masked MAE sample, times 3 for forward + backward."""
    patches = (img_size // size.patch_size) ** 2
    patch_dim = size.patch_size**2 * 3
    visible = int(patches * (1 - mask_ratio)) + 1
    forward = 2 * patches * patch_dim * size.embed_dim
    forward += size.depth * block_flops(visible, size.embed_dim, size.mlp_ratio)
    forward += 2 * visible * size.embed_dim * size.decoder_embed_dim
    forward += size.decoder_depth * block_flops(patches + 1, size.decoder_embed_dim, size.mlp_ratio)
    forward += 2 * (patches + 1) * size.decoder_embed_dim * patch_dim
    return 3 * forward


def encoder_matmuls(encoder: ViTEncoder, images: int) -> Callable[[], None]:
    """The encoder's patch projection and linear layers, on random inputs shaped as for ``images`` whole images and
    in the dtype of its weights (bf16 in the copy that runs under autocast): its matrix products but attention's."""
    linears = [layer for layer in encoder.blocks.modules() if isinstance(layer, torch.nn.Linear)]
    dtype = linears[0].weight.dtype
    inputs = [torch.randn(images * (encoder.num_patches + 1), layer.in_features, dtype=dtype) for layer in linears]
    patch = encoder.patch_embed.proj.weight.flatten(1)
    patches = torch.randn(images * encoder.num_patches, patch.shape[1], dtype=dtype)

    def matmuls() -> None:
        patches @ patch.T
        for layer, x in zip(linears, inputs, strict=True):
            torch.nn.functional.linear(x, layer.weight, layer.bias)

    return matmuls


def matmul_peak(dtype: torch.dtype) -> float:
    """FLOP/s of a large square matmul in ``dtype`` on torch's current threads: the practical peak."""
    a = torch.randn(MATMUL_SIZE, MATMUL_SIZE, dtype=dtype)
    b = torch.randn(MATMUL_SIZE, MATMUL_SIZE, dtype=dtype)
    a @ b
    start = time.perf_counter()
    for _ in range(MATMUL_REPEATS):
        a @ b
    return 2 * MATMUL_SIZE**3 * MATMUL_REPEATS / (time.perf_counter() - start)
